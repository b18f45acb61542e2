#include "adaptive/metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace adaptune::adaptive {

double RootMeanSquare(const std::vector<double>& t,
                      const std::vector<double>& e) {
  if (t.size() < 2 || t.size() != e.size())
    throw std::invalid_argument("RMS needs two or more samples");
  double integral = 0.0;
  for (size_t k = 1; k < t.size(); ++k) {
    integral += 0.5 * (e[k - 1] * e[k - 1] + e[k] * e[k]) * (t[k] - t[k - 1]);
  }
  return std::sqrt(integral / (t.back() - t.front()));
}

double MaximumAbsolute(const std::vector<double>& e) {
  double m = 0.0;
  for (double v : e) m = std::max(m, std::abs(v));
  return m;
}

double SettlingTime(const std::vector<double>& t,
                    const std::vector<double>& x,
                    double band,
                    double hold,
                    bool* settled) {
  if (t.size() < 2 || t.size() != x.size())
    throw std::invalid_argument("ST needs two or more samples");
  const double horizon = t.back() - t.front();
  size_t k = t.size() - 1;
  if (std::abs(x[k]) > band) {
    *settled = false;
    return horizon;
  }
  while (k > 0 && std::abs(x[k - 1]) <= band) --k;
  double st = 0.0;  // inside the band from the start
  if (k > 0) {
    // |x| enters the band between t[k-1] (outside) and t[k] (inside).
    const double a = std::abs(x[k - 1]), b = std::abs(x[k]);
    const double s = a == b ? 1.0 : (a - band) / (a - b);
    st = t[k - 1] + s * (t[k] - t[k - 1]) - t.front();
  }
  *settled = horizon - st >= hold;
  return *settled ? st : horizon;
}

double PerformanceIndex(double rms,
                        double me,
                        double st,
                        const PerformanceWeights& w) {
  return w.rms * rms + w.me * me + w.st * st;
}

Metrics ComputeMetrics(const ErrorHistory& h,
                       const SettlingRule& rule,
                       const PerformanceWeights& w) {
  Metrics m;
  m.rms = RootMeanSquare(h.t, h.e);
  m.me = MaximumAbsolute(h.e);
  // Every entry is written below: a vector kept on this thread is resized,
  // not allocated and zero-filled at every experiment.
  thread_local std::vector<double> deviation;
  deviation.resize(h.y_p.size());
  double scale = 0.0;
  for (size_t k = 0; k < h.y_m.size(); ++k)
    scale = std::max(scale, std::abs(h.y_m[k] - h.y_final));
  for (size_t k = 0; k < h.y_p.size(); ++k) deviation[k] = h.y_p[k] - h.y_final;
  if (scale == 0.0) scale = MaximumAbsolute(deviation);
  m.band = rule.fraction * scale;
  m.st = SettlingTime(h.t, deviation, m.band, rule.hold, &m.settled);
  m.pi = PerformanceIndex(m.rms, m.me, m.st, w);
  return m;
}

Metrics ComputeMetrics(const std::vector<ErrorHistory>& outputs,
                       const SettlingRule& rule,
                       const PerformanceWeights& w) {
  if (outputs.empty())
    throw std::invalid_argument("metrics need at least one output");
  if (outputs.size() == 1) return ComputeMetrics(outputs[0], rule, w);
  // RMS of |e_y|: the trapezoidal mean of sum_i e_i^2 is the sum of the
  // outputs' mean squares.
  Metrics m;
  double mean_square = 0.0;
  m.settled = true;
  for (const auto& h : outputs) {
    const Metrics one = ComputeMetrics(h, rule, w);
    mean_square += one.rms * one.rms;
    m.me = std::max(m.me, one.me);
    m.st = std::max(m.st, one.st);
    m.band = std::max(m.band, one.band);
    m.settled = m.settled && one.settled;
  }
  m.rms = std::sqrt(mean_square);
  m.pi = PerformanceIndex(m.rms, m.me, m.st, w);
  return m;
}

}  // namespace adaptune::adaptive
