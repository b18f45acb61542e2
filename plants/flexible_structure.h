#pragma once
// The flexible structure of Gao et al. section 3: one single-input
// single-output subsystem of a large space antenna, six lightly damped
// boom-dish modes (12 states), with a colocated actuator and sensor.
//
// Modal form, mode i (i = 1..6), q_i the modal coordinate:
//   q_i'' + 2 zeta_i omega_i q_i' + omega_i^2 q_i = b_i u
//   y = sum_i b_i (q_i + rate_blend * q_i')        (blended colocated sensor,
//   the "inner loop") deflection = sum_i b_i q_i                       (the
//   colocated displacement alone)
// The same b_i in the actuator and sensor is what colocation means. With
// rate_blend > 0 the transfer function u -> y is (rate_blend s + 1) * sum_i
// b_i^2 / (s^2 + 2 zeta_i omega_i s + omega_i^2): relative degree one, positive
// high-frequency gain and zeros interlaced with the poles in the left half
// plane, that is almost strictly positive real, the condition under which the
// direct model-reference adaptive controller of adaptive/ is stable. The
// default numbers and their origin are in flexible_structure.cc.

#include <string>
#include <vector>

#include "plants/block.h"

namespace adaptune::plants {

struct StructuralMode {
  double frequency = 0.0;  // omega_i, rad/s
  double damping = 0.0;    // zeta_i, dimensionless
  double gain =
      0.0;          // b_i, colocated modal participation (actuator and sensor)
  double q0 = 0.0;  // initial modal displacement
  double qdot0 = 0.0;  // initial modal velocity
};

struct FlexibleStructureModel {
  std::vector<StructuralMode> modes;
  double rate_blend = 0.0;  // s; weight of the modal rates in the sensed output
};

/// The built-in antenna subsystem (the one place its numbers live).
FlexibleStructureModel DefaultAntennaModel();

/// Block "antenna": input "u" (actuator), outputs "y" (blended sensor) and
/// "deflection". Parameters, per mode i = 1..n: "omega_i", "zeta_i", "b_i"; and
/// "rate_blend". A supervisor that models a structural change writes these in
/// the context.
class FlexibleStructure final : public Block {
 public:
  FlexibleStructure(std::string name, const FlexibleStructureModel& model);
  int num_modes() const { return num_modes_; }
  bool HasDirectFeedthrough(int input_port) const override;
  void CalcOutput(const BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;
  /// Both outputs in one pass over the modes.
  void CalcOutputs(const BlockContext& context,
                   Eigen::Ref<Eigen::VectorXd> y) const override;
  void CalcDerivatives(const BlockContext& context,
                       Eigen::Ref<Eigen::VectorXd> xdot) const override;
  bool GetLinearModel(const Eigen::VectorXd& parameters,
                      LinearModel* model) const override;

  /// The sensed output y = sum_i b_i (q_i + rate_blend qdot_i) of the
  /// parameters `p` and the state `x` (the block's "y", and a region's fused
  /// loop's, computed alike).
  double Sensed(const double* p, const double* x) const;

 private:
  int num_modes_;
};

}  // namespace adaptune::plants
