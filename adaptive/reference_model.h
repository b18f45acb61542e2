#pragma once
// The reference model of the model-reference adaptive controller: a
// second-order system
//   y_m'' + 2 zeta omega y_m' + omega^2 y_m = omega^2 u_m,   x_m = [y_m, y_m']
// Gao et al. section 5 use high damping (zeta = 1.0) and non-zero initial
// conditions.

#include "plants/block.h"

namespace adaptune::adaptive {

/// Block with input "u_m" and outputs "y_m" (1) and "x_m" (2). Parameters
/// "omega" (rad/s), "zeta".
class ReferenceModel final : public plants::Block {
 public:
  ReferenceModel(
      std::string name, double omega, double zeta, double y0, double ydot0);
  bool HasDirectFeedthrough(int input_port) const override;
  void CalcOutput(const plants::BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;
  void CalcDerivatives(const plants::BlockContext& context,
                       Eigen::Ref<Eigen::VectorXd> xdot) const override;
  bool GetLinearModel(const Eigen::VectorXd& parameters,
                      plants::LinearModel* model) const override;
};

}  // namespace adaptune::adaptive
