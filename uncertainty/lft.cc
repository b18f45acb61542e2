#include "uncertainty/lft.h"

namespace adaptune::uncertainty {
namespace {

Matrix Identity(Eigen::Index n) { return Matrix::Identity(n, n); }

// The closed loop of a plant G (n_y x n_u) and K (n_u x n_y), eq. 8 / 17,
// from its two sensitivities So = (I - G K)^-1 (output side) and
// Si = (I - K G)^-1 (input side).
Matrix TwoBlock(const Matrix& G,
                const Matrix& K,
                const Matrix& So,
                const Matrix& Si) {
  const auto ny = G.rows(), nu = G.cols();
  Matrix T(ny + nu, nu + ny);
  T.topLeftCorner(ny, nu) = So * G;
  T.topRightCorner(ny, ny) = So;
  T.bottomLeftCorner(nu, nu) = Si;
  T.bottomRightCorner(nu, ny) = Si * K;
  return T;
}

Matrix TwoBlock(const Matrix& G, const Matrix& K) {
  return TwoBlock(G, K, (Identity(G.rows()) - G * K).inverse(),
                  (Identity(G.cols()) - K * G).inverse());
}

template <int N>
Matrix FixedInverse(const Matrix& A) {
  const Eigen::Matrix<Complex, N, N> fixed = A;
  return fixed.inverse();
}

}  // namespace

Matrix Inverse(const Matrix& A) {
  switch (A.rows()) {
    case 1:
      return FixedInverse<1>(A);
    case 2:
      return FixedInverse<2>(A);
    case 3:
      return FixedInverse<3>(A);
    case 4:
      return FixedInverse<4>(A);
    default:
      return A.inverse();
  }
}

Matrix UpperLft(const AugmentedPlant& P, const Matrix& Delta) {
  const Matrix inner = (Identity(P.n_eta()) - P.P11 * Delta).inverse();
  return P.P22 + P.P21 * Delta * inner * P.P12;
}

Matrix LowerLft(const AugmentedPlant& P, const Matrix& K) {
  const Matrix inner = (Identity(P.n_y()) - P.P22 * K).inverse();
  return P.P11 + P.P12 * K * inner * P.P21;
}

LemmaOne ClosedLoopR(const AugmentedPlant& P, const Matrix& K) {
  const int ny = P.n_y(), nu = P.n_u();
  // Each sensitivity once: every block of R is made of these two.
  const Matrix So = Inverse(Identity(ny) - P.P22 * K);
  const Matrix Si = Inverse(Identity(nu) - K * P.P22);
  LemmaOne R;
  R.R11 = P.P11 + P.P12 * K * So * P.P21;  // F_l(P, K)
  Matrix IK(nu, nu + ny);
  IK << Identity(nu), K;
  R.R12 = P.P12 * Si * IK;
  Matrix I_K(ny + nu, ny);
  I_K << Identity(ny), K;
  R.R21 = I_K * So * P.P21;
  R.R22 = TwoBlock(P.P22, K, So, Si);
  return R;
}

Matrix NominalT(const Matrix& P22, const Matrix& K) { return TwoBlock(P22, K); }

Matrix PerturbedT(const AugmentedPlant& P,
                  const Matrix& K,
                  const Matrix& Delta) {
  return TwoBlock(UpperLft(P, Delta), K);
}

}  // namespace adaptune::uncertainty
