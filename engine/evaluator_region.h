#pragma once
// A region that tunes an external process instead of the built-in antenna
// (INTERFACE.md, "A region with an external evaluator"): the parameters with
// their starting values, the command, and the PI weights.
//
//   name = "my-rig"
//   [parameters]
//   kp = 1.0
//   ki = 0.5
//   [evaluator]
//   command = "python3 rig.py"
//   timeout_s = 30
//   [performance.weights]
//   rms = 100.0
//   me = 10.0
//   st = 0.1

#include <string>
#include <utility>
#include <vector>

#include "adaptive/metrics.h"
#include "config/archive.h"

namespace adaptune::engine {

struct EvaluatorRegion {
  std::string name;
  std::string description;
  std::string disturbance = "none";
  std::vector<std::pair<std::string, double>>
      parameters;  // in file order; the search's coordinates
  std::string
      command;  // run once through /bin/sh -c, in the region file's folder
  double timeout_s = 30.0;  // per experiment
  adaptive::PerformanceWeights weights;
  void Serialize(config::Archive* a);
};

/// True when the region file has an [evaluator] table.
bool IsEvaluatorRegionFile(const std::string& path);
/// Strict read; errors name file, line and key.
EvaluatorRegion LoadEvaluatorRegion(const std::string& path);
EvaluatorRegion ParseEvaluatorRegion(const std::string& toml_text,
                                     const std::string& source);
/// Without parameters: the database's region definition (starting values belong
/// to sessions).
std::string EvaluatorRegionToToml(const EvaluatorRegion& region,
                                  bool with_parameters = true);

}  // namespace adaptune::engine
