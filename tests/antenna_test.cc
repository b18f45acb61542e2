// The antenna, its adaptive controller and the first two rows of Gao et al.
// Table 1 in form.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "adaptive/closed_loop.h"
#include "adaptive/mrac.h"
#include "plants/diagram.h"
#include "plants/flexible_structure.h"
#include "plants/primitives.h"
#include "plants/simulator.h"

namespace adaptune::adaptive {
namespace {

TEST(FlexibleStructure, IsTwelfthOrderWithSixLightlyDampedModes) {
  plants::FlexibleStructure s("antenna", plants::DefaultAntennaModel());
  plants::LinearModel m;
  ASSERT_TRUE(s.GetLinearModel(s.default_parameters(), &m));
  EXPECT_EQ(m.A.rows(), 12);
  const Eigen::VectorXcd poles = m.A.eigenvalues();
  for (int i = 0; i < poles.size(); ++i) {
    EXPECT_LT(poles[i].real(), 0.0);
    EXPECT_LT(-poles[i].real() / std::abs(poles[i]),
              0.02);  // damping ratio under 2 %
  }
}

TEST(FlexibleStructure,
     BlendedColocatedOutputIsStableUnderAnyStaticOutputFeedback) {
  // The ASPR property the direct MRAC relies on: u = -k y keeps every pole in
  // the left half plane.
  plants::FlexibleStructure s("antenna", plants::DefaultAntennaModel());
  plants::LinearModel m;
  s.GetLinearModel(s.default_parameters(), &m);
  const Eigen::RowVectorXd C = m.C.row(0);
  for (double k : {0.01, 0.1, 1.0, 10.0, 100.0, 1000.0}) {
    const Eigen::MatrixXd closed = m.A - k * m.B * C;
    const Eigen::VectorXcd poles = closed.eigenvalues();
    for (int i = 0; i < poles.size(); ++i)
      EXPECT_LT(poles[i].real(), 0.0) << "k = " << k;
  }
}

TEST(DirectMrac, ImplementsTheBackwardDifferenceLawsOfEqs3And4) {
  // Constant inputs: y_p = 0.3, y_m = 0.5, x_m = [0.5, 0.1], u_m = 0.2, so e =
  // 0.2, r = [0.2, 0.5, 0.1, 0.2].
  const double h = 0.1, s1 = 0.5, s2 = 6.0, L = 50.0, Lt = 20.0;
  const std::vector<double> T = {1.0, 2.0, 3.0, 4.0}, Tb = {4.0, 3.0, 2.0, 1.0};
  plants::DiagramBuilder b;
  b.AddBlock<plants::Constant>("yp", 0.3);
  b.AddBlock<plants::Constant>("ym", 0.5);
  b.AddBlock<plants::Constant>("um", 0.2);
  b.AddBlock<plants::SampledSignal>(
      "xm", h, 2, [](double, Eigen::Ref<Eigen::VectorXd> y) { y << 0.5, 0.1; });
  b.AddBlock<DirectMrac>("controller", 2, h, MracWeights{T, Tb}, s1, s2, L, Lt);
  b.Connect("yp", "y", "controller", "y_p");
  b.Connect("ym", "y", "controller", "y_m");
  b.Connect("xm", "y", "controller", "x_m");
  b.Connect("um", "y", "controller", "u_m");
  auto d = b.Build();
  plants::Context c = d->CreateDefaultContext();
  plants::SimulatorOptions o;
  o.t_final = 2 * h;
  std::vector<double> u;
  std::vector<Eigen::VectorXd> K;
  plants::Simulate(
      *d, o, &c, [&](const plants::Diagram& dd, const plants::Context& cc) {
        u.push_back(dd.Value(cc, dd.Signal("controller", "u_p"))[0]);
        K.push_back(dd.Value(cc, dd.Signal("controller", "K")));
      });
  ASSERT_EQ(u.size(), 3u);
  // Independent recursion written out by hand.
  const double e = 0.2;
  const double r[4] = {0.2, 0.5, 0.1, 0.2};
  double KI[4] = {0, 0, 0, 0}, KP[4] = {0, 0, 0, 0};
  for (int k = 0; k < 3; ++k) {
    double expected_u = 0.0;
    for (int i = 0; i < 4; ++i) {
      KI[i] = (KI[i] + h * L * e * r[i] * T[i]) / (1 + h * s1);
      KP[i] = (KP[i] + h * Lt * e * r[i] * Tb[i]) / (1 + h * s2);
      expected_u += (KI[i] + KP[i]) * r[i];
      EXPECT_NEAR(K[k][i], KI[i], 1e-12);
      EXPECT_NEAR(K[k][4 + i], KP[i], 1e-12);
    }
    EXPECT_NEAR(u[k], expected_u, 1e-12) << "sample " << k;
  }
}

class AntennaTable1 : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const Region region = DefaultAntennaRegion();
    open_ = new RunResult(ClosedLoop(region, true).Run(region.parameters));
    closed_ = new RunResult(ClosedLoop(region, false).Run(region.parameters));
  }
  static void TearDownTestSuite() {
    delete open_;
    delete closed_;
  }
  static RunResult* open_;
  static RunResult* closed_;
};
RunResult* AntennaTable1::open_ = nullptr;
RunResult* AntennaTable1::closed_ = nullptr;

TEST_F(AntennaTable1, TheOpenLoopDoesNotSettleWithinTheHorizon) {
  ASSERT_TRUE(open_->ok());
  EXPECT_FALSE(open_->metrics->settled);
  EXPECT_DOUBLE_EQ(open_->metrics->st,
                   24.5);  // charged the horizon, as Gao et al. do
  // Lightly damped: the deflection swings to the other side, so ME exceeds the
  // initial 0.1.
  EXPECT_GT(open_->metrics->me, 0.1);
}

TEST_F(AntennaTable1,
       TheClosedLoopWithTheStartingParametersSettlesInAFewSeconds) {
  ASSERT_TRUE(closed_->ok());
  EXPECT_TRUE(closed_->metrics->settled);
  EXPECT_GT(closed_->metrics->st, 2.0);
  EXPECT_LT(closed_->metrics->st, 6.0);
}

TEST_F(AntennaTable1, AdaptiveControlImprovesEveryComponentOfPI) {
  const Metrics& o = *open_->metrics;
  const Metrics& c = *closed_->metrics;
  EXPECT_LT(c.rms, 0.2 * o.rms);
  EXPECT_LT(c.me, 0.2 * o.me);
  EXPECT_LT(c.st, 0.3 * o.st);
  EXPECT_LT(c.pi, 0.2 * o.pi);  // Gao et al.: 1.82 against 9.61
}

TEST(ClosedLoop, ParametersAreSetPerRunWithoutRebuildingTheDiagram) {
  ClosedLoop loop(DefaultAntennaRegion());
  ControllerParameters slow = loop.region().parameters;
  slow.Set("L", 5.0);
  slow.Set("Ltilde", 5.0);
  const auto a = loop.Run(loop.region().parameters);
  const auto b = loop.Run(slow);
  const auto again = loop.Run(loop.region().parameters);
  ASSERT_TRUE(a.ok() && b.ok() && again.ok());
  EXPECT_NE(a.metrics->pi, b.metrics->pi);
  EXPECT_DOUBLE_EQ(a.metrics->pi,
                   again.metrics->pi);  // no hidden state carried between runs
}

}  // namespace
}  // namespace adaptune::adaptive
