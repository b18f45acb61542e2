#pragma once
// Simulates a diagram: sampled (zero-order-hold) discrete blocks at their
// sample hits, the continuous part between hits either by SUNDIALS CVODE or,
// when every continuous block is linear and its inputs are held between hits,
// by the exact zero-order-hold discretisation (matrix exponential).
//
// One Options, one Summary, one free function (Ceres' Solver::Options / Summary
// / Solve()).

#include <functional>
#include <string>

#include "plants/cvode_integrator.h"
#include "plants/diagram.h"

namespace adaptune::plants {

enum class SimulationMethod {
  kAuto,   // exact when the diagram allows it, otherwise CVODE
  kCvode,  // CVODE between sample hits, restarted at each hit (the inputs jump
           // there)
  kExactZoh,  // x[k+1] = Ad x[k] + Bd u[k] per linear block; an error if the
              // diagram does not allow it
};
std::string ToString(SimulationMethod method);
bool FromString(const std::string& text, SimulationMethod* method);

enum class Termination {
  kNotRun,
  kFinished,      // reached t_final
  kDiverged,      // a state left the divergence limit or became NaN / infinite
  kSolverFailed,  // CVODE gave up (message names the CVODE flag)
};
std::string ToString(Termination termination);
bool FromString(const std::string& text, Termination* termination);

struct SimulatorOptions {
  SimulationMethod method = SimulationMethod::kAuto;
  double t_final = 10.0;  // s
  double output_period =
      0.0;             // s; the hit grid of a diagram without discrete blocks
  CvodeOptions cvode;  // tolerances and method of the CVODE path
  double divergence_limit =
      1e8;  // any |state| above this ends the run as kDiverged
  bool IsValid(std::string* why) const;
};

struct SimulatorSummary {
  Termination termination = Termination::kNotRun;
  std::string message = "not run";
  SimulationMethod method = SimulationMethod::kAuto;  // the path actually taken
  double t_end = 0.0;                                 // time reached
  long sample_hits = 0;  // sample instants processed
  long steps = 0;        // CVODE internal steps (exact path: one per interval)
  long rhs_evaluations =
      0;  // CVODE right-hand-side evaluations (exact path: 0)
  long error_test_failures = 0;  // CVODE local error test failures
  bool ok() const { return termination == Termination::kFinished; }
  std::string BriefReport() const;
  std::string FullReport() const;
};

/// Called at every sample hit after all outputs are computed and before the
/// discrete update.
using SimulationObserver = std::function<void(const Diagram&, const Context&)>;

/// True when the exact path applies; otherwise `why` says which block or input
/// prevents it.
bool SupportsExactZoh(const Diagram& diagram, std::string* why);

/// Runs from context->time to options.t_final. Bad options or a diagram that
/// cannot take the requested method throw std::invalid_argument; a numerical
/// failure is a Termination in the summary.
SimulatorSummary Simulate(const Diagram& diagram,
                          const SimulatorOptions& options,
                          Context* context,
                          const SimulationObserver& observer = {});

}  // namespace adaptune::plants
