// Metrics on signals whose values are known in closed form.

#include "adaptive/metrics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace adaptune::adaptive {
namespace {

std::vector<double> Grid(double t1, double h) {
  std::vector<double> t;
  for (int k = 0; k * h <= t1 + 1e-12; ++k) t.push_back(k * h);
  return t;
}

TEST(RootMeanSquare, OfASineOverWholePeriodsIsOneOverRootTwo) {
  const auto t = Grid(2.0, 1e-3);
  std::vector<double> e;
  for (double s : t) e.push_back(std::sin(2 * M_PI * s));
  EXPECT_NEAR(RootMeanSquare(t, e), 1.0 / std::sqrt(2.0), 1e-6);
}

TEST(RootMeanSquare, OfAConstantIsItsMagnitude) {
  const auto t = Grid(1.0, 0.1);
  EXPECT_NEAR(RootMeanSquare(t, std::vector<double>(t.size(), -0.3)), 0.3,
              1e-15);
}

TEST(MaximumAbsolute, FindsTheLargestMagnitudeOfEitherSign) {
  EXPECT_DOUBLE_EQ(MaximumAbsolute({0.1, -0.7, 0.5}), 0.7);
}

TEST(SettlingTime, OfAnExponentialIsTheLogOfOneOverTheBand) {
  // e^{-t} enters |x| <= 0.02 at t = ln 50 = 3.912; interpolation on a 10 ms
  // grid is within 1e-4.
  const auto t = Grid(10.0, 0.01);
  std::vector<double> x;
  for (double s : t) x.push_back(std::exp(-s));
  bool settled = false;
  EXPECT_NEAR(SettlingTime(t, x, 0.02, 1.0, &settled), std::log(50.0), 1e-4);
  EXPECT_TRUE(settled);
}

TEST(SettlingTime, OfAnUndampedOscillationIsTheHorizon) {
  const auto t = Grid(24.5, 0.01);
  std::vector<double> x;
  for (double s : t) x.push_back(0.1 * std::cos(1.2 * s));
  bool settled = true;
  EXPECT_DOUBLE_EQ(SettlingTime(t, x, 0.002, 1.0, &settled), 24.5);
  EXPECT_FALSE(settled);
}

TEST(SettlingTime, ASignalThatEntersTheBandTooLateDoesNotCountAsSettled) {
  // Inside the band only for the last 0.5 s, less than the 1 s hold.
  const auto t = Grid(10.0, 0.01);
  std::vector<double> x;
  for (double s : t) x.push_back(s < 9.5 ? 1.0 : 0.0);
  bool settled = true;
  EXPECT_DOUBLE_EQ(SettlingTime(t, x, 0.02, 1.0, &settled), 10.0);
  EXPECT_FALSE(settled);
  EXPECT_NEAR(SettlingTime(t, x, 0.02, 0.25, &settled), 9.5, 0.01);
  EXPECT_TRUE(settled);
}

TEST(SettlingTime, IsZeroForASignalInsideTheBandFromTheStart) {
  const auto t = Grid(5.0, 0.1);
  bool settled = false;
  EXPECT_DOUBLE_EQ(SettlingTime(t, std::vector<double>(t.size(), 0.001), 0.002,
                                1.0, &settled),
                   0.0);
  EXPECT_TRUE(settled);
}

TEST(PerformanceIndex, ReproducesGaoTable1FromItsComponents) {
  // Gao et al. Table 1 with w = (100, 10, 0.1): open loop 9.64 (printed 9.61),
  // closed loop 1.845 (printed 1.82); the paper's components are rounded.
  const PerformanceWeights w;
  EXPECT_NEAR(PerformanceIndex(0.058, 0.139, 24.5, w), 9.64, 1e-12);
  EXPECT_NEAR(PerformanceIndex(0.012, 0.021, 4.35, w), 1.845, 1e-12);
}

TEST(ComputeMetrics,
     MeasuresSettlingOnThePlantOutputAndErrorsOnTheTrackingError) {
  // y_m = 0.1 e^{-t}, y_p = 0.1 e^{-t} + 0.01 e^{-2t}: e = -0.01 e^{-2t}.
  ErrorHistory h;
  h.t = Grid(20.0, 0.01);
  for (double s : h.t) {
    h.y_m.push_back(0.1 * std::exp(-s));
    h.y_p.push_back(0.1 * std::exp(-s) + 0.01 * std::exp(-2 * s));
    h.e.push_back(h.y_m.back() - h.y_p.back());
  }
  const Metrics m = ComputeMetrics(h, SettlingRule{}, PerformanceWeights{});
  EXPECT_NEAR(m.me, 0.01, 1e-15);
  // RMS: sqrt((1/20) * integral of 1e-4 e^{-4t}) = sqrt(1e-4 / 80).
  EXPECT_NEAR(m.rms, std::sqrt(1e-4 / 80.0), 1e-6);
  EXPECT_NEAR(m.band, 0.002, 1e-15);
  // y_p = 0.002: solve 0.1 e^{-t} + 0.01 e^{-2t} = 0.002 by Newton from t =
  // ln 50.
  double root = std::log(50.0);
  for (int i = 0; i < 20; ++i) {
    const double f = 0.1 * std::exp(-root) + 0.01 * std::exp(-2 * root) - 0.002;
    const double df = -0.1 * std::exp(-root) - 0.02 * std::exp(-2 * root);
    root -= f / df;
  }
  EXPECT_NEAR(m.st, root, 1e-4);
  EXPECT_TRUE(m.settled);
  EXPECT_NEAR(m.pi, 100 * m.rms + 10 * m.me + 0.1 * m.st, 1e-12);
}

}  // namespace
}  // namespace adaptune::adaptive
