#include "plants/simulator.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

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

// The exact path steps each linear block's states in independent groups: the
// connected components of the pattern of A (a modal plant's modes, a transfer
// matrix's entries, the reference model of each output). A group's ZOH is the
// same as the whole block's restricted to it (exp of a block-diagonal matrix is
// block diagonal), and costs its own size squared instead of the block's.
struct ExactGroup {
  std::vector<int> states;  // indices into Context::continuous_state
  std::vector<int> inputs;  // indices into Context::signals (columns of B used)
  std::vector<double> full, last;  // [Ad Bd], column-major, over h and last_h
};

std::vector<std::vector<int>> StateGroups(const Eigen::MatrixXd& A) {
  const int n = static_cast<int>(A.rows());
  std::vector<int> parent(n);
  for (int i = 0; i < n; ++i) parent[i] = i;
  auto root = [&parent](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (A(i, j) != 0.0) parent[root(i)] = root(j);
    }
  }
  std::vector<std::vector<int>> groups;
  std::vector<int> index(n, -1);
  for (int i = 0; i < n; ++i) {
    const int r = root(i);
    if (index[r] < 0) {
      index[r] = static_cast<int>(groups.size());
      groups.emplace_back();
    }
    groups[index[r]].push_back(i);
  }
  return groups;
}

std::vector<double> Stacked(const DiscretizedModel& d) {
  const Eigen::Index n = d.Ad.rows();
  std::vector<double> m(static_cast<size_t>(n * (n + d.Bd.cols())));
  Eigen::Map<Eigen::MatrixXd>(m.data(), n, n) = d.Ad;
  Eigen::Map<Eigen::MatrixXd>(m.data() + n * n, n, d.Bd.cols()) = d.Bd;
  return m;
}

// The groups of one linear model, states and inputs numbered within the
// model: a pure function of (A, B, h, last_h).
std::vector<ExactGroup> GroupsOf(const LinearModel& model,
                                 double h,
                                 double last_h) {
  std::vector<ExactGroup> groups;
  for (const auto& states : StateGroups(model.A)) {
    const int n = static_cast<int>(states.size());
    std::vector<int> columns;
    for (int j = 0; j < model.B.cols(); ++j) {
      bool used = false;
      for (int i : states) used = used || model.B(i, j) != 0.0;
      if (used) columns.push_back(j);
    }
    LinearModel sub;
    sub.A.resize(n, n);
    sub.B.resize(n, static_cast<Eigen::Index>(columns.size()));
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) sub.A(i, j) = model.A(states[i], states[j]);
      for (size_t c = 0; c < columns.size(); ++c)
        sub.B(i, static_cast<Eigen::Index>(c)) = model.B(states[i], columns[c]);
    }
    ExactGroup g;
    g.states = states;
    g.inputs = columns;
    g.full = Stacked(DiscretizeZeroOrderHold(sub, h));
    if (std::abs(last_h - h) > 1e-12 * h)
      g.last = Stacked(DiscretizeZeroOrderHold(sub, last_h));
    groups.push_back(std::move(g));
  }
  return groups;
}

// GroupsOf, remembered: a learning session runs the same plant hundreds of
// times and only the controller's parameters change, so the matrix
// exponentials are computed once. Keyed by the model itself (an exact
// comparison), per thread, the oldest of kCacheSize entries replaced.
const std::vector<ExactGroup>& CachedGroupsOf(const LinearModel& model,
                                              double h,
                                              double last_h) {
  struct Entry {
    Eigen::MatrixXd A, B;
    double h = 0.0, last_h = 0.0;
    std::vector<ExactGroup> groups;
  };
  constexpr size_t kCacheSize = 16;
  thread_local std::vector<Entry> cache;
  thread_local size_t next = 0;
  for (const auto& e : cache) {
    if (e.h == h && e.last_h == last_h && e.A.rows() == model.A.rows() &&
        e.B.cols() == model.B.cols() && e.A == model.A && e.B == model.B)
      return e.groups;
  }
  Entry e{model.A, model.B, h, last_h, GroupsOf(model, h, last_h)};
  if (cache.size() < kCacheSize) {
    cache.push_back(std::move(e));
    return cache.back().groups;
  }
  cache[next] = std::move(e);
  const size_t at = next;
  next = (next + 1) % kCacheSize;
  return cache[at].groups;
}

// Every group of one run in flat arrays, walked once per sample: each group's
// state and input indices side by side, its matrices in one array.
class ExactPlan {
 public:
  /// Adds the groups of block `b`, numbered into the context (the block's
  /// inputs' entries stacked port by port).
  void Add(const Diagram& diagram,
           int b,
           const LinearModel& model,
           double h,
           double last_h) {
    const BlockLayout& l = diagram.layout(b);
    std::vector<int> input_signal;
    for (size_t p = 0; p < l.input_offset.size(); ++p) {
      for (int i = 0; i < l.input_size[p]; ++i)
        input_signal.push_back(l.input_offset[p] + i);
    }
    for (const ExactGroup& g : CachedGroupsOf(model, h, last_h)) {
      Group f;
      f.n = static_cast<int>(g.states.size());
      f.m = static_cast<int>(g.inputs.size());
      f.at = index_.size();
      for (int i : g.states) index_.push_back(l.x_offset + i);
      for (int c : g.inputs)
        index_.push_back(input_signal[static_cast<size_t>(c)]);
      f.contiguous = true;
      for (int i = 1; i < f.n; ++i)
        f.contiguous = f.contiguous && index_[f.at + i] == index_[f.at] + i;
      f.full = matrix_.size();
      matrix_.insert(matrix_.end(), g.full.begin(), g.full.end());
      f.last = f.full;
      if (!g.last.empty()) {
        f.last = matrix_.size();
        matrix_.insert(matrix_.end(), g.last.begin(), g.last.end());
      }
      groups_.push_back(f);
      work_.resize(std::max(work_.size(), static_cast<size_t>(2 * f.n + f.m)));
    }
  }

  /// x <- the state one interval on (the last, shorter one when `last`).
  /// Returns the sum of the new states' magnitudes (NaN or infinite when one
  /// is).
  double Step(bool last, double* x, const double* signals) {
    double sum = 0.0;
    for (const Group& g : groups_) {
      const double* matrix = matrix_.data() + (last ? g.last : g.full);
      const int* states = index_.data() + g.at;
      const int* inputs = states + g.n;
      switch (g.n) {
        case 1:
          sum += StepFixed<1>(states, inputs, g.m, matrix, x, signals);
          break;
        case 2:
          sum += StepFixed<2>(states, inputs, g.m, matrix, x, signals);
          break;
        case 3:
          sum += StepFixed<3>(states, inputs, g.m, matrix, x, signals);
          break;
        case 4:
          sum += StepFixed<4>(states, inputs, g.m, matrix, x, signals);
          break;
        default:
          sum += StepAny(g, states, inputs, matrix, x, signals);
      }
    }
    return sum;
  }

 private:
  struct Group {
    int n = 0, m = 0;  // states, inputs
    size_t at = 0;     // into index_: n state indices, then m signal indices
    size_t full = 0, last = 0;  // into matrix_: [Ad Bd] column-major
    bool contiguous = false;    // the states are x[s], x[s + 1], ...
  };

  // A group of N states, N known at compile time: the sums stay in registers
  // (modes and second-order models are N = 2).
  template <int N>
  static double StepFixed(const int* states,
                          const int* inputs,
                          int m,
                          const double* matrix,
                          double* x,
                          const double* signals) {
    double z[N], next[N];
    for (int i = 0; i < N; ++i) z[i] = x[states[i]];
    for (int i = 0; i < N; ++i) next[i] = matrix[i] * z[0];
    for (int j = 1; j < N; ++j) {
      for (int i = 0; i < N; ++i) next[i] += matrix[j * N + i] * z[j];
    }
    const double* column = matrix + N * N;
    for (int j = 0; j < m; ++j, column += N) {
      const double u = signals[inputs[j]];
      for (int i = 0; i < N; ++i) next[i] += column[i] * u;
    }
    double sum = 0.0;
    for (int i = 0; i < N; ++i) {
      x[states[i]] = next[i];
      sum += std::abs(next[i]);
    }
    return sum;
  }

  // Any N: Eigen's matrix-vector product, straight from the state when the
  // states are contiguous.
  double StepAny(const Group& g,
                 const int* states,
                 const int* inputs,
                 const double* matrix,
                 double* x,
                 const double* signals) {
    const int n = g.n, m = g.m;
    double* z = work_.data();
    double* next = z + n + m;
    Eigen::Map<Eigen::VectorXd> result(next, n);
    if (g.contiguous) {
      result.noalias() = Eigen::Map<const Eigen::MatrixXd>(matrix, n, n) *
                         Eigen::Map<const Eigen::VectorXd>(x + states[0], n);
      const double* column = matrix + n * n;
      for (int j = 0; j < m; ++j, column += n) {
        const double u = signals[inputs[j]];
        for (int i = 0; i < n; ++i) next[i] += column[i] * u;
      }
    } else {
      for (int i = 0; i < n; ++i) z[i] = x[states[i]];
      for (int j = 0; j < m; ++j) z[n + j] = signals[inputs[j]];
      result.noalias() = Eigen::Map<const Eigen::MatrixXd>(matrix, n, n + m) *
                         Eigen::Map<const Eigen::VectorXd>(z, n + m);
    }
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
      x[states[i]] = next[i];
      sum += std::abs(next[i]);
    }
    return sum;
  }

  std::vector<Group> groups_;
  std::vector<int> index_;
  std::vector<double> matrix_;
  std::vector<double> work_;  // z and next of the largest group
};

// False when some entry is NaN, infinite or above `limit` in magnitude. The
// sum of magnitudes (four running sums) is NaN or infinite when an entry is,
// and bounds each one; only a sum above the limit needs a closer look.
bool WithinLimit(const Eigen::VectorXd& v, double limit) {
  const double* p = v.data();
  const Eigen::Index n = v.size();
  double s[4] = {0.0, 0.0, 0.0, 0.0};
  Eigen::Index i = 0;
  for (; i + 4 <= n; i += 4) {
    for (int j = 0; j < 4; ++j) s[j] += std::abs(p[i + j]);
  }
  for (; i < n; ++i) s[0] += std::abs(p[i]);
  if ((s[0] + s[1]) + (s[2] + s[3]) <= limit) return true;
  for (i = 0; i < n; ++i) {
    if (!(std::abs(p[i]) <= limit)) return false;
  }
  return true;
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
      exact.Add(diagram, b, model, h, last_h);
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
                     context->signals.data());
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
        continuous >= 0.0
            ? continuous <= options.divergence_limit ||
                  WithinLimit(context->continuous_state,
                              options.divergence_limit)
            : WithinLimit(context->continuous_state, options.divergence_limit);
    if (!continuous_ok ||
        !WithinLimit(context->discrete_state, options.divergence_limit)) {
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
