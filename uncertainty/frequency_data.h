#pragma once
// Measured frequency responses for `adaptune mnmv --frequency-data FILE.json`
// (the format of INTERFACE.md):
//   {"blocks": [[m1, n1], ...],
//    "frequencies": [{"omega": W, "P11": C, "P12": C, "P21": C, "P22": C,
//                     "K": C, "r": V, "n": V, "y": V, "u": V}, ...]}
// C = {"re": [[row], ...], "im": [[row], ...]}, V = {"re": [...], "im": [...]};
// K absent: open loop; n absent: zero noise; u absent (open loop): u = r.

#include <string>
#include <vector>

#include "uncertainty/mnmv.h"

namespace adaptune::uncertainty {

struct FrequencyData {
  std::vector<BlockSize> blocks;
  std::vector<FrequencyPoint> points;
};

/// Strict read: malformed JSON, unknown keys, wrong shapes and non-finite
/// numbers throw config::ConfigError naming `source` and the JSON path (e.g.
/// "frequencies[3].P21.im[1]").
FrequencyData ParseFrequencyData(const std::string& text,
                                 const std::string& source);
FrequencyData LoadFrequencyDataFile(const std::string& path);
std::string FrequencyDataToJson(const FrequencyData& data);

/// The shipped examples: data generated from a known Delta_true about a
/// two-input two-output nominal model of two lightly damped modes, blocks 1x1 +
/// 2x2 (n_xi = 3 > n_y = 2); closed loop under static output feedback K, or
/// open loop. `delta_true` receives sigma_max(Delta_true) per frequency.
FrequencyData ExampleData(bool closed_loop, std::vector<double>* delta_true);

}  // namespace adaptune::uncertainty
