#pragma once
// The classical fixed-gain PID, sampled at h, one loop per output
// (decentralised: loop i reads output i and drives input pairing[i]), on the
// error e = y_m - y_p (the reference model is the set-point filter). The
// discrete forms are fixed (INTERFACE.md, docs/plants.md), because users and
// independent checks rely on them exactly:
//   I_k = I_{k-1} + ki h e_k
//   D_k = (Tf D_{k-1} + kd (e_k - e_{k-1})) / (Tf + h),   e_{-1} = e_0
//   v_k = kp e_k + I_k + D_k
//   u_k = min(max(v_k, u_min), u_max); when v_k is outside the limits,
//   I_k = I_{k-1} (conditional integration).
// The discrete state is, per loop, [I_{k-1}, D_{k-1}, e_{k-1}, started].

#include <limits>
#include <string>
#include <vector>

#include "plants/block.h"

namespace adaptune::adaptive {

struct PidSettings {
  double derivative_filter = 0.0;  // Tf, s (0: the plain backward difference)
  double u_min = -std::numeric_limits<double>::infinity();
  double u_max = std::numeric_limits<double>::infinity();
  std::vector<int> pairing;  // loop i drives input pairing[i]; empty: i
};

/// The parameter names of `loops` loops: kp, ki, kd for one loop; kp_1, ki_1,
/// kd_1, kp_2, ... for more.
std::vector<std::string> PidParameterNames(int loops);

/// Block "controller". Inputs "y_p" (q), "y_m" (q); outputs "u_p" (q), "e_y"
/// (q). Parameters as PidParameterNames(q), in loop order.
class Pid final : public plants::Block {
 public:
  Pid(std::string name,
      int loops,
      double period,
      const PidSettings& settings,
      const std::vector<double>& gains);  // kp, ki, kd per loop
  bool HasDirectFeedthrough(int input_port) const override;
  void CalcOutput(const plants::BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;
  void CalcOutputs(const plants::BlockContext& context,
                   Eigen::Ref<Eigen::VectorXd> y) const override;
  void CalcUpdate(const plants::BlockContext& context,
                  Eigen::Ref<Eigen::VectorXd> xd_next) const override;

  int loops() const { return loops_; }
  const PidSettings& settings() const { return settings_; }

  /// One sample on flat arrays (the block and a region's fused loop share
  /// it): `p` the parameters, `xd` the discrete state, `y_p` and `y_m` the
  /// sampled outputs. Writes the control to u_p (by the pairing; skipped when
  /// null) and the new discrete state to xd_next (which may not alias xd).
  /// Returns the sum of the new state's magnitudes (as DirectMrac::Step).
  double Step(const double* p,
              const double* xd,
              const double* y_p,
              const double* y_m,
              double* u_p,
              double* xd_next) const;

 private:
  struct Loop {
    double e, I, D, v, u;
  };
  Loop Compute(const double* p, const double* xd, double e, int i) const;
  int loops_;
  PidSettings settings_;
};

}  // namespace adaptune::adaptive
