#pragma once
// The exact zero-order-hold step of linear blocks, x[k+1] = Ad x[k] + Bd u[k],
// in independent groups of states: the connected components of the pattern of
// A (a modal plant's modes, a transfer matrix's entries, the reference model
// of each output). A group's ZOH is the whole block's restricted to it (the
// exponential of a block-diagonal matrix is block diagonal) and costs its own
// size squared instead of the block's. The simulator's exact path and a
// region's fused loop (adaptive/fused_loop.h) both step with it.

#include <cmath>
#include <cstddef>
#include <vector>

#include "plants/block.h"

namespace adaptune::plants {

/// Every group of one run in flat arrays, walked once per sample: each
/// group's state and input indices side by side, its matrices in one array.
class ExactPlan {
 public:
  /// Adds the groups of `model` (its A and B) over a full interval `h` and a
  /// last one `last_h`: the model's state i is x[x_offset + i], the input of
  /// B's column c is signals[input_signal[c]].
  void Add(const LinearModel& model,
           double h,
           double last_h,
           int x_offset,
           const std::vector<int>& input_signal);

  /// The scratch `Step` needs, in doubles.
  size_t work_size() const { return work_size_; }

  /// x <- the state one interval on (the last, shorter one when `last`);
  /// `work` holds work_size() doubles. Returns the sum of the new states'
  /// magnitudes (NaN or infinite when one is).
  double Step(bool last, double* x, const double* signals, double* work) const;

 private:
  struct Group {
    int n = 0, m = 0;  // states, inputs
    size_t at = 0;     // into index_: n state indices, then m signal indices
    size_t full = 0, last = 0;  // into matrix_: [Ad Bd] column-major
    bool contiguous = false;    // the states are x[s], x[s + 1], ...
  };
  static double StepAny(const Group& g,
                        const int* states,
                        const int* inputs,
                        const double* matrix,
                        double* x,
                        const double* signals,
                        double* work);

  // The commonest group, two contiguous states driven by one input (a mode,
  // a second-order reference model), stepped by its own loop: same operations
  // as StepFixed<2>, without the dispatch.
  struct Pair {
    int state = 0, input = 0;  // x[state], x[state + 1]; signals[input]
  };
  std::vector<Pair> pairs_;
  std::vector<double> pair_matrix_;  // per pair [Ad Bd] over h, then last_h
  std::vector<Group> groups_;
  std::vector<int> index_;
  std::vector<double> matrix_;
  size_t work_size_ = 0;  // z and next of the largest group
};

/// The groups of A's states: the connected components of its pattern, each
/// state's indices in increasing order.
std::vector<std::vector<int>> StateGroups(const Eigen::MatrixXd& A);

/// The sum of the entries' magnitudes, in four running sums: NaN or infinite
/// when an entry is, and a bound on each one.
inline double MagnitudeSum(const double* v, size_t n) {
  double s[4] = {0.0, 0.0, 0.0, 0.0};
  size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    for (size_t j = 0; j < 4; ++j) s[j] += std::abs(v[i + j]);
  }
  for (; i < n; ++i) s[0] += std::abs(v[i]);
  return (s[0] + s[1]) + (s[2] + s[3]);
}

/// The entry-by-entry check behind WithinLimit.
bool EveryEntryWithinLimit(const double* v, size_t n, double limit);

/// False when some entry is NaN, infinite or above `limit` in magnitude: only
/// a MagnitudeSum above the limit needs a closer look. Inline: it runs every
/// sample on a few gains or states.
inline bool WithinLimit(const double* v, size_t n, double limit) {
  return MagnitudeSum(v, n) <= limit || EveryEntryWithinLimit(v, n, limit);
}

}  // namespace adaptune::plants
