#pragma once
// The direct model-reference adaptive controller of Gao et al. eqs. 1-4, as a
// sampled (digital) block, for a square plant of q inputs and q outputs:
//   r~ = [e_y; x_m; u_m],  e_y = y_m - y_p,  u_p = K r~,  K = K_P + K_I (eqs.
//   1, 2) dK_I/dt = -sigma1 K_I + L e_y r~^T T (eq. 3), dK_P/dt = -sigma2 K_P +
//   Ltilde e_y r~^T Tbar (eq. 4)
// with x_m every output's reference state, so r~ has N = q + 2q + q entries and
// K, K_I, K_P are q x N; T and Tbar are fixed diagonal weightings of length N.
// Like Gao et al. (section 4.2), adaptune discretises eqs. 3-4 by backward
// differences with the sample period h:
//   K_I[k] = (K_I[k-1] + h L      e_y[k] r~[k]^T T)    / (1 + h sigma1)
//   K_P[k] = (K_P[k-1] + h Ltilde e_y[k] r~[k]^T Tbar) / (1 + h sigma2)
//   u_p[k] = (K_I[k] + K_P[k]) r~[k], held until the next sample (zero-order
//   hold).
// The leak terms are implicit, so the discrete gains stay bounded for any sigma
// >= 0 (a forward difference needs h sigma < 2); the data term uses the sample
// just measured, as a digital controller does. The discrete state is [K_I[k-1],
// K_P[k-1]], each row by row. For q = 1 this is the antenna's SISO law.

#include <vector>

#include "plants/block.h"

namespace adaptune::adaptive {

struct MracWeights {
  std::vector<double> T;     // diagonal of T, length N = 4q
  std::vector<double> Tbar;  // diagonal of Tbar, length N
};

/// Block "controller". Inputs "y_p" (q), "y_m" (q), "x_m" (2q), "u_m" (q);
/// outputs "u_p" (q), "e_y" (q) and "K" = [K_I; K_P] (the gains used at this
/// sample, 2 q N). Parameters "sigma1", "sigma2", "L", "Ltilde" (the set S).
class DirectMrac final : public plants::Block {
 public:
  static constexpr int kMaxOutputs = 8;
  static constexpr int kMaxRegressor = 4 * kMaxOutputs;
  /// The SISO law of the antenna (`model_order` = 2).
  DirectMrac(std::string name,
             int model_order,
             double period,
             const MracWeights& weights,
             double sigma1,
             double sigma2,
             double L,
             double Ltilde);
  /// q outputs, each with a second-order reference model.
  DirectMrac(std::string name,
             int outputs,
             int model_order,
             double period,
             const MracWeights& weights,
             double sigma1,
             double sigma2,
             double L,
             double Ltilde);
  int regressor_size() const { return n_; }
  int outputs() const { return q_; }
  bool HasDirectFeedthrough(int input_port) const override;
  void CalcOutput(const plants::BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;
  void CalcOutputs(const plants::BlockContext& context,
                   Eigen::Ref<Eigen::VectorXd> y) const override;
  /// The new gains are the "K" output of this sample: copied, not recomputed.
  void CalcUpdate(const plants::BlockContext& context,
                  Eigen::Ref<Eigen::VectorXd> xd_next) const override;

  /// One sample of the law on flat arrays (the block and a region's fused
  /// loop share it): `p` = {sigma1, sigma2, L, Ltilde}, `K_old` the gains
  /// [K_I; K_P] of the sample before. Writes this sample's gains to K (2 q N
  /// entries, not aliasing K_old), the control to u_p and the error to e_y
  /// (q each). Returns the sum of the new gains' magnitudes, added as they
  /// are computed: a bound on each gain, NaN or infinite when one is (the
  /// divergence check of the fused loop, which reading K back would make wait
  /// on the stores just made).
  double Step(const double* p,
              const double* y_p,
              const double* y_m,
              const double* x_m,
              const double* u_m,
              const double* K_old,
              double* K,
              double* u_p,
              double* e_y) const;

 private:
  int q_;  // outputs = inputs
  int n_;  // regressor entries, N
  double T_[kMaxRegressor] = {}, Tbar_[kMaxRegressor] = {};
};

}  // namespace adaptune::adaptive
