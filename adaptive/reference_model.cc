#include "adaptive/reference_model.h"

#include <stdexcept>
#include <string>

namespace adaptune::adaptive {

ReferenceModel::ReferenceModel(
    std::string name, double omega, double zeta, double y0, double ydot0)
    : ReferenceModel(std::move(name),
                     std::vector<double>{omega},
                     std::vector<double>{zeta},
                     std::vector<double>{y0},
                     std::vector<double>{ydot0}) {}

ReferenceModel::ReferenceModel(std::string name,
                               const std::vector<double>& omega,
                               const std::vector<double>& zeta,
                               const std::vector<double>& y0,
                               const std::vector<double>& ydot0)
    : Block(std::move(name)), q_(static_cast<int>(omega.size())) {
  if (q_ < 1 || zeta.size() != omega.size() || y0.size() != omega.size() ||
      ydot0.size() != omega.size())
    throw std::invalid_argument(
        "reference: omega, zeta, y0 and ydot0 need one entry per output");
  DeclareInputPort("u_m", q_);
  DeclareOutputPort("y_m", q_);
  DeclareOutputPort("x_m", 2 * q_);
  for (int i = 0; i < q_; ++i) {
    std::string k;  // "", or "_1", "_2", ... (+=: GCC 12 warns on "_" + s)
    if (q_ > 1) {
      k += '_';
      k += std::to_string(i + 1);
    }
    DeclareParameter("omega" + k, omega[i]);
    DeclareParameter("zeta" + k, zeta[i]);
  }
  Eigen::VectorXd x0(2 * q_);
  for (int i = 0; i < q_; ++i) {
    x0[2 * i] = y0[i];
    x0[2 * i + 1] = ydot0[i];
  }
  DeclareContinuousState(x0);
}

bool ReferenceModel::HasDirectFeedthrough(int /*input_port*/) const {
  return false;
}

void ReferenceModel::CalcOutput(const plants::BlockContext& context,
                                int port,
                                Eigen::Ref<Eigen::VectorXd> y) const {
  const auto x = context.continuous_state();
  if (port == 0) {
    for (int i = 0; i < q_; ++i) y[i] = x[2 * i];
  } else {
    y = x;
  }
}

void ReferenceModel::CalcDerivatives(const plants::BlockContext& context,
                                     Eigen::Ref<Eigen::VectorXd> xdot) const {
  const auto x = context.continuous_state();
  const auto u = context.input(0);
  for (int i = 0; i < q_; ++i) {
    const double w = context.parameter(2 * i), z = context.parameter(2 * i + 1);
    xdot[2 * i] = x[2 * i + 1];
    xdot[2 * i + 1] = w * w * (u[i] - x[2 * i]) - 2.0 * z * w * x[2 * i + 1];
  }
}

bool ReferenceModel::GetLinearModel(const Eigen::VectorXd& p,
                                    plants::LinearModel* model) const {
  const int n = 2 * q_;
  model->A = Eigen::MatrixXd::Zero(n, n);
  model->B = Eigen::MatrixXd::Zero(n, q_);
  model->C = Eigen::MatrixXd::Zero(q_ + n, n);
  model->D = Eigen::MatrixXd::Zero(q_ + n, q_);
  for (int i = 0; i < q_; ++i) {
    const double w = p[2 * i], z = p[2 * i + 1];
    model->A(2 * i, 2 * i + 1) = 1.0;
    model->A(2 * i + 1, 2 * i) = -w * w;
    model->A(2 * i + 1, 2 * i + 1) = -2.0 * z * w;
    model->B(2 * i + 1, i) = w * w;
    model->C(i, 2 * i) = 1.0;  // y_m
  }
  model->C.bottomRows(n) = Eigen::MatrixXd::Identity(n, n);  // x_m
  return true;
}

}  // namespace adaptune::adaptive
