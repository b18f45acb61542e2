#include "plants/simulator.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "plants/exact_plan.h"
#include "plants/primitives.h"

namespace adaptune::plants {

std::string ToString(SimulationMethod method) {
  switch (method) {
    case SimulationMethod::kAuto:
      return "auto";
    case SimulationMethod::kCvode:
      return "cvode";
    case SimulationMethod::kExactZoh:
      return "exact";
  }
  return "auto";
}

bool FromString(const std::string& text, SimulationMethod* method) {
  for (auto m : {SimulationMethod::kAuto, SimulationMethod::kCvode,
                 SimulationMethod::kExactZoh}) {
    if (ToString(m) == text) {
      *method = m;
      return true;
    }
  }
  return false;
}

std::string ToString(Termination termination) {
  switch (termination) {
    case Termination::kNotRun:
      return "not_run";
    case Termination::kFinished:
      return "finished";
    case Termination::kDiverged:
      return "diverged";
    case Termination::kSolverFailed:
      return "solver_failed";
  }
  return "not_run";
}

bool FromString(const std::string& text, Termination* termination) {
  for (auto t : {Termination::kNotRun, Termination::kFinished,
                 Termination::kDiverged, Termination::kSolverFailed}) {
    if (ToString(t) == text) {
      *termination = t;
      return true;
    }
  }
  return false;
}

bool SimulatorOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& text) {
    if (why != nullptr) *why = text;
    return false;
  };
  if (!(t_final > 0.0) || !std::isfinite(t_final))
    return fail("t_final must be a positive number");
  if (!(output_period >= 0.0)) return fail("output_period must be >= 0");
  if (!(cvode.rtol > 0.0) || !(cvode.atol > 0.0))
    return fail("rtol and atol must be positive");
  if (!(cvode.max_step >= 0.0)) return fail("max_step must be >= 0");
  if (cvode.max_num_steps <= 0) return fail("max_num_steps must be positive");
  if (!(divergence_limit > 0.0))
    return fail("divergence_limit must be positive");
  return true;
}

std::string SimulatorSummary::BriefReport() const {
  std::ostringstream out;
  out << "simulation " << ToString(termination) << " (" << ToString(method)
      << "), t = " << t_end << " s, " << sample_hits << " sample hits, "
      << steps << " steps, " << rhs_evaluations << " rhs evaluations";
  return out.str();
}

std::string SimulatorSummary::FullReport() const {
  std::ostringstream out;
  out << "Simulation summary\n"
      << "  termination          " << ToString(termination) << "\n"
      << "  message              " << message << "\n"
      << "  method               " << ToString(method) << "\n"
      << "  time reached         " << t_end << " s\n"
      << "  sample hits          " << sample_hits << "\n"
      << "  steps                " << steps << "\n"
      << "  rhs evaluations      " << rhs_evaluations << "\n"
      << "  error test failures  " << error_test_failures << "\n";
  return out.str();
}

namespace {

// The block whose output port starts at `offset` in Context::signals.
int SourceBlock(const Diagram& diagram, int offset) {
  for (int b = 0; b < diagram.num_blocks(); ++b) {
    for (int o : diagram.layout(b).output_offset) {
      if (o == offset) return b;
    }
  }
  return -1;
}

// Which outputs are constant between sample hits: those of discrete blocks, and
// of stateless blocks whose inputs are all such outputs.
std::vector<bool> HeldBlocks(const Diagram& diagram) {
  const int n = diagram.num_blocks();
  std::vector<bool> held(n, false);
  for (int b : diagram.evaluation_order()) {
    const Block& block = diagram.block(b);
    if (block.is_discrete()) {
      held[b] = true;
    } else if (block.num_continuous_states() == 0) {
      bool all = true;
      for (int p = 0; p < static_cast<int>(block.input_ports().size()); ++p) {
        if (!block.HasDirectFeedthrough(p)) continue;
        all = all &&
              held[SourceBlock(diagram, diagram.layout(b).input_offset[p])];
      }
      held[b] = all;
    }
  }
  return held;
}

}  // namespace

bool SupportsExactZoh(const Diagram& diagram, std::string* why) {
  const auto held = HeldBlocks(diagram);
  if (diagram.sample_periods().empty() && diagram.num_continuous_states() > 0) {
    if (why)
      *why = "the diagram has no sampled (discrete) block to hold the inputs";
    return false;
  }
  for (int b = 0; b < diagram.num_blocks(); ++b) {
    const Block& block = diagram.block(b);
    if (block.num_continuous_states() == 0) continue;
    LinearModel model;
    if (!block.GetLinearModel(block.default_parameters(), &model)) {
      if (why)
        *why = "block '" + block.name() + "' is not linear time-invariant";
      return false;
    }
    for (size_t p = 0; p < block.input_ports().size(); ++p) {
      const int src = SourceBlock(diagram, diagram.layout(b).input_offset[p]);
      if (!held[src]) {
        if (why) {
          *why = "input '" + block.name() + "." + block.input_ports()[p].name +
                 "' is not held between sample hits (it comes from '" +
                 diagram.block(src).name() + "')";
        }
        return false;
      }
    }
  }
  return true;
}

SimulatorSummary Simulate(const Diagram& diagram,
                          const SimulatorOptions& options,
                          Context* context,
                          const SimulationObserver& observer) {
  std::string why;
  if (!options.IsValid(&why))
    throw std::invalid_argument("simulator options: " + why);
  SimulatorSummary summary;

  // The hit grid: the shortest sample period; every other period must be a
  // multiple of it.
  double h = options.output_period;
  const auto& periods = diagram.sample_periods();
  if (!periods.empty()) {
    h = periods.front();
    if (options.output_period > 0.0 && options.output_period < h)
      h = options.output_period;
  }
  if (!(h > 0.0)) {
    throw std::invalid_argument(
        "a diagram without discrete blocks needs options.output_period > 0");
  }
  const int n = diagram.num_blocks();
  std::vector<long> ratio(n, 0);
  for (int b = 0; b < n; ++b) {
    const double T = diagram.block(b).period();
    if (T <= 0.0) continue;
    ratio[b] = std::lround(T / h);
    if (ratio[b] < 1 || std::abs(ratio[b] * h - T) > 1e-9 * T) {
      throw std::invalid_argument("block '" + diagram.block(b).name() +
                                  "': sample period " + std::to_string(T) +
                                  " s is not a multiple of the base period " +
                                  std::to_string(h) + " s");
    }
  }

  SimulationMethod method = options.method;
  if (method == SimulationMethod::kAuto) {
    method = SupportsExactZoh(diagram, nullptr) ? SimulationMethod::kExactZoh
                                                : SimulationMethod::kCvode;
  } else if (method == SimulationMethod::kExactZoh &&
             !SupportsExactZoh(diagram, &why)) {
    throw std::invalid_argument(
        "the exact zero-order-hold path does not apply: " + why);
  }
  if (diagram.num_continuous_states() == 0)
    method = SimulationMethod::kExactZoh;
  summary.method = method;

  const double t0 = context->time;
  const double tf = options.t_final;
  const long intervals =
      std::max(0L, static_cast<long>(std::ceil((tf - t0) / h - 1e-9)));
  const double last_h = tf - (t0 + (intervals - 1) * h);

  ExactPlan exact;
  if (method == SimulationMethod::kExactZoh) {
    for (int b = 0; b < n; ++b) {
      const Block& block = diagram.block(b);
      if (block.num_continuous_states() == 0) continue;
      LinearModel model;
      block.GetLinearModel(context->parameters[b], &model);
      // The block's inputs' entries, stacked port by port.
      const BlockLayout& l = diagram.layout(b);
      std::vector<int> input_signal;
      for (size_t p = 0; p < l.input_offset.size(); ++p) {
        for (int i = 0; i < l.input_size[p]; ++i)
          input_signal.push_back(l.input_offset[p] + i);
      }
      exact.Add(model, h, last_h, l.x_offset, input_signal);
    }
  }
  std::unique_ptr<CvodeIntegrator> cvode;
  if (method != SimulationMethod::kExactZoh &&
      diagram.num_continuous_states() > 0) {
    cvode = std::make_unique<CvodeIntegrator>(
        diagram.num_continuous_states(),
        [&diagram, context](double t, const double* x, double* xdot) {
          context->time = t;
          context->continuous_state = Eigen::Map<const Eigen::VectorXd>(
              x, diagram.num_continuous_states());
          diagram.CalcOutputs(context, nullptr);
          Eigen::Map<Eigen::VectorXd> dx(xdot, diagram.num_continuous_states());
          diagram.CalcDerivatives(*context, dx);
          return dx.allFinite() ? 0 : 1;
        },
        options.cvode);
  }

  std::vector<bool> hit(n, false);
  bool multirate = false;  // some block samples less often than every hit
  for (int b = 0; b < n; ++b) {
    hit[b] = ratio[b] > 0;
    multirate = multirate || ratio[b] > 1;
  }
  std::vector<double> work(exact.work_size());
  Eigen::VectorXd x = context->continuous_state;
  for (long k = 0;; ++k) {
    const double t_k = k < intervals ? t0 + k * h : tf;
    context->time = t_k;
    if (multirate) {
      for (int b = 0; b < n; ++b) hit[b] = ratio[b] > 0 && k % ratio[b] == 0;
    }
    diagram.CalcOutputs(context, &hit);
    if (observer) observer(diagram, *context);
    ++summary.sample_hits;
    summary.t_end = t_k;
    if (k >= intervals) {
      summary.termination = Termination::kFinished;
      summary.message = "reached t_final";
      break;
    }
    diagram.CalcDiscreteUpdates(context, hit);
    const double t_next = k + 1 < intervals ? t0 + (k + 1) * h : tf;

    // The sum of the continuous states' magnitudes, when the step gives it.
    double continuous = -1.0;
    if (method == SimulationMethod::kExactZoh) {
      continuous =
          exact.Step(k + 1 == intervals, context->continuous_state.data(),
                     context->signals.data(), work.data());
      ++summary.steps;
    } else if (cvode) {
      x = context->continuous_state;
      cvode->Reset(t_k, x.data());
      const bool ok = cvode->AdvanceTo(t_next, x.data());
      summary.steps = cvode->steps();
      summary.rhs_evaluations = cvode->rhs_evaluations();
      summary.error_test_failures = cvode->error_test_failures();
      context->continuous_state = x;
      if (!ok) {
        summary.termination = Termination::kSolverFailed;
        summary.message = cvode->last_error();
        break;
      }
    }
    context->time = t_next;
    const bool continuous_ok =
        continuous >= 0.0 ? continuous <= options.divergence_limit ||
                                WithinLimit(context->continuous_state.data(),
                                            context->continuous_state.size(),
                                            options.divergence_limit)
                          : WithinLimit(context->continuous_state.data(),
                                        context->continuous_state.size(),
                                        options.divergence_limit);
    if (!continuous_ok || !WithinLimit(context->discrete_state.data(),
                                       context->discrete_state.size(),
                                       options.divergence_limit)) {
      const bool finite = context->continuous_state.allFinite() &&
                          context->discrete_state.allFinite();
      summary.termination = Termination::kDiverged;
      summary.t_end = t_next;
      char at[32];
      std::snprintf(at, sizeof(at), "%g s", t_next);
      summary.message = finite ? std::string(
                                     "a state exceeded the divergence "
                                     "limit at t = ") +
                                     at
                               : std::string(
                                     "a state became NaN or infinite at "
                                     "t = ") +
                                     at;
      break;
    }
  }
  return summary;
}

}  // namespace adaptune::plants
