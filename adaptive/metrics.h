#pragma once
// Performance measures of one run, sampled at t_0 < ... < t_N (the controller's
// sample instants):
//   RMS = sqrt( (1 / (t_N - t_0)) * integral of e_y^2 dt )  tracking error e_y
//   = y_m - y_p, trapezoidal rule ME  = max_k |e_y(t_k)| ST  = settling time of
//   the plant output: the last instant |y_p - y_final| leaves the band, found
//   by
//         linear interpolation between the two samples around the crossing,
//         measured from t_0. y_final is the reference model's steady state (the
//         command u_m; 0 when regulating). band = settling_fraction * max_k
//         |y_m(t_k) - y_final|, the size of the reference's own transition (2 %
//         by default); should it be zero, max_k |y_p(t_k) - y_final| stands in.
//         The run counts as settled only when y_p then stays in the band for at
//         least `hold` seconds before the horizon ends; otherwise ST = t_N -
//         t_0, the horizon (Gao et al. Table 1 charge the unsettled open loop
//         the horizon, 24.5 s). The hold keeps a lightly damped oscillation
//         that happens to cross zero at the last sample from counting as
//         settled.
//   PI  = w1 RMS + w2 ME + w3 ST                              (Gao et al. eq.
//   5; weights 100, 10, 0.1)
// The settling time is measured on the output, as is usual for a step or
// regulation response; measured on e_y instead it would reward a loop that
// never leaves the band because it starts on the reference.

#include <vector>

namespace adaptune::adaptive {

struct PerformanceWeights {
  double rms = 100.0;
  double me = 10.0;
  double st = 0.1;
};

struct Metrics {
  double rms = 0.0;
  double me = 0.0;
  double st = 0.0;
  double pi = 0.0;
  bool settled = false;
  double band = 0.0;  // the settling band used
};

/// Tracking-error samples of one run.
struct ErrorHistory {
  std::vector<double> t;
  std::vector<double> e;    // y_m - y_p
  std::vector<double> y_m;  // reference output (sets the band)
  std::vector<double> y_p;  // plant output (settles)
  double y_final = 0.0;     // the reference model's steady state
};

struct SettlingRule {
  double fraction = 0.02;  // band = fraction * the reference's transition
  double hold =
      1.0;  // s the output must stay in the band before the horizon ends
};

double RootMeanSquare(const std::vector<double>& t,
                      const std::vector<double>& e);
double MaximumAbsolute(const std::vector<double>& e);
/// Settling time of `x` (a deviation from its final value) after t.front(): the
/// last time |x| leaves `band`. `settled` is false, and the result the horizon,
/// unless |x| then stays in the band for `hold` s.
double SettlingTime(const std::vector<double>& t,
                    const std::vector<double>& x,
                    double band,
                    double hold,
                    bool* settled);
double PerformanceIndex(double rms,
                        double me,
                        double st,
                        const PerformanceWeights& w);

/// All of the above. Needs at least two samples.
Metrics ComputeMetrics(const ErrorHistory& history,
                       const SettlingRule& rule,
                       const PerformanceWeights& w);
/// For q outputs sampled together: RMS of the Euclidean norm of e_y, ME the
/// largest |e_y,i| over outputs and samples, ST the largest of the outputs'
/// settling times (each by the rule above, settled when all are), band the
/// widest. One output: the same as above.
Metrics ComputeMetrics(const std::vector<ErrorHistory>& outputs,
                       const SettlingRule& rule,
                       const PerformanceWeights& w);

}  // namespace adaptune::adaptive
