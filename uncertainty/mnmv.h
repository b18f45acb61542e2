#pragma once
// Minimum norm model-validating uncertainty at one frequency (Lim, section 3.3;
// the open loop of section 4 is K = 0). Given the augmented plant P, the
// controller K, the command r, the noise estimate n and the measured y, u:
//   e_o = [y; u] - T(0) [r; n]                                      (eq. 19)
//   M12 = R12 [r; n]                                                 (eq. 20)
//   validation: P21 Delta (I - R11 Delta)^-1 M12 = (I - P22 K) e_o^y (eq. 31)
//   P21 = U S V*, w = P21^+ (I - P22 K) e_o^y                        (eqs.
//   33-35) y = w + phi, x = M12 + R11 y, phi in the null space of P21      (eq.
//   40) delta = max_j |y_j| / |x_j| over the blocks, attained by Delta_j = y_j
//   x_j^* / |x_j|^2 (a rank-one Lemma 2 construction).
// The result carries the residual of eq. 31 with the constructed Delta, so the
// bound is checked, not assumed.

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "uncertainty/lft.h"

namespace adaptune::uncertainty {

/// Delta_j is m x n: it maps eta_j (n long) to xi_j (m long).
struct BlockSize {
  int m = 1, n = 1;
};

/// One frequency of measured data.
struct FrequencyPoint {
  double omega = 0.0;  // rad/s
  AugmentedPlant P;
  std::optional<Matrix> K;  // absent: open loop (K = 0)
  Vector r, n, y, u;        // n: zero when empty; u: r when empty (open loop)
};

struct MnmvOptions {
  bool optimise_phi = false;          // use the null-space freedom (n_xi > n_y)
  double rank_tolerance = 1e-10;      // relative, for the rank of P21
  double singular_tolerance = 1e-12;  // relative, for I - R11 Delta
  int max_evaluations = 400;          // of the phi optimiser (per frequency)
};

/// A paper assumption that fails at a frequency: the message names the
/// frequency and the assumption.
class AssumptionError : public std::runtime_error {
 public:
  AssumptionError(int assumption, const std::string& what)
      : std::runtime_error(what), assumption_(assumption) {}
  int assumption() const { return assumption_; }

 private:
  int assumption_;
};

struct Bound {
  double delta = 0.0;          // max over blocks
  std::vector<double> blocks;  // |y_j| / |x_j|
  double residual = 0.0;       // |eq. 31 left - right| / |right| with Delta
  Matrix Delta;                // block diagonal, attains delta
  Vector phi;                  // the null-space vector used
};

struct MnmvResult {
  double omega = 0.0;
  Bound at_zero;                   // phi = 0
  std::optional<Bound> optimised;  // with options.optimise_phi and n_xi > n_y
  const Bound& best() const {
    return optimised && optimised->delta < at_zero.delta ? *optimised : at_zero;
  }
};

/// Checks dimensions (std::invalid_argument naming the frequency and matrix)
/// and assumptions 1, 2, 4 and 5 (AssumptionError), then solves.
MnmvResult SolveMnmv(const FrequencyPoint& point,
                     const std::vector<BlockSize>& blocks,
                     const MnmvOptions& options = {});

/// The bound for phi = N c, N the orthonormal null-space basis of P21 (the
/// last n_xi - n_y right singular vectors), c given as 2 (n_xi - n_y) reals
/// (re, im, re, im, ...): for checking the optimiser against other searches.
Bound BoundAtNullCoefficients(const FrequencyPoint& point,
                              const std::vector<BlockSize>& blocks,
                              const std::vector<double>& c,
                              const MnmvOptions& options = {});

/// Largest singular value.
double SigmaMax(const Matrix& A);

}  // namespace adaptune::uncertainty
