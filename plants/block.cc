#include "plants/block.h"

#include <stdexcept>

#include "plants/context.h"

namespace adaptune::plants {

Block::Block(std::string name) : name_(std::move(name)) {
  if (name_.empty())
    throw std::invalid_argument("a block needs a non-empty name");
}

namespace {
int FindPort(const std::vector<PortSpec>& ports,
             std::string_view port,
             const std::string& block,
             const char* kind) {
  for (size_t i = 0; i < ports.size(); ++i) {
    if (ports[i].name == port) return static_cast<int>(i);
  }
  std::string choices;
  for (const auto& p : ports) choices += (choices.empty() ? "" : ", ") + p.name;
  throw std::invalid_argument(
      "block '" + block + "' has no " + kind + " port '" + std::string(port) +
      "' (it has: " + (choices.empty() ? "none" : choices) + ")");
}
}  // namespace

int Block::InputIndex(std::string_view port) const {
  return FindPort(inputs_, port, name_, "input");
}

int Block::OutputIndex(std::string_view port) const {
  return FindPort(outputs_, port, name_, "output");
}

int Block::ParameterIndex(std::string_view parameter) const {
  for (size_t i = 0; i < parameter_names_.size(); ++i) {
    if (parameter_names_[i] == parameter) return static_cast<int>(i);
  }
  throw std::invalid_argument("block '" + name_ + "' has no parameter '" +
                              std::string(parameter) + "'");
}

bool Block::HasDirectFeedthrough(int /*input_port*/) const { return true; }

void Block::CalcOutputs(const BlockContext& context,
                        Eigen::Ref<Eigen::VectorXd> y) const {
  int at = 0;
  for (size_t p = 0; p < outputs_.size(); ++p) {
    CalcOutput(context, static_cast<int>(p), y.segment(at, outputs_[p].size));
    at += outputs_[p].size;
  }
}

void Block::CalcDerivatives(const BlockContext& /*context*/,
                            Eigen::Ref<Eigen::VectorXd> xdot) const {
  xdot.setZero();
}

void Block::CalcUpdate(const BlockContext& context,
                       Eigen::Ref<Eigen::VectorXd> xd_next) const {
  xd_next = context.discrete_state();
}

bool Block::GetLinearModel(const Eigen::VectorXd& /*parameters*/,
                           LinearModel* /*model*/) const {
  return false;
}

int Block::DeclareInputPort(std::string name, int size) {
  inputs_.push_back({std::move(name), size});
  return static_cast<int>(inputs_.size()) - 1;
}

int Block::DeclareOutputPort(std::string name, int size) {
  outputs_.push_back({std::move(name), size});
  return static_cast<int>(outputs_.size()) - 1;
}

void Block::DeclareContinuousState(const Eigen::VectorXd& x0) { x0_ = x0; }

void Block::DeclareDiscreteState(const Eigen::VectorXd& xd0, double period) {
  xd0_ = xd0;
  DeclarePeriod(period);
}

void Block::DeclarePeriod(double period) {
  if (!(period > 0.0)) {
    throw std::invalid_argument("block '" + name_ +
                                "': a sample period must be positive");
  }
  period_ = period;
}

int Block::DeclareParameter(std::string name, double default_value) {
  parameter_names_.push_back(std::move(name));
  p0_.conservativeResize(p0_.size() + 1);
  p0_[p0_.size() - 1] = default_value;
  return static_cast<int>(p0_.size()) - 1;
}

}  // namespace adaptune::plants
