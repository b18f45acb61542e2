// The three plants of Beigi et al. eqs. 34-36 on the simulator, against exact
// or independent solutions.

#include <gtest/gtest.h>

#include <cmath>

#include "plants/diagram.h"
#include "plants/mechanical.h"
#include "plants/primitives.h"
#include "plants/simulator.h"
#include "test_utilities/exact_solutions.h"

namespace adaptune::plants {
namespace {

// Plant driven by a torque held at `torque` (a sampled source, so both
// simulation paths apply).
std::unique_ptr<Diagram> Driven(MechanicalPlantKind kind,
                                double torque,
                                double alpha0,
                                double alphadot0) {
  DiagramBuilder b;
  b.AddBlock<SampledSignal>(
      "torque", 0.05, 1,
      [torque](double, Eigen::Ref<Eigen::VectorXd> y) { y[0] = torque; });
  b.AddBlock<MechanicalPlant>("plant", kind, alpha0, alphadot0);
  b.Connect("torque", "y", "plant", "T");
  return b.Build();
}

Eigen::VectorXd FinalState(const Diagram& d,
                           SimulationMethod method,
                           double tf) {
  SimulatorOptions o;
  o.method = method;
  o.t_final = tf;
  o.cvode.rtol = 1e-10;
  o.cvode.atol = 1e-12;
  Context c = d.CreateDefaultContext();
  const auto summary = Simulate(d, o, &c);
  EXPECT_TRUE(summary.ok()) << summary.FullReport();
  return c.continuous_state;
}

TEST(LinearMassSpringDashpot, MatchesTheExactSolutionOnBothPaths) {
  auto d = Driven(MechanicalPlantKind::kLinearMsd, 0.7, 0.3, -0.2);
  const Eigen::Vector2d exact =
      testing::UnderdampedResponse(1, 1, 1, 0.7, 0.3, -0.2, 5.0);
  const Eigen::VectorXd cvode = FinalState(*d, SimulationMethod::kCvode, 5.0);
  const Eigen::VectorXd zoh = FinalState(*d, SimulationMethod::kExactZoh, 5.0);
  EXPECT_NEAR(cvode[0], exact[0], 1e-7);
  EXPECT_NEAR(cvode[1], exact[1], 1e-7);
  EXPECT_NEAR(zoh[0], exact[0], 1e-11);
  EXPECT_NEAR(zoh[1], exact[1], 1e-11);
}

TEST(NonlinearMassSpringDashpot, MatchesAnIndependentRungeKuttaSolution) {
  auto d = Driven(MechanicalPlantKind::kNonlinearMsd, 1.5, 0.5, 0.0);
  const Eigen::VectorXd cvode = FinalState(*d, SimulationMethod::kCvode, 4.0);
  auto f = [](double, const Eigen::VectorXd& x) {
    Eigen::VectorXd dx(2);
    dx << x[1], 1.5 - (1 + x[0] * x[0]) * x[1] -
                    std::abs(x[0]) * x[0];  // eq. 35, m = c = k = 1
    return dx;
  };
  const Eigen::VectorXd rk4 =
      testing::IntegrateRk4(f, Eigen::Vector2d(0.5, 0.0), 0.0, 4.0, 40000);
  EXPECT_NEAR(cvode[0], rk4[0], 1e-7);
  EXPECT_NEAR(cvode[1], rk4[1], 1e-7);
}

TEST(NonlinearMassSpringDashpot, HasNoLinearModelSoTheExactPathRefusesIt) {
  auto d = Driven(MechanicalPlantKind::kNonlinearMsd, 0.0, 0.1, 0.0);
  std::string why;
  EXPECT_FALSE(SupportsExactZoh(*d, &why));
  EXPECT_NE(why.find("plant"), std::string::npos);
  SimulatorOptions o;
  o.method = SimulationMethod::kExactZoh;
  Context c = d->CreateDefaultContext();
  EXPECT_THROW(Simulate(*d, o, &c), std::invalid_argument);
}

TEST(Pendulum, MatchesAnIndependentRungeKuttaSolutionThroughTwoRadians) {
  // Swing from 2 rad, so sin(alpha) is far from alpha (the nonlinearity the
  // paper wants felt).
  auto d = Driven(MechanicalPlantKind::kPendulum, 0.2, 2.0, 0.0);
  const Eigen::VectorXd cvode = FinalState(*d, SimulationMethod::kCvode, 1.0);
  auto f = [](double, const Eigen::VectorXd& x) {
    const double m = 1.0, l = 0.1, c = 1.0, g = 9.80665;  // eq. 36
    Eigen::VectorXd dx(2);
    dx << x[1], (0.2 - c * x[1] - m * g * l * std::sin(x[0])) / (m * l * l);
    return dx;
  };
  const Eigen::VectorXd rk4 =
      testing::IntegrateRk4(f, Eigen::Vector2d(2.0, 0.0), 0.0, 1.0, 200000);
  EXPECT_NEAR(cvode[0], rk4[0], 1e-6);
  EXPECT_NEAR(cvode[1], rk4[1], 1e-5);
}

TEST(Pendulum, WithoutDampingConservesEnergy) {
  auto d = Driven(MechanicalPlantKind::kPendulum, 0.0, 2.0, 0.0);
  Context c = d->CreateDefaultContext();
  d->SetParameter(&c, "plant", "c", 0.0);
  SimulatorOptions o;
  o.t_final = 3.0;
  o.cvode.rtol = 1e-11;
  o.cvode.atol = 1e-13;
  const auto summary = Simulate(*d, o, &c);
  ASSERT_TRUE(summary.ok());
  const double m = 1.0, l = 0.1, g = 9.80665;
  auto energy = [&](double a, double ad) {
    return 0.5 * m * l * l * ad * ad + m * g * l * (1 - std::cos(a));
  };
  EXPECT_NEAR(energy(c.continuous_state[0], c.continuous_state[1]),
              energy(2.0, 0.0), 1e-8);
}

TEST(MechanicalPlantKind, NamesRoundTrip) {
  for (auto k :
       {MechanicalPlantKind::kLinearMsd, MechanicalPlantKind::kNonlinearMsd,
        MechanicalPlantKind::kPendulum}) {
    MechanicalPlantKind back;
    ASSERT_TRUE(FromString(ToString(k), &back));
    EXPECT_EQ(back, k);
  }
  MechanicalPlantKind k;
  EXPECT_FALSE(FromString("double-pendulum", &k));
}

}  // namespace
}  // namespace adaptune::plants
