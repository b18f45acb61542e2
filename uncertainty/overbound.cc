#include "uncertainty/overbound.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>
#include <stdexcept>

#include "uncertainty/nlopt_library.h"

namespace adaptune::uncertainty {
namespace {

struct Fit {
  std::vector<double> omega, log_delta;
  int order = 0;
};

// log |W(j w)| for v = [log gain, log z_1..n, log p_1..n].
double LogMagnitude(const double* v, int order, double w) {
  double m = v[0];
  for (int i = 0; i < order; ++i) {
    const double z = std::exp(v[1 + i]), p = std::exp(v[1 + order + i]);
    m += 0.5 * std::log((w * w + z * z) / (w * w + p * p));
  }
  return m;
}

}  // namespace

double Overbound::Magnitude(double omega) const {
  double m = gain;
  for (int i = 0; i < order; ++i) {
    m *= std::sqrt((omega * omega + zeros[i] * zeros[i]) /
                   (omega * omega + poles[i] * poles[i]));
  }
  return m;
}

std::string Overbound::Text() const {
  std::ostringstream out;
  out.precision(4);
  out << gain;
  for (int i = 0; i < order; ++i) out << " (s + " << zeros[i] << ")";
  if (order > 0) out << " /";
  for (int i = 0; i < order; ++i) out << " (s + " << poles[i] << ")";
  return out.str();
}

Overbound FitOverbound(const std::vector<double>& omega,
                       const std::vector<double>& delta,
                       int order) {
  if (omega.size() != delta.size())
    throw std::invalid_argument("overbound: omega and delta differ in length");
  if (order < 0 || order > 4)
    throw std::invalid_argument("overbound: the order must be 0 to 4");
  Fit fit;
  fit.order = order;
  double top = 0.0;
  for (size_t i = 0; i < omega.size(); ++i) {
    if (!(delta[i] > 0.0) || !std::isfinite(delta[i])) continue;
    fit.omega.push_back(std::max(omega[i], 1e-12));
    fit.log_delta.push_back(std::log(delta[i]));
    top = std::max(top, delta[i]);
  }
  if (fit.omega.empty())
    throw std::invalid_argument("overbound: no positive bound to cover");

  // Start from the constant max delta (feasible), corners at the data's
  // geometric mean frequency.
  double mean_log_w = 0.0;
  for (double w : fit.omega) mean_log_w += std::log(w);
  mean_log_w /= static_cast<double>(fit.omega.size());
  std::vector<double> v(1 + 2 * order, mean_log_w);
  v[0] = std::log(top);
  if (order > 0) {
    NloptOptimizer opt(NLOPT_LN_COBYLA, static_cast<unsigned>(v.size()));
    // Neither function can throw (arithmetic on the fit's own vectors).
    opt.SetMinObjective(
        [](unsigned, const double* x, double*, void* d) -> double {
          const auto* f = static_cast<const Fit*>(d);
          double sum = 0.0;
          for (size_t k = 0; k < f->omega.size(); ++k)
            sum += LogMagnitude(x, f->order, f->omega[k]) - f->log_delta[k];
          return sum / static_cast<double>(f->omega.size());
        },
        &fit);
    struct Point {
      const Fit* fit;
      size_t k;
    };
    std::vector<Point> points;
    for (size_t k = 0; k < fit.omega.size(); ++k) points.push_back({&fit, k});
    for (auto& p : points) {
      opt.AddInequalityConstraint(
          [](unsigned, const double* x, double*, void* d) -> double {
            const auto* p = static_cast<const Point*>(d);
            return p->fit->log_delta[p->k] -
                   LogMagnitude(x, p->fit->order, p->fit->omega[p->k]);
          },
          &p, 1e-9);
    }
    // Corner frequencies within four decades of the data.
    std::vector<double> lo(v.size(), mean_log_w - 12.0),
        hi(v.size(), mean_log_w + 12.0);
    lo[0] = v[0] - 30.0;
    hi[0] = v[0] + 30.0;
    opt.SetBounds(lo, hi);
    opt.SetMaxEvaluations(4000);
    opt.SetRelativeXTolerance(1e-8);
    double value = 0.0;
    // A stop short of the optimum keeps the point reached; the gain is raised
    // below if it falls short.
    opt.Optimize(v, value);
  }
  // Guarantee: raise the gain by the largest shortfall.
  double shortfall = 0.0;
  for (size_t k = 0; k < fit.omega.size(); ++k) {
    shortfall =
        std::max(shortfall, fit.log_delta[k] -
                                LogMagnitude(v.data(), order, fit.omega[k]));
  }
  v[0] += shortfall;
  Overbound out;
  out.order = order;
  out.gain = std::exp(v[0]);
  for (int i = 0; i < order; ++i) {
    out.zeros.push_back(std::exp(v[1 + i]));
    out.poles.push_back(std::exp(v[1 + order + i]));
  }
  double excess = 0.0;
  for (size_t k = 0; k < fit.omega.size(); ++k) {
    excess += 20.0 / std::log(10.0) *
              (LogMagnitude(v.data(), order, fit.omega[k]) - fit.log_delta[k]);
  }
  out.mean_excess_db = excess / static_cast<double>(fit.omega.size());
  return out;
}

}  // namespace adaptune::uncertainty
