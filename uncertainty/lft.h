#pragma once
// Linear fractional transformations at one frequency (complex matrices), the
// algebra of Lim, "Closed form solution for minimum norm model-validating
// uncertainty":
//   F_u(P, Delta) = P22 + P21 Delta (I - P11 Delta)^-1 P12             (eq. 4)
//   F_l(P, K)     = P11 + P12 K (I - P22 K)^-1 P21
// and, for the closed loop u = K y + r around the augmented plant
//   eta = P11 xi + P12 u,  y = P21 xi + P22 u + n,  xi = Delta eta,
// the matrix R of Lemma 1 (eq. 10) that maps (xi, r, n) to (eta, y, u), the
// nominal closed loop T(0) (eq. 17) and T(Delta) (eq. 8).

#include <Eigen/Dense>
#include <complex>

namespace adaptune::uncertainty {

using Complex = std::complex<double>;
using Matrix = Eigen::MatrixXcd;
using Vector = Eigen::VectorXcd;

/// The augmented plant P at one frequency, partitioned: P11 is n_eta x n_xi,
/// P12 n_eta x n_u, P21 n_y x n_xi, P22 n_y x n_u (P22 is the nominal plant).
struct AugmentedPlant {
  Matrix P11, P12, P21, P22;
  int n_eta() const { return static_cast<int>(P11.rows()); }
  int n_xi() const { return static_cast<int>(P11.cols()); }
  int n_y() const { return static_cast<int>(P21.rows()); }
  int n_u() const { return static_cast<int>(P12.cols()); }
};

/// The inverse of a square matrix: for sizes 1 to 4 Eigen's closed forms (no
/// allocation beyond the result, no pivoting loop), else partial-pivot LU.
/// The uncertainty learner's loops are that small, at 10^5 frequencies.
Matrix Inverse(const Matrix& A);

Matrix UpperLft(const AugmentedPlant& P, const Matrix& Delta);
Matrix LowerLft(const AugmentedPlant& P, const Matrix& K);

/// R = [R11 R12; R21 R22] of Lemma 1: (eta; [y; u]) = R (xi; [r; n]).
struct LemmaOne {
  Matrix R11;  // n_eta x n_xi:  F_l(P, K)
  Matrix R12;  // n_eta x (n_u + n_y):  P12 (I - K P22)^-1 [I K]
  Matrix R21;  // (n_y + n_u) x n_xi:  [I; K] (I - P22 K)^-1 P21
  Matrix R22;  // (n_y + n_u) x (n_u + n_y):  T(0)
};
LemmaOne ClosedLoopR(const AugmentedPlant& P, const Matrix& K);

/// T(0) (eq. 17): [y; u] = T(0) [r; n] for the nominal plant P22 and K.
Matrix NominalT(const Matrix& P22, const Matrix& K);
/// T(Delta) (eq. 8), the closed loop of F_u(P, Delta) and K.
Matrix PerturbedT(const AugmentedPlant& P,
                  const Matrix& K,
                  const Matrix& Delta);

}  // namespace adaptune::uncertainty
