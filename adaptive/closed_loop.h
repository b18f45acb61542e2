#pragma once
// A region's closed loop, built as a diagram from its plant and controller
// kinds:
//
//   command (u_m) --> reference model --y_m, x_m--> controller (MRAC or PID,
//   sampled) --u_p--> [delays] --> plant
//         \______________________________________/^ |
//                                                  \__________________ y_p
//                                                  ___________________/
//
// and the open loop (the plant with u_p = 0, beside the same reference model).
// One run = one experiment: set the tuned parameters in the context, simulate
// the horizon, measure RMS / ME / ST / PI of e_y = y_m - y_p over the outputs.

#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "adaptive/fused_loop.h"
#include "adaptive/metrics.h"
#include "adaptive/region.h"
#include "plants/diagram.h"
#include "plants/simulator.h"

namespace adaptune::adaptive {

/// One sample of a recorded run. The scalars are the first output's and
/// input's (the whole of a SISO loop); the vectors hold every channel.
struct TraceSample {
  double t = 0.0;
  double y_p = 0.0;         // plant output (the antenna's blended sensor)
  double y_m = 0.0;         // reference output
  double e_y = 0.0;         // y_m - y_p
  double u_p = 0.0;         // control
  double deflection = 0.0;  // a modal plant's colocated displacement
  Eigen::VectorXd y_p_all, y_m_all, u_p_all;  // every output / input
  Eigen::VectorXd K;  // the MRAC's [K_I; K_P] at this sample (else empty)
};

struct RunResult {
  ControllerParameters params;
  plants::SimulatorSummary summary;
  std::optional<Metrics>
      metrics;  // absent when the run diverged or the solver failed
  std::vector<TraceSample> trace;  // filled when asked for
  bool ok() const { return metrics.has_value(); }
};

/// Time-varying inputs of a long run (a scenario): the command u_m(t) (of
/// every output), the force added to the first actuator, and the noise added
/// to the first sensed output at sample k. Each is sampled at the controller's
/// rate and held.
struct LoopSignals {
  std::function<double(double t)> command;
  std::function<double(double t)> actuator;
  std::function<double(long k, double t)> sensor;
};

class ClosedLoop {
 public:
  /// Builds the diagram for `region` (validated first; throws
  /// config::ConfigError when invalid). With `signals`, the command and the
  /// disturbances come from them instead of the region (a scenario's long run).
  /// `delay_history`: the delay lines hold at least this many samples of each
  /// input (a long run whose segments' plants have other dead times gives
  /// each segment's loop the longest, so that they share one state).
  explicit ClosedLoop(const Region& region,
                      bool open_loop = false,
                      std::shared_ptr<const LoopSignals> signals = nullptr,
                      int delay_history = 0);
  ClosedLoop(const ClosedLoop&) = delete;
  ClosedLoop& operator=(const ClosedLoop&) = delete;

  const Region& region() const { return region_; }
  bool open_loop() const { return open_loop_; }
  const plants::Diagram& diagram() const { return *diagram_; }
  plants::SimulatorOptions simulator_options() const;

  /// Runs one experiment with the parameters S. `method` overrides the region's
  /// simulation method. A run without a trace on the exact path takes the
  /// fused loop when it applies (fused()); the numbers are the diagram's.
  RunResult Run(
      const ControllerParameters& S,
      bool record_trace = false,
      std::optional<plants::SimulationMethod> method = std::nullopt) const;
  /// The same run through the block diagram, always (what the fused loop is
  /// checked against, and the benchmark's before).
  RunResult RunOnDiagram(
      const ControllerParameters& S,
      bool record_trace = false,
      std::optional<plants::SimulationMethod> method = std::nullopt) const;
  /// True when Run can take the fused loop (adaptive/fused_loop.h): every
  /// closed loop (not the open loop).
  bool fused() const { return fused_ != nullptr; }

  /// A context at t = 0 with the parameters S (for stepping a long run).
  plants::Context Start(const ControllerParameters& S) const;
  /// Sets one of S in a running context.
  void SetParameter(plants::Context* context,
                    const std::string& name,
                    double value) const;
  /// Advances `context` to `t_end`, calling `sample` at every sample hit (the
  /// hit at the context's starting time included).
  plants::SimulatorSummary Advance(
      plants::Context* context,
      double t_end,
      const std::function<void(const TraceSample&)>& sample) const;
  /// The name of the plant block ("plant") and whether it is modal (a
  /// scenario rescales its modes in a running context).
  bool modal_plant() const { return region_.plant.kind == "modal"; }

 private:
  TraceSample Sample(const plants::Context& c) const;
  void Fill(const plants::Context& c, TraceSample* s) const;
  RunResult RunWith(const ControllerParameters& S,
                    bool record_trace,
                    std::optional<plants::SimulationMethod> method,
                    bool allow_fused) const;
  Region region_;
  bool open_loop_;
  std::shared_ptr<const LoopSignals> signals_;
  std::unique_ptr<plants::Diagram> diagram_;
  plants::SignalRef y_p_, y_m_, u_p_, deflection_, K_;
  bool has_deflection_ = false, has_gains_ = false;
  std::unique_ptr<const FusedLoop> fused_;
};

}  // namespace adaptune::adaptive
