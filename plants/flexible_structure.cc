#include "plants/flexible_structure.h"

#include <stdexcept>

namespace adaptune::plants {

// The built-in antenna subsystem. Gao et al. give no modal data for the large
// space antenna (their ref. [8]), so adaptune chooses numbers typical of a
// deployable reflector on a boom, and documents the choice and its calibration
// in docs/antenna.md:
// - Frequencies: the first boom-dish mode near 0.2 Hz (1.2 rad/s) and five more
// up to 3 Hz, successive
//   ratios 1.7-1.75 as between the bending modes of a boom.
// - Damping: 0.5 % of critical in every mode, the usual figure for a space
// structure without dampers.
// - Gains b_i: actuator and sensor colocated at the hub, where the first mode
// dominates and the higher
//   ones participate little (b_i falling from 1 to 0.03).
// - Initial condition ("initial deflection regulation"): the structure at rest,
// deflected in its first
//   mode so that the sensed output starts at 0.1 (the units of y).
// - rate_blend = 0.5 s: the sensor adds half a second of rate to the
// deflection, the inner loop that
//   makes the plant almost strictly positive real.
FlexibleStructureModel DefaultAntennaModel() {
  FlexibleStructureModel m;
  m.rate_blend = 0.5;
  //           frequency  damping  gain   q0     qdot0
  m.modes = {{1.20, 0.005, 1.00, 0.100, 0.0}, {2.10, 0.005, 0.15, 0.000, 0.0},
             {3.70, 0.005, 0.10, 0.000, 0.0}, {6.30, 0.005, 0.07, 0.000, 0.0},
             {10.9, 0.005, 0.05, 0.000, 0.0}, {18.8, 0.005, 0.03, 0.000, 0.0}};
  return m;
}

FlexibleStructure::FlexibleStructure(std::string name,
                                     const FlexibleStructureModel& model)
    : Block(std::move(name)), num_modes_(static_cast<int>(model.modes.size())) {
  if (num_modes_ == 0)
    throw std::invalid_argument("flexible structure '" + this->name() +
                                "' has no mode");
  DeclareInputPort("u");
  DeclareOutputPort("y");
  DeclareOutputPort("deflection");
  Eigen::VectorXd x0(2 * num_modes_);
  for (int i = 0; i < num_modes_; ++i) {
    const auto& mode = model.modes[i];
    const std::string k = std::to_string(i + 1);
    DeclareParameter("omega_" + k, mode.frequency);
    DeclareParameter("zeta_" + k, mode.damping);
    DeclareParameter("b_" + k, mode.gain);
    x0[2 * i] = mode.q0;
    x0[2 * i + 1] = mode.qdot0;
  }
  DeclareParameter("rate_blend", model.rate_blend);
  DeclareContinuousState(x0);
}

bool FlexibleStructure::HasDirectFeedthrough(int /*input_port*/) const {
  return false;
}

double FlexibleStructure::Sensed(const double* p, const double* x) const {
  const double blend = p[3 * num_modes_];
  double sum = 0.0;
  for (int i = 0; i < num_modes_; ++i)
    sum += p[3 * i + 2] * (x[2 * i] + blend * x[2 * i + 1]);
  return sum;
}

void FlexibleStructure::CalcOutput(const BlockContext& context,
                                   int port,
                                   Eigen::Ref<Eigen::VectorXd> y) const {
  const auto& p = context.parameters();
  const auto x = context.continuous_state();
  if (port == 0) {
    y[0] = Sensed(p.data(), x.data());
    return;
  }
  double sum = 0.0;
  for (int i = 0; i < num_modes_; ++i) sum += p[3 * i + 2] * x[2 * i];
  y[0] = sum;
}

void FlexibleStructure::CalcOutputs(const BlockContext& context,
                                    Eigen::Ref<Eigen::VectorXd> y) const {
  CalcOutput(context, 0, y.segment(0, 1));
  CalcOutput(context, 1, y.segment(1, 1));
}

void FlexibleStructure::CalcDerivatives(
    const BlockContext& context, Eigen::Ref<Eigen::VectorXd> xdot) const {
  const auto& p = context.parameters();
  const auto x = context.continuous_state();
  const double u = context.scalar_input(0);
  for (int i = 0; i < num_modes_; ++i) {
    const double w = p[3 * i], z = p[3 * i + 1], b = p[3 * i + 2];
    xdot[2 * i] = x[2 * i + 1];
    xdot[2 * i + 1] = -w * w * x[2 * i] - 2.0 * z * w * x[2 * i + 1] + b * u;
  }
}

bool FlexibleStructure::GetLinearModel(const Eigen::VectorXd& p,
                                       LinearModel* model) const {
  const int n = 2 * num_modes_;
  model->A = Eigen::MatrixXd::Zero(n, n);
  model->B = Eigen::MatrixXd::Zero(n, 1);
  model->C = Eigen::MatrixXd::Zero(2, n);
  model->D = Eigen::MatrixXd::Zero(2, 1);
  const double blend = p[3 * num_modes_];
  for (int i = 0; i < num_modes_; ++i) {
    const double w = p[3 * i], z = p[3 * i + 1], b = p[3 * i + 2];
    model->A(2 * i, 2 * i + 1) = 1.0;
    model->A(2 * i + 1, 2 * i) = -w * w;
    model->A(2 * i + 1, 2 * i + 1) = -2.0 * z * w;
    model->B(2 * i + 1, 0) = b;
    model->C(0, 2 * i) = b;
    model->C(0, 2 * i + 1) = b * blend;
    model->C(1, 2 * i) = b;
  }
  return true;
}

}  // namespace adaptune::plants
