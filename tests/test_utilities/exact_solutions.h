#pragma once
// Known answers that every integrator and learner is checked against (one
// place, as Drake's test_utilities/): closed-form responses of linear plants
// and an independent fixed-step integrator.

#include <Eigen/Core>
#include <cmath>
#include <functional>

namespace adaptune::testing {

/// m x'' + c x' + k x = F (constant), underdamped (c^2 < 4 m k), from x(0) =
/// x0, x'(0) = v0.
inline Eigen::Vector2d UnderdampedResponse(
    double m, double c, double k, double F, double x0, double v0, double t) {
  const double sigma = c / (2.0 * m);
  const double wd = std::sqrt(k / m - sigma * sigma);
  const double xs = F / k;
  const double A = x0 - xs;
  const double B = (v0 + sigma * A) / wd;
  const double e = std::exp(-sigma * t);
  const double x = xs + e * (A * std::cos(wd * t) + B * std::sin(wd * t));
  const double v = e * ((-sigma * A + wd * B) * std::cos(wd * t) +
                        (-sigma * B - wd * A) * std::sin(wd * t));
  return {x, v};
}

/// Classical fourth-order Runge-Kutta with a fixed step, for an independent
/// reference solution.
inline Eigen::VectorXd IntegrateRk4(
    const std::function<Eigen::VectorXd(double, const Eigen::VectorXd&)>& f,
    Eigen::VectorXd x,
    double t0,
    double t1,
    int steps) {
  const double h = (t1 - t0) / steps;
  double t = t0;
  for (int i = 0; i < steps; ++i) {
    const Eigen::VectorXd k1 = f(t, x);
    const Eigen::VectorXd k2 = f(t + h / 2, x + h / 2 * k1);
    const Eigen::VectorXd k3 = f(t + h / 2, x + h / 2 * k2);
    const Eigen::VectorXd k4 = f(t + h, x + h * k3);
    x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    t += h;
  }
  return x;
}

}  // namespace adaptune::testing
