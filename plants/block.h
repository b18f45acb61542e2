#pragma once
// A block of a diagram: named input and output ports, continuous and discrete
// state, named parameters. A block keeps no per-run state: time, states,
// parameters and signal values live in a Context owned by the caller, and every
// Calc* method is const (the Drake System / Context split).

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

namespace adaptune::plants {

class Context;
struct BlockLayout;

/// A port's name and width (number of scalar signals).
struct PortSpec {
  std::string name;
  int size = 1;
};

/// The constant matrices of a linear time-invariant block: xdot = A x + B u, y
/// = C x + D u, where u stacks the block's input ports and y its output ports
/// in declaration order.
struct LinearModel {
  Eigen::MatrixXd A, B, C, D;
};

/// What a block sees of the context while it computes: time, its own states,
/// parameters and inputs.
class BlockContext {
 public:
  BlockContext(const Context& context, const BlockLayout& layout)
      : context_(&context), layout_(&layout) {}
  // Inline (context.h): blocks call these every sample.
  inline double time() const;
  inline Eigen::VectorBlock<const Eigen::VectorXd> continuous_state() const;
  inline Eigen::VectorBlock<const Eigen::VectorXd> discrete_state() const;
  inline const Eigen::VectorXd& parameters() const;
  double parameter(int index) const { return parameters()[index]; }
  inline Eigen::VectorBlock<const Eigen::VectorXd> input(int port) const;
  double scalar_input(int port) const { return input(port)[0]; }
  /// The block's own output port as computed at this instant (current in
  /// CalcUpdate, which may reuse it instead of computing it again).
  inline Eigen::VectorBlock<const Eigen::VectorXd> output(int port) const;

 private:
  const Context* context_;
  const BlockLayout* layout_;
};

class Block {
 public:
  explicit Block(std::string name);
  virtual ~Block() = default;
  Block(const Block&) = delete;
  Block& operator=(const Block&) = delete;

  const std::string& name() const { return name_; }
  const std::vector<PortSpec>& input_ports() const { return inputs_; }
  const std::vector<PortSpec>& output_ports() const { return outputs_; }
  /// Index of a port by name; throws std::invalid_argument naming the block,
  /// the port and the choices.
  int InputIndex(std::string_view port) const;
  int OutputIndex(std::string_view port) const;

  int num_continuous_states() const { return static_cast<int>(x0_.size()); }
  int num_discrete_states() const { return static_cast<int>(xd0_.size()); }
  /// Sample period of a discrete (sampled, zero-order-hold) block; 0 for a
  /// continuous block.
  double period() const { return period_; }
  bool is_discrete() const { return period_ > 0.0; }

  const std::vector<std::string>& parameter_names() const {
    return parameter_names_;
  }
  const Eigen::VectorXd& default_parameters() const { return p0_; }
  int ParameterIndex(std::string_view parameter) const;
  const Eigen::VectorXd& default_continuous_state() const { return x0_; }
  const Eigen::VectorXd& default_discrete_state() const { return xd0_; }

  /// True when some output depends on this input at the same instant
  /// (conservatively true).
  virtual bool HasDirectFeedthrough(int input_port) const;

  /// Writes output `port` into y (y.size() == the port's width).
  virtual void CalcOutput(const BlockContext& context,
                          int port,
                          Eigen::Ref<Eigen::VectorXd> y) const = 0;
  /// Writes every output port into y, the ports stacked in declaration order.
  /// The diagram calls this; the default calls CalcOutput per port, and a block
  /// whose ports share work overrides it.
  virtual void CalcOutputs(const BlockContext& context,
                           Eigen::Ref<Eigen::VectorXd> y) const;
  /// Continuous blocks: the state derivative.
  virtual void CalcDerivatives(const BlockContext& context,
                               Eigen::Ref<Eigen::VectorXd> xdot) const;
  /// Discrete blocks: the state after this sample hit, from the state and
  /// inputs at the hit.
  virtual void CalcUpdate(const BlockContext& context,
                          Eigen::Ref<Eigen::VectorXd> xd_next) const;
  /// Linear time-invariant blocks fill `model` for the given parameters and
  /// return true; the exact zero-order-hold simulation path uses it.
  virtual bool GetLinearModel(const Eigen::VectorXd& parameters,
                              LinearModel* model) const;

 protected:
  int DeclareInputPort(std::string name, int size = 1);
  int DeclareOutputPort(std::string name, int size = 1);
  void DeclareContinuousState(const Eigen::VectorXd& x0);
  void DeclareDiscreteState(const Eigen::VectorXd& xd0, double period);
  /// A discrete block without state (a sampled source, say).
  void DeclarePeriod(double period);
  int DeclareParameter(std::string name, double default_value);

 private:
  std::string name_;
  std::vector<PortSpec> inputs_;
  std::vector<PortSpec> outputs_;
  std::vector<std::string> parameter_names_;
  Eigen::VectorXd p0_;
  Eigen::VectorXd x0_;
  Eigen::VectorXd xd0_;
  double period_ = 0.0;
};

}  // namespace adaptune::plants

#include "plants/context.h"  // the inline BlockContext accessors
