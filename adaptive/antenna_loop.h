#pragma once
// The closed loop of Gao et al. Figure 1, built as a diagram:
//
//   command (u_m) --> reference model --y_m, x_m--> controller (direct MRAC,
//   sampled) --u_p--> antenna
//         \______________________________________/^ |
//                                                  \__________________ y_p
//                                                  ___________________/
//
// and the open loop (antenna with u_p = 0, beside the same reference model).
// One run = one experiment: set S in the context, simulate the horizon, measure
// RMS / ME / ST / PI of e_y = y_m - y_p.

#include <memory>
#include <optional>
#include <vector>

#include "adaptive/metrics.h"
#include "adaptive/region.h"
#include "plants/diagram.h"
#include "plants/simulator.h"

namespace adaptune::adaptive {

/// One sample of a recorded run.
struct TraceSample {
  double t = 0.0;
  double y_p = 0.0;         // plant (blended sensor) output
  double y_m = 0.0;         // reference output
  double e_y = 0.0;         // y_m - y_p
  double u_p = 0.0;         // control
  double deflection = 0.0;  // colocated displacement of the structure
  Eigen::VectorXd K;        // [K_I; K_P] at this sample (empty in open loop)
};

struct RunResult {
  ControllerParameters params;
  plants::SimulatorSummary summary;
  std::optional<Metrics>
      metrics;  // absent when the run diverged or the solver failed
  std::vector<TraceSample> trace;  // filled when asked for
  bool ok() const { return metrics.has_value(); }
};

class AntennaLoop {
 public:
  /// Builds the diagram for `region` (validated first; throws
  /// config::ConfigError when invalid).
  explicit AntennaLoop(const Region& region, bool open_loop = false);
  AntennaLoop(const AntennaLoop&) = delete;
  AntennaLoop& operator=(const AntennaLoop&) = delete;

  const Region& region() const { return region_; }
  bool open_loop() const { return open_loop_; }
  const plants::Diagram& diagram() const { return *diagram_; }
  plants::SimulatorOptions simulator_options() const;

  /// Runs one experiment with the parameters S. `method` overrides the region's
  /// simulation method.
  RunResult Run(
      const ControllerParameters& S,
      bool record_trace = false,
      std::optional<plants::SimulationMethod> method = std::nullopt) const;

 private:
  Region region_;
  bool open_loop_;
  std::unique_ptr<plants::Diagram> diagram_;
  plants::SignalRef y_p_, y_m_, u_p_, deflection_, K_;
};

}  // namespace adaptune::adaptive
