#pragma once
// The time-domain way into `adaptune mnmv`: a state-space model of the nominal
// augmented plant P (TOML), an optional controller K, the block structure, and
// a CSV record of r, u, y sampled at h. adaptune takes the DFT of the record
// and works at the excited bins, z_k = exp(j omega_k h), omega_k = 2 pi k / (N
// h) (Lim, eq. 21).
//
// The DFT relation Y(k) = G(z_k) U(k) is exact for a discrete-time system
// in periodic steady state, so the record must be (see docs/uncertainty.md):
// a periodic excitation (a multisine), a whole number of periods, taken after
// the transient has died out. A continuous-time model (domain = "continuous")
// is evaluated at s = j omega_k instead, which is exact only for band-limited
// signals well below the Nyquist frequency.
//
// P as a state space: x' (or x[k+1]) = A x + B [xi; u],
//                     [eta; y] = C x + D [xi; u],
// matrices row-major in flat arrays; K likewise from y to u (states = 0: a
// static gain D).

#include <optional>
#include <string>
#include <vector>

#include "config/archive.h"
#include "uncertainty/frequency_data.h"

namespace adaptune::uncertainty {

struct StateSpaceModel {
  int states = 0;
  std::vector<double> A, B, C, D;  // row-major
  void Serialize(config::Archive* a);
  /// C (zI - A)^-1 B + D at z (discrete) or s (continuous).
  Matrix TransferAt(Complex point, int outputs, int inputs) const;
};

struct PlantModel {
  std::string name = "plant";
  std::string domain = "discrete";  // discrete | continuous
  double sample_time = 0.01;        // s, h of the record
  int n_eta = 1, n_xi = 1, n_y = 1, n_u = 1;
  std::vector<BlockSize> blocks;
  StateSpaceModel plant;
  bool has_controller = false;  // the [controller] table was given
  StateSpaceModel controller;   // n_u outputs, n_y inputs
  void Serialize(config::Archive* a);
};

/// Strict read with shape checks (ConfigError naming file, line and key).
PlantModel LoadPlantModelFile(const std::string& path);
PlantModel ParsePlantModel(const std::string& text, const std::string& source);
std::string PlantModelToToml(const PlantModel& model);

struct TimeHistory {
  std::vector<double> t;
  Eigen::MatrixXd r, u, y;  // one row per sample
};

/// CSV with a header row: t, then r1..r{n_u}, u1..u{n_u} (optional in open
/// loop), y1..y{n_y}, in any order. Unknown or missing columns, a cell that is
/// not a number and uneven time steps are ConfigErrors naming file:line.
TimeHistory LoadTimeHistoryCsv(const std::string& path, int n_u, int n_y);
TimeHistory ParseTimeHistoryCsv(const std::string& text,
                                const std::string& source,
                                int n_u,
                                int n_y);
std::string TimeHistoryToCsv(const TimeHistory& history);

/// The frequency data at the excited bins: those where |R(k)| exceeds
/// `threshold` x the largest |R(k)| (k = 1 .. N / 2; DC is left out).
FrequencyData FrequencyDataFromTimeHistory(const PlantModel& model,
                                           const TimeHistory& history,
                                           double threshold,
                                           const std::string& source);

/// The shipped time-domain example: a discrete two-mode model, blocks 1x1 +
/// 2x2, under static output feedback, driven by a two-channel multisine and
/// recorded over one period after 40 periods of settling; `delta_true` gets
/// sigma_max of the (constant, real) Delta_true that produced it.
PlantModel ExamplePlantModel();
TimeHistory ExampleTimeHistory(double* delta_true);

}  // namespace adaptune::uncertainty
