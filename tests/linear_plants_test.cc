// Transfer-function realisations, delay lines, the PID and the MIMO MRAC,
// each against an exact solution or an independent computation written here.

#include "plants/linear_plants.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "adaptive/mrac.h"
#include "adaptive/pid.h"
#include "adaptive/reference_model.h"
#include "plants/diagram.h"
#include "plants/primitives.h"
#include "plants/simulator.h"

namespace adaptune::plants {
namespace {

using ::testing::HasSubstr;

// The step response of an LTI model at t = k h, from its exact ZOH
// discretisation.
std::vector<double> StepResponse(const LinearModel& m, double h, int steps) {
  const auto d = DiscretizeZeroOrderHold(m, h);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m.A.rows());
  std::vector<double> y;
  for (int k = 0; k <= steps; ++k) {
    y.push_back((m.C * x + m.D * Eigen::VectorXd::Ones(1))(0));
    x = d.Ad * x + d.Bd * Eigen::VectorXd::Ones(1);
  }
  return y;
}

TEST(TransferFunction, ARealisationHasTheExactStepResponse) {
  // G(s) = 1 / (s^2 + 3 s + 2): y(t) = 1/2 - e^-t + e^-2t / 2.
  const auto m = RealiseTransferFunction({1.0}, {1.0, 3.0, 2.0});
  ASSERT_EQ(m.A.rows(), 2);
  const double h = 0.05;
  const auto y = StepResponse(m, h, 100);
  for (int k = 0; k <= 100; ++k) {
    const double t = k * h;
    EXPECT_NEAR(y[k], 0.5 - std::exp(-t) + 0.5 * std::exp(-2 * t), 1e-12) << t;
  }
}

TEST(TransferFunction, ABiproperOneHasADirectTerm) {
  // (2 s + 1) / (s + 2) = 2 - 3 / (s + 2): y(t) = 2 - 1.5 (1 - e^-2t).
  const auto m = RealiseTransferFunction({2.0, 1.0}, {1.0, 2.0});
  EXPECT_DOUBLE_EQ(m.D(0, 0), 2.0);
  const auto y = StepResponse(m, 0.1, 30);
  for (int k = 0; k <= 30; ++k) {
    const double t = 0.1 * k;
    EXPECT_NEAR(y[k], 2.0 - 1.5 * (1.0 - std::exp(-2.0 * t)), 1e-12);
  }
  // A denominator not monic and leading zeros change nothing.
  const auto scaled = RealiseTransferFunction({0.0, 4.0, 2.0}, {2.0, 4.0});
  EXPECT_TRUE(scaled.A.isApprox(m.A));
  EXPECT_TRUE(scaled.C.isApprox(m.C));
  EXPECT_DOUBLE_EQ(scaled.D(0, 0), 2.0);
}

TEST(TransferFunction, AnImproperOneIsRefusedWithItsDegrees) {
  EXPECT_THAT(CheckTransferFunction({1.0, 0.0, 0.0}, {1.0, 1.0}),
              HasSubstr("improper: num has degree 2, above den's 1"));
  EXPECT_THAT(CheckTransferFunction({1.0}, {0.0, 0.0}),
              HasSubstr("non-zero coefficient"));
  EXPECT_THROW(RealiseTransferFunction({1.0, 0.0}, {1.0}),
               std::invalid_argument);
  EXPECT_EQ(CheckTransferFunction({3.0}, {2.0}), "");  // a static gain
}

TEST(TransferFunction, AMatrixSumsItsEntriesIntoTheirRows) {
  const std::vector<TransferEntry> entries = {
      {0, 0, {1.0}, {1.0, 1.0}, 0},   // 1 / (s + 1)
      {0, 1, {2.0}, {1.0, 3.0}, 0},   // 2 / (s + 3)
      {1, 1, {1.0}, {1.0, 0.5}, 0}};  // 1 / (s + 0.5)
  const auto m = RealiseTransferMatrix(entries, 2);
  EXPECT_EQ(m.A.rows(), 3);
  EXPECT_EQ(m.B.cols(), 3);  // one input per entry
  EXPECT_EQ(m.C.rows(), 2);
  // DC gains: row 0 = 1 + 2/3 (inputs 0 and 1), row 1 = 2.
  const Eigen::MatrixXd dc = m.D - m.C * m.A.inverse() * m.B;
  EXPECT_NEAR(dc(0, 0), 1.0, 1e-12);
  EXPECT_NEAR(dc(0, 1), 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(dc(1, 2), 2.0, 1e-12);
  EXPECT_NEAR(dc(1, 0), 0.0, 1e-12);
}

// A diagram: a sampled ramp u_k = k + 1 into a delay bank, observed.
std::vector<Eigen::VectorXd> DelayedRamp(const std::vector<int>& columns,
                                         const std::vector<int>& delays,
                                         int steps) {
  DiagramBuilder b;
  b.AddBlock<SampledSignal>("ramp", 1.0, 2,
                            [](double t, Eigen::Ref<Eigen::VectorXd> y) {
                              y[0] = t + 1.0;
                              y[1] = 10.0 * (t + 1.0);
                            });
  b.AddBlock<DelayBank>("delay", 2, columns, delays, 1.0);
  b.Connect("ramp", "y", "delay", "u");
  auto d = b.Build();
  const auto v = d->Signal("delay", "v");
  std::vector<Eigen::VectorXd> out;
  SimulatorOptions o;
  o.t_final = steps;
  auto context = d->CreateDefaultContext();
  Simulate(*d, o, &context, [&](const Diagram& diagram, const Context& c) {
    out.push_back(diagram.Value(c, v));
  });
  return out;
}

TEST(DelayBank, ShiftsEachLineByItsWholeSamplesWithZeroBefore) {
  const auto out = DelayedRamp({0, 1, 0}, {3, 1, 0}, 8);
  ASSERT_EQ(out.size(), 9u);
  for (int k = 0; k <= 8; ++k) {
    EXPECT_EQ(out[k][0], k >= 3 ? k - 3 + 1.0 : 0.0) << k;           // 3 late
    EXPECT_EQ(out[k][1], k >= 1 ? 10.0 * (k - 1 + 1.0) : 0.0) << k;  // 1 late
    EXPECT_EQ(out[k][2], k + 1.0) << k;                              // now
  }
}

}  // namespace
}  // namespace adaptune::plants

namespace adaptune::adaptive {
namespace {

// The PID's equations written out here, loop by loop (docs/plants.md).
struct ReferencePid {
  double kp, ki, kd, Tf, h, lo, hi;
  double I = 0, D = 0, e_prev = 0;
  bool started = false;
  double Step(double e) {
    const double ep = started ? e_prev : e;
    double In = I + ki * h * e;
    const double Dn = (Tf * D + kd * (e - ep)) / (Tf + h);
    const double v = kp * e + In + Dn;
    const double u = v < lo ? lo : v > hi ? hi : v;
    if (v < lo || v > hi) In = I;
    I = In;
    D = Dn;
    e_prev = e;
    started = true;
    return u;
  }
};

TEST(Pid, AFirstOrderLoopFollowsTheClosedFormRecursion) {
  // x' = -a x + b u under PI (kd = 0, no limits) towards a set-point r: the
  // exact ZOH recursion x_{k+1} = phi x_k + gamma u_k with u_k the PI law.
  const double a = 0.8, b = 2.0, h = 0.1, kp = 0.6, ki = 0.9, r = 1.5;
  plants::DiagramBuilder builder;
  plants::LinearModel m{
      Eigen::MatrixXd::Constant(1, 1, -a), Eigen::MatrixXd::Constant(1, 1, b),
      Eigen::MatrixXd::Constant(1, 1, 1.0), Eigen::MatrixXd::Zero(1, 1)};
  builder.AddBlock<plants::LinearSystem>("plant", m, Eigen::VectorXd::Zero(1));
  builder.AddBlock<plants::Constant>("setpoint", r);
  builder.AddBlock<Pid>("pid", 1, h, PidSettings{},
                        std::vector<double>{kp, ki, 0.0});
  builder.Connect("plant", "y", "pid", "y_p");
  builder.Connect("setpoint", "y", "pid", "y_m");
  builder.Connect("pid", "u_p", "plant", "u");
  auto d = builder.Build();
  const auto y = d->Signal("plant", "y");
  std::vector<double> sim;
  auto context = d->CreateDefaultContext();
  plants::SimulatorOptions o;
  o.t_final = 5.0;
  plants::Simulate(
      *d, o, &context,
      [&](const plants::Diagram& diagram, const plants::Context& c) {
        sim.push_back(diagram.Value(c, y)[0]);
      });
  const double phi = std::exp(-a * h), gamma = b * (1 - phi) / a;
  double x = 0.0, I = 0.0;
  for (size_t k = 0; k < sim.size(); ++k) {
    EXPECT_NEAR(sim[k], x, 1e-12) << "sample " << k;
    const double e = r - x;
    I += ki * h * e;
    x = phi * x + gamma * (kp * e + I);
  }
  EXPECT_EQ(sim.size(), 51u);
}

TEST(Pid, SaturationFilterAndPairingMatchAnIndependentImplementation) {
  // Two loops, crossed (output 1 drives input 2), a derivative filter and
  // tight limits, on an error sequence fed in directly.
  PidSettings s;
  s.derivative_filter = 0.05;
  s.u_min = -0.7;
  s.u_max = 0.9;
  s.pairing = {1, 0};
  const double h = 0.02;
  const std::vector<double> gains = {1.2, 3.0, 0.08, 0.5, 1.5, 0.02};
  plants::DiagramBuilder builder;
  builder.AddBlock<plants::SampledSignal>(
      "y_p", h, 2, [](double t, Eigen::Ref<Eigen::VectorXd> y) {
        y[0] = 0.3 * std::sin(7 * t);
        y[1] = -0.2 * std::cos(3 * t) + 0.1 * t;
      });
  builder.AddBlock<plants::Constant>("y_m", 0.5, 2);
  builder.AddBlock<Pid>("pid", 2, h, s, gains);
  builder.Connect("y_p", "y", "pid", "y_p");
  builder.Connect("y_m", "y", "pid", "y_m");
  auto d = builder.Build();
  const auto u = d->Signal("pid", "u_p");
  ReferencePid loop[2] = {
      {gains[0], gains[1], gains[2], s.derivative_filter, h, s.u_min, s.u_max},
      {gains[3], gains[4], gains[5], s.derivative_filter, h, s.u_min, s.u_max}};
  int saturated = 0, k = 0;
  auto context = d->CreateDefaultContext();
  plants::SimulatorOptions o;
  o.t_final = 4.0;
  plants::Simulate(
      *d, o, &context,
      [&](const plants::Diagram& diagram, const plants::Context& c) {
        const double t = k++ * h;
        const double e0 = 0.5 - 0.3 * std::sin(7 * t);
        const double e1 = 0.5 - (-0.2 * std::cos(3 * t) + 0.1 * t);
        const double u0 = loop[0].Step(e0), u1 = loop[1].Step(e1);
        const auto got = diagram.Value(c, u);
        EXPECT_NEAR(got[1], u0, 1e-12) << t;  // loop 1 drives input 2
        EXPECT_NEAR(got[0], u1, 1e-12) << t;
        saturated += (u0 == s.u_max || u0 == s.u_min) ? 1 : 0;
      });
  EXPECT_GT(saturated, 10);  // the limits and the conditional integration act
}

TEST(Pid, ParameterNamesAreNumberedForMoreThanOneLoop) {
  EXPECT_THAT(PidParameterNames(1), ::testing::ElementsAre("kp", "ki", "kd"));
  EXPECT_THAT(
      PidParameterNames(2),
      ::testing::ElementsAre("kp_1", "ki_1", "kd_1", "kp_2", "ki_2", "kd_2"));
  EXPECT_THROW(Pid("p", 2, 0.1, PidSettings{{}, -1, 1, {0, 0}},
                   std::vector<double>(6, 1.0)),
               std::invalid_argument);  // not a permutation
}

TEST(Controllers, StepReturnsTheSumOfItsNewStatesMagnitudes) {
  // The fused loop's divergence check takes this sum in place of reading the
  // state back: it must equal the sum taken here (in another order, so to
  // rounding), and be NaN when an entry of the state is.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto sum_of_magnitudes = [](const std::vector<double>& v) {
    double s = 0.0;
    for (double x : v) s += std::abs(x);
    return s;
  };
  for (int q : {1, 2, 3}) {  // the SISO and 2x2 bodies, and the general one
    const int N = 4 * q;
    std::vector<double> T(N), Tb(N);
    for (int j = 0; j < N; ++j) {
      T[j] = 1.0 + j;
      Tb[j] = 2.0 - 0.3 * j;
    }
    const DirectMrac mrac("c", q, 2, 0.01, MracWeights{T, Tb}, 0.4, 3.0, 20.0,
                          35.0);
    const double p[] = {0.4, 3.0, 20.0, 35.0};
    std::vector<double> y_p(q), y_m(q), x_m(2 * q), u_m(q), K_old(2 * q * N),
        K(2 * q * N), u(q), e(q);
    for (int i = 0; i < q; ++i) {
      y_p[i] = 0.3 - 0.2 * i;
      y_m[i] = -0.1 + 0.5 * i;
      u_m[i] = 1.0;
      x_m[2 * i] = y_m[i];
      x_m[2 * i + 1] = 0.7 * i - 0.2;
    }
    for (size_t k = 0; k < K_old.size(); ++k)
      K_old[k] = std::sin(1.0 + static_cast<double>(k));  // both signs
    const double got =
        mrac.Step(p, y_p.data(), y_m.data(), x_m.data(), u_m.data(),
                  K_old.data(), K.data(), u.data(), e.data());
    const double want = sum_of_magnitudes(K);
    EXPECT_GT(want, 1.0) << q;
    EXPECT_NEAR(got, want, 1e-14 * want) << q;
    y_p[0] = nan;
    EXPECT_TRUE(
        std::isnan(mrac.Step(p, y_p.data(), y_m.data(), x_m.data(), u_m.data(),
                             K_old.data(), K.data(), u.data(), e.data())))
        << q;
  }
  // Two PID loops, one of them at its limit (its integral held).
  const Pid pid("p", 2, 0.1, PidSettings{0.05, -0.5, 0.5, {1, 0}},
                {1.2, 0.9, 0.05, -0.7, -0.4, 0.2});
  const double p[] = {1.2, 0.9, 0.05, -0.7, -0.4, 0.2};
  const std::vector<double> xd = {0.2, -0.1, 0.3, 1.0, -0.4, 0.05, -0.2, 1.0};
  std::vector<double> y_p = {0.1, -2.0}, y_m = {0.4, 0.3}, u(2),
                      xd_next(xd.size());
  const double got =
      pid.Step(p, xd.data(), y_p.data(), y_m.data(), u.data(), xd_next.data());
  EXPECT_NEAR(got, sum_of_magnitudes(xd_next),
              1e-14 * sum_of_magnitudes(xd_next));
  EXPECT_NE(xd_next, xd);
  y_m[1] = nan;
  EXPECT_TRUE(std::isnan(pid.Step(p, xd.data(), y_p.data(), y_m.data(),
                                  u.data(), xd_next.data())));
}

TEST(Mrac, TheTwoByTwoLawMatchesTheMatrixFormOfGaoEquationsThreeAndFour) {
  // A 2x2 plant under the MIMO MRAC, against eqs. 3-4 discretised here in
  // matrix form: K_I = (K_I + h L e r^T T) / (1 + h sigma1), likewise K_P,
  // u = (K_I + K_P) r, with r = [e; x_m; u_m].
  const double h = 0.01, s1 = 0.4, s2 = 3.0, L = 20.0, Lt = 35.0;
  const int q = 2, N = 8;
  std::vector<double> T(N), Tb(N);
  for (int j = 0; j < N; ++j) {
    T[j] = 50.0 + 10.0 * j;
    Tb[j] = 80.0 - 5.0 * j;
  }
  plants::LinearModel plant;
  plant.A = (Eigen::Matrix2d() << -1.0, 0.3, 0.2, -2.0).finished();
  plant.B = (Eigen::Matrix2d() << 1.0, 0.2, -0.1, 0.8).finished();
  plant.C = Eigen::Matrix2d::Identity();
  plant.D = Eigen::Matrix2d::Zero();
  plants::DiagramBuilder builder;
  builder.AddBlock<plants::LinearSystem>("plant", plant,
                                         Eigen::Vector2d(0.1, -0.05));
  builder.AddBlock<plants::Constant>("command", 0.0, 2);
  builder.AddBlock<ReferenceModel>(
      "reference", std::vector<double>{2.0, 3.0}, std::vector<double>{1.0, 0.8},
      std::vector<double>{0.1, -0.05}, std::vector<double>{0.0, 0.0});
  builder.AddBlock<DirectMrac>("controller", q, 2, h, MracWeights{T, Tb}, s1,
                               s2, L, Lt);
  builder.Connect("command", "y", "reference", "u_m");
  builder.Connect("plant", "y", "controller", "y_p");
  builder.Connect("reference", "y_m", "controller", "y_m");
  builder.Connect("reference", "x_m", "controller", "x_m");
  builder.Connect("command", "y", "controller", "u_m");
  builder.Connect("controller", "u_p", "plant", "u");
  auto d = builder.Build();
  const auto yp = d->Signal("plant", "y"), ym = d->Signal("reference", "y_m"),
             xm = d->Signal("reference", "x_m"),
             up = d->Signal("controller", "u_p");
  Eigen::MatrixXd KI = Eigen::MatrixXd::Zero(q, N), KP = KI;
  const Eigen::VectorXd Tv = Eigen::Map<const Eigen::VectorXd>(T.data(), N),
                        Tbv = Eigen::Map<const Eigen::VectorXd>(Tb.data(), N);
  double largest = 0.0;
  auto context = d->CreateDefaultContext();
  plants::SimulatorOptions o;
  o.t_final = 3.0;
  plants::Simulate(
      *d, o, &context,
      [&](const plants::Diagram& diagram, const plants::Context& c) {
        Eigen::VectorXd r(N);
        const Eigen::VectorXd e = diagram.Value(c, ym) - diagram.Value(c, yp);
        r << e, diagram.Value(c, xm), Eigen::VectorXd::Zero(q);
        KI = (KI + h * L * e * (r.cwiseProduct(Tv)).transpose()) / (1 + h * s1);
        KP = (KP + h * Lt * e * (r.cwiseProduct(Tbv)).transpose()) /
             (1 + h * s2);
        const Eigen::VectorXd u = (KI + KP) * r;
        const Eigen::VectorXd got = diagram.Value(c, up);
        EXPECT_NEAR(got[0], u[0], 1e-12 * (1 + std::abs(u[0])));
        EXPECT_NEAR(got[1], u[1], 1e-12 * (1 + std::abs(u[1])));
        largest = std::max(largest, u.cwiseAbs().maxCoeff());
      });
  EXPECT_GT(largest, 1e-3);  // the law acts
}

}  // namespace
}  // namespace adaptune::adaptive
