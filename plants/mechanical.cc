#include "plants/mechanical.h"

#include <cmath>

namespace adaptune::plants {

std::string ToString(MechanicalPlantKind kind) {
  switch (kind) {
    case MechanicalPlantKind::kLinearMsd:
      return "linear-msd";
    case MechanicalPlantKind::kNonlinearMsd:
      return "nonlinear-msd";
    case MechanicalPlantKind::kPendulum:
      return "pendulum";
  }
  return "linear-msd";
}

bool FromString(const std::string& text, MechanicalPlantKind* kind) {
  for (auto k :
       {MechanicalPlantKind::kLinearMsd, MechanicalPlantKind::kNonlinearMsd,
        MechanicalPlantKind::kPendulum}) {
    if (ToString(k) == text) {
      *kind = k;
      return true;
    }
  }
  return false;
}

MechanicalPlant::MechanicalPlant(std::string name,
                                 MechanicalPlantKind kind,
                                 double alpha0,
                                 double alphadot0)
    : Block(std::move(name)), kind_(kind) {
  DeclareInputPort("T");
  DeclareOutputPort("alpha");
  DeclareOutputPort("x", 2);
  DeclareParameter("m", 1.0);
  if (kind == MechanicalPlantKind::kPendulum) {
    DeclareParameter("l", 0.1);
    DeclareParameter("c", 1.0);
    DeclareParameter("g", 9.80665);
  } else {
    DeclareParameter("c", 1.0);
    DeclareParameter("k", 1.0);
  }
  DeclareContinuousState(Eigen::Vector2d(alpha0, alphadot0));
}

bool MechanicalPlant::HasDirectFeedthrough(int /*input_port*/) const {
  return false;
}

void MechanicalPlant::CalcOutput(const BlockContext& context,
                                 int port,
                                 Eigen::Ref<Eigen::VectorXd> y) const {
  if (port == 0) {
    y[0] = context.continuous_state()[0];
  } else {
    y = context.continuous_state();
  }
}

void MechanicalPlant::CalcDerivatives(const BlockContext& context,
                                      Eigen::Ref<Eigen::VectorXd> xdot) const {
  const auto& p = context.parameters();
  const double a = context.continuous_state()[0];
  const double ad = context.continuous_state()[1];
  const double T = context.scalar_input(0);
  xdot[0] = ad;
  switch (kind_) {
    case MechanicalPlantKind::kLinearMsd:  // eq. 34
      xdot[1] = (T - p[1] * ad - p[2] * a) / p[0];
      break;
    case MechanicalPlantKind::kNonlinearMsd:  // eq. 35
      xdot[1] = (T - p[1] * (1.0 + a * a) * ad - p[2] * std::abs(a) * a) / p[0];
      break;
    case MechanicalPlantKind::kPendulum: {  // eq. 36
      const double m = p[0], l = p[1], c = p[2], g = p[3];
      xdot[1] = (T - c * ad - m * g * l * std::sin(a)) / (m * l * l);
      break;
    }
  }
}

bool MechanicalPlant::GetLinearModel(const Eigen::VectorXd& p,
                                     LinearModel* model) const {
  if (kind_ != MechanicalPlantKind::kLinearMsd) return false;
  const double m = p[0], c = p[1], k = p[2];
  model->A = (Eigen::Matrix2d() << 0.0, 1.0, -k / m, -c / m).finished();
  model->B = Eigen::Vector2d(0.0, 1.0 / m);
  model->C = (Eigen::MatrixXd(3, 2) << 1, 0, 1, 0, 0, 1).finished();
  model->D = Eigen::MatrixXd::Zero(3, 1);
  return true;
}

}  // namespace adaptune::plants
