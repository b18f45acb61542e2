#include "plants/exact_plan.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "plants/primitives.h"

namespace adaptune::plants {

namespace {

struct ExactGroup {
  std::vector<int> states;         // the model's state indices
  std::vector<int> inputs;         // the columns of B the group uses
  std::vector<double> full, last;  // [Ad Bd], column-major, over h and last_h
};

}  // namespace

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

namespace {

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

// A group of N states, N known at compile time: the sums stay in registers
// (modes and second-order models are N = 2).
template <int N>
double StepFixed(const int* states,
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

}  // namespace

void ExactPlan::Add(const LinearModel& model,
                    double h,
                    double last_h,
                    int x_offset,
                    const std::vector<int>& input_signal) {
  for (const ExactGroup& g : CachedGroupsOf(model, h, last_h)) {
    const int x0 = x_offset + g.states[0];
    if (g.states.size() == 2 && g.inputs.size() == 1 &&
        g.states[1] == g.states[0] + 1) {
      pairs_.push_back({x0, input_signal[static_cast<size_t>(g.inputs[0])]});
      pair_matrix_.insert(pair_matrix_.end(), g.full.begin(), g.full.end());
      const auto& last = g.last.empty() ? g.full : g.last;
      pair_matrix_.insert(pair_matrix_.end(), last.begin(), last.end());
      continue;
    }
    Group f;
    f.n = static_cast<int>(g.states.size());
    f.m = static_cast<int>(g.inputs.size());
    f.at = index_.size();
    for (int i : g.states) index_.push_back(x_offset + i);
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
    work_size_ = std::max(work_size_, static_cast<size_t>(2 * f.n + f.m));
  }
}

double ExactPlan::Step(bool last,
                       double* x,
                       const double* signals,
                       double* work) const {
  double sum = 0.0;
  for (size_t i = 0; i < pairs_.size(); ++i) {
    const Pair& p = pairs_[i];
    const double* pm = pair_matrix_.data() + 12 * i + (last ? 6 : 0);
    double* z = x + p.state;
    const double z0 = z[0], z1 = z[1], u = signals[p.input];
    double n0 = pm[0] * z0, n1 = pm[1] * z0;
    n0 += pm[2] * z1;
    n1 += pm[3] * z1;
    n0 += pm[4] * u;
    n1 += pm[5] * u;
    z[0] = n0;
    z[1] = n1;
    double s = 0.0;
    s += std::abs(n0);
    s += std::abs(n1);
    sum += s;
  }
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
        sum += StepAny(g, states, inputs, matrix, x, signals, work);
    }
  }
  return sum;
}

// Any N: Eigen's matrix-vector product, straight from the state when the
// states are contiguous.
double ExactPlan::StepAny(const Group& g,
                          const int* states,
                          const int* inputs,
                          const double* matrix,
                          double* x,
                          const double* signals,
                          double* work) {
  const int n = g.n, m = g.m;
  double* z = work;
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
  if (g.contiguous) {
    Eigen::Map<Eigen::VectorXd>(x + states[0], n) = result;
  } else {
    for (int i = 0; i < n; ++i) x[states[i]] = next[i];
  }
  return result.cwiseAbs().sum();  // vectorised, in several partial sums
}

bool EveryEntryWithinLimit(const double* p, size_t n, double limit) {
  for (size_t i = 0; i < n; ++i) {
    if (!(std::abs(p[i]) <= limit)) return false;
  }
  return true;
}

}  // namespace adaptune::plants
