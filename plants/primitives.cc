#include "plants/primitives.h"

#include <stdexcept>
#include <unsupported/Eigen/MatrixFunctions>

namespace adaptune::plants {

Constant::Constant(std::string name, double value, int size)
    : Block(std::move(name)) {
  DeclareOutputPort("y", size);
  DeclareParameter("value", value);
}

void Constant::CalcOutput(const BlockContext& context,
                          int /*port*/,
                          Eigen::Ref<Eigen::VectorXd> y) const {
  y.setConstant(context.parameter(0));
}

Gain::Gain(std::string name, double k, int size) : Block(std::move(name)) {
  DeclareInputPort("u", size);
  DeclareOutputPort("y", size);
  DeclareParameter("k", k);
}

void Gain::CalcOutput(const BlockContext& context,
                      int /*port*/,
                      Eigen::Ref<Eigen::VectorXd> y) const {
  y = context.parameter(0) * context.input(0);
}

Sum::Sum(std::string name, const std::string& signs, int size)
    : Block(std::move(name)) {
  if (signs.empty())
    throw std::invalid_argument("sum '" + this->name() +
                                "' needs at least one sign");
  signs_.resize(static_cast<int>(signs.size()));
  for (size_t i = 0; i < signs.size(); ++i) {
    if (signs[i] != '+' && signs[i] != '-') {
      throw std::invalid_argument("sum '" + this->name() +
                                  "': signs are '+' or '-', got '" + signs +
                                  "'");
    }
    signs_[static_cast<int>(i)] = signs[i] == '+' ? 1.0 : -1.0;
    DeclareInputPort("in" + std::to_string(i), size);
  }
  DeclareOutputPort("y", size);
}

void Sum::CalcOutput(const BlockContext& context,
                     int /*port*/,
                     Eigen::Ref<Eigen::VectorXd> y) const {
  y.setZero();
  for (int i = 0; i < signs_.size(); ++i) y += signs_[i] * context.input(i);
}

SampledSignal::SampledSignal(std::string name,
                             double period,
                             int size,
                             Function f)
    : Block(std::move(name)), f_(std::move(f)) {
  DeclareOutputPort("y", size);
  DeclarePeriod(period);
}

void SampledSignal::CalcOutput(const BlockContext& context,
                               int /*port*/,
                               Eigen::Ref<Eigen::VectorXd> y) const {
  f_(context.time(), y);
}

LinearSystem::LinearSystem(std::string name,
                           LinearModel model,
                           const Eigen::VectorXd& x0)
    : Block(std::move(name)), m_(std::move(model)) {
  const auto n = m_.A.rows();
  if (m_.A.cols() != n || m_.B.rows() != n || m_.C.cols() != n ||
      m_.D.rows() != m_.C.rows() || m_.D.cols() != m_.B.cols() ||
      x0.size() != n) {
    throw std::invalid_argument("linear system '" + this->name() +
                                "': inconsistent A, B, C, D, x0 sizes");
  }
  has_direct_ = !m_.D.isZero();
  DeclareInputPort("u", static_cast<int>(m_.B.cols()));
  DeclareOutputPort("y", static_cast<int>(m_.C.rows()));
  DeclareContinuousState(x0);
}

bool LinearSystem::HasDirectFeedthrough(int /*input_port*/) const {
  return has_direct_;
}

void LinearSystem::CalcOutput(const BlockContext& context,
                              int /*port*/,
                              Eigen::Ref<Eigen::VectorXd> y) const {
  y.noalias() = m_.C * context.continuous_state();
  if (has_direct_) y.noalias() += m_.D * context.input(0);
}

void LinearSystem::CalcDerivatives(const BlockContext& context,
                                   Eigen::Ref<Eigen::VectorXd> xdot) const {
  xdot.noalias() = m_.A * context.continuous_state();
  xdot.noalias() += m_.B * context.input(0);
}

bool LinearSystem::GetLinearModel(const Eigen::VectorXd& /*parameters*/,
                                  LinearModel* model) const {
  *model = m_;
  return true;
}

DiscretizedModel DiscretizeZeroOrderHold(const LinearModel& model, double h) {
  const auto n = model.A.rows();
  const auto m = model.B.cols();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = model.A * h;
  M.topRightCorner(n, m) = model.B * h;
  const Eigen::MatrixXd E = M.exp();
  return {E.topLeftCorner(n, n), E.topRightCorner(n, m)};
}

}  // namespace adaptune::plants
