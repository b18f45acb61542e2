#pragma once
// The reference model of the model-reference adaptive controller (and the
// set-point filter of the PID): one second-order system per output,
//   y_m,i'' + 2 zeta_i omega_i y_m,i' + omega_i^2 y_m,i = omega_i^2 u_m,i,
//   x_m = [y_m,1, y_m,1', y_m,2, y_m,2', ...]
// Gao et al. section 5 use high damping (zeta = 1.0) and non-zero initial
// conditions.

#include <vector>

#include "plants/block.h"

namespace adaptune::adaptive {

/// Block with input "u_m" (q) and outputs "y_m" (q) and "x_m" (2q).
/// Parameters "omega", "zeta" for one output; "omega_1", "zeta_1", "omega_2",
/// ... for more.
class ReferenceModel final : public plants::Block {
 public:
  ReferenceModel(
      std::string name, double omega, double zeta, double y0, double ydot0);
  ReferenceModel(std::string name,
                 const std::vector<double>& omega,
                 const std::vector<double>& zeta,
                 const std::vector<double>& y0,
                 const std::vector<double>& ydot0);
  int outputs() const { return q_; }
  bool HasDirectFeedthrough(int input_port) const override;
  void CalcOutput(const plants::BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;
  void CalcDerivatives(const plants::BlockContext& context,
                       Eigen::Ref<Eigen::VectorXd> xdot) const override;
  bool GetLinearModel(const Eigen::VectorXd& parameters,
                      plants::LinearModel* model) const override;

 private:
  int q_;
};

}  // namespace adaptune::adaptive
