#include "uncertainty/lft.h"

namespace adaptune::uncertainty {
namespace {

Matrix Identity(Eigen::Index n) { return Matrix::Identity(n, n); }

// The closed loop of a plant G (n_y x n_u) and K (n_u x n_y), eq. 8 / 17.
Matrix TwoBlock(const Matrix& G, const Matrix& K) {
  const auto ny = G.rows(), nu = G.cols();
  const Matrix So = (Identity(ny) - G * K).inverse();  // output side
  const Matrix Si = (Identity(nu) - K * G).inverse();  // input side
  Matrix T(ny + nu, nu + ny);
  T.topLeftCorner(ny, nu) = So * G;
  T.topRightCorner(ny, ny) = So;
  T.bottomLeftCorner(nu, nu) = Si;
  T.bottomRightCorner(nu, ny) = Si * K;
  return T;
}

}  // namespace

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
  LemmaOne R;
  R.R11 = LowerLft(P, K);
  Matrix IK(nu, nu + ny);
  IK << Identity(nu), K;
  R.R12 = P.P12 * (Identity(nu) - K * P.P22).inverse() * IK;
  Matrix I_K(ny + nu, ny);
  I_K << Identity(ny), K;
  R.R21 = I_K * (Identity(ny) - P.P22 * K).inverse() * P.P21;
  R.R22 = NominalT(P.P22, K);
  return R;
}

Matrix NominalT(const Matrix& P22, const Matrix& K) { return TwoBlock(P22, K); }

Matrix PerturbedT(const AugmentedPlant& P,
                  const Matrix& K,
                  const Matrix& Delta) {
  return TwoBlock(UpperLft(P, Delta), K);
}

}  // namespace adaptune::uncertainty
