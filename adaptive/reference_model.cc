#include "adaptive/reference_model.h"

namespace adaptune::adaptive {

ReferenceModel::ReferenceModel(
    std::string name, double omega, double zeta, double y0, double ydot0)
    : Block(std::move(name)) {
  DeclareInputPort("u_m");
  DeclareOutputPort("y_m");
  DeclareOutputPort("x_m", 2);
  DeclareParameter("omega", omega);
  DeclareParameter("zeta", zeta);
  DeclareContinuousState(Eigen::Vector2d(y0, ydot0));
}

bool ReferenceModel::HasDirectFeedthrough(int /*input_port*/) const {
  return false;
}

void ReferenceModel::CalcOutput(const plants::BlockContext& context,
                                int port,
                                Eigen::Ref<Eigen::VectorXd> y) const {
  if (port == 0) {
    y[0] = context.continuous_state()[0];
  } else {
    y = context.continuous_state();
  }
}

void ReferenceModel::CalcDerivatives(const plants::BlockContext& context,
                                     Eigen::Ref<Eigen::VectorXd> xdot) const {
  const double w = context.parameter(0), z = context.parameter(1);
  const auto x = context.continuous_state();
  xdot[0] = x[1];
  xdot[1] = w * w * (context.scalar_input(0) - x[0]) - 2.0 * z * w * x[1];
}

bool ReferenceModel::GetLinearModel(const Eigen::VectorXd& p,
                                    plants::LinearModel* model) const {
  const double w = p[0], z = p[1];
  model->A = (Eigen::Matrix2d() << 0.0, 1.0, -w * w, -2.0 * z * w).finished();
  model->B = Eigen::Vector2d(0.0, w * w);
  model->C = (Eigen::MatrixXd(3, 2) << 1, 0, 1, 0, 0, 1).finished();
  model->D = Eigen::MatrixXd::Zero(3, 1);
  return true;
}

}  // namespace adaptune::adaptive
