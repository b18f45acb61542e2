#pragma once
// The direct model-reference adaptive controller of Gao et al. eqs. 1-4, as a
// sampled (digital) block:
//   r~ = [e_y, x_m, u_m],  e_y = y_m - y_p,  u_p = K r~,  K = K_P + K_I (eqs.
//   1, 2) dK_I/dt = -sigma1 K_I + L      e_y r~^T T (eq. 3) dK_P/dt = -sigma2
//   K_P + Ltilde e_y r~^T Tbar                                     (eq. 4)
// K, K_I, K_P are rows of length r + 2 (r = order of the reference model); T
// and Tbar are fixed diagonal weightings. Like Gao et al. (section 4.2),
// adaptune discretises eqs. 3-4 by backward differences with the sample period
// h:
//   K_I[k] = (K_I[k-1] + h L      e_y[k] r~[k]^T T)    / (1 + h sigma1)
//   K_P[k] = (K_P[k-1] + h Ltilde e_y[k] r~[k]^T Tbar) / (1 + h sigma2)
//   u_p[k] = (K_I[k] + K_P[k]) r~[k], held until the next sample (zero-order
//   hold).
// The leak terms are implicit, so the discrete gains stay bounded for any sigma
// >= 0 (a forward difference needs h sigma < 2); the data term uses the sample
// just measured, as a digital controller does. The discrete state is [K_I[k-1],
// K_P[k-1]].

#include <vector>

#include "plants/block.h"

namespace adaptune::adaptive {

struct MracWeights {
  std::vector<double> T;     // diagonal of T, length r + 2
  std::vector<double> Tbar;  // diagonal of Tbar, length r + 2
};

/// Block "controller". Inputs "y_p", "y_m", "x_m" (r), "u_m"; outputs "u_p",
/// "e_y" and "K" = [K_I; K_P] (the gains used at this sample). Parameters
/// "sigma1", "sigma2", "L", "Ltilde" (the set S).
class DirectMrac final : public plants::Block {
 public:
  static constexpr int kMaxRegressor = 8;
  DirectMrac(std::string name,
             int model_order,
             double period,
             const MracWeights& weights,
             double sigma1,
             double sigma2,
             double L,
             double Ltilde);
  int regressor_size() const { return n_; }
  bool HasDirectFeedthrough(int input_port) const override;
  void CalcOutput(const plants::BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;
  void CalcOutputs(const plants::BlockContext& context,
                   Eigen::Ref<Eigen::VectorXd> y) const override;
  void CalcUpdate(const plants::BlockContext& context,
                  Eigen::Ref<Eigen::VectorXd> xd_next) const override;

 private:
  // One sample of eqs. 1-4: the gains (backward differences), r~, e_y, u_p.
  struct Step {
    double KI[kMaxRegressor], KP[kMaxRegressor], r[kMaxRegressor];
    double e = 0.0, u = 0.0;
  };
  void Gains(const plants::BlockContext& context, Step* step) const;
  int n_;
  double T_[kMaxRegressor] = {}, Tbar_[kMaxRegressor] = {};
};

}  // namespace adaptune::adaptive
