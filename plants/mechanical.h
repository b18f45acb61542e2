#pragma once
// The three test plants of Beigi, Li & Longman section V, one degree of freedom
// alpha driven by T:
//   linear-msd     m a'' + c a' + k a = T                       (eq. 34; m, c,
//   k = 1 kg, 1 Ns/m, 1 N/m) nonlinear-msd  m a'' + c (1 + a^2) a' + k |a| a =
//   T         (eq. 35; same m, c, k) pendulum       m l^2 a'' + c a' + m g l
//   sin(a) = T          (eq. 36; m, l, c = 1 kg, 0.1 m, 1 Ns/m)
// The paper does not give g: adaptune uses standard gravity, 9.80665 m/s^2.

#include <string>

#include "plants/block.h"

namespace adaptune::plants {

enum class MechanicalPlantKind { kLinearMsd, kNonlinearMsd, kPendulum };
std::string ToString(MechanicalPlantKind kind);
bool FromString(const std::string& text, MechanicalPlantKind* kind);

/// Block with input "T", outputs "alpha" and "x" = [alpha, alpha']. Parameters
/// "m", "c", "k" (the two mass-spring-dashpots) or "m", "l", "c", "g" (the
/// pendulum). Initial state [alpha0, alphadot0].
class MechanicalPlant final : public Block {
 public:
  MechanicalPlant(std::string name,
                  MechanicalPlantKind kind,
                  double alpha0 = 0.0,
                  double alphadot0 = 0.0);
  MechanicalPlantKind kind() const { return kind_; }
  bool HasDirectFeedthrough(int input_port) const override;
  void CalcOutput(const BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;
  void CalcDerivatives(const BlockContext& context,
                       Eigen::Ref<Eigen::VectorXd> xdot) const override;
  bool GetLinearModel(const Eigen::VectorXd& parameters,
                      LinearModel* model) const override;

 private:
  MechanicalPlantKind kind_;
};

}  // namespace adaptune::plants
