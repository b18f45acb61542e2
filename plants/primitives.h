#pragma once
// Small building blocks: constants, gains, sums, sampled sources and generic
// LTI systems.

#include <Eigen/Core>
#include <functional>
#include <string>

#include "plants/block.h"

namespace adaptune::plants {

/// y = value (parameter "value"; a continuous block with no input).
class Constant final : public Block {
 public:
  Constant(std::string name, double value, int size = 1);
  void CalcOutput(const BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;
};

/// y = k u (parameter "k").
class Gain final : public Block {
 public:
  Gain(std::string name, double k, int size = 1);
  void CalcOutput(const BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;
};

/// y = sum of the inputs "in0", "in1", ... with the signs of `signs` ("+-"
/// gives in0 - in1).
class Sum final : public Block {
 public:
  Sum(std::string name, const std::string& signs, int size = 1);
  void CalcOutput(const BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;

 private:
  Eigen::VectorXd signs_;
};

/// A digital signal source: at every sample hit t_k = k * period it outputs
/// f(t_k) and holds it (zero-order hold) until the next hit.
class SampledSignal final : public Block {
 public:
  using Function = std::function<void(double t, Eigen::Ref<Eigen::VectorXd> y)>;
  SampledSignal(std::string name, double period, int size, Function f);
  void CalcOutput(const BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;

 private:
  Function f_;
};

/// xdot = A x + B u, y = C x + D u, with one input port "u" and one output port
/// "y".
class LinearSystem final : public Block {
 public:
  LinearSystem(std::string name, LinearModel model, const Eigen::VectorXd& x0);
  bool HasDirectFeedthrough(int input_port) const override;
  void CalcOutput(const BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;
  void CalcDerivatives(const BlockContext& context,
                       Eigen::Ref<Eigen::VectorXd> xdot) const override;
  bool GetLinearModel(const Eigen::VectorXd& parameters,
                      LinearModel* model) const override;

 private:
  LinearModel m_;
  bool has_direct_ = false;  // D is not zero
};

/// The zero-order-hold discretisation of an LTI model over a period h: x[k+1] =
/// Ad x[k] + Bd u[k], exact for an input held constant over the period.
/// Computed from the matrix exponential of the augmented matrix [[A, B], [0,
/// 0]] h.
struct DiscretizedModel {
  Eigen::MatrixXd Ad, Bd;
};
DiscretizedModel DiscretizeZeroOrderHold(const LinearModel& model, double h);

}  // namespace adaptune::plants
