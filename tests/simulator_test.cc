// The simulator: sampled blocks, the exact zero-order-hold path against CVODE,
// failures as outcomes.

#include "plants/simulator.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "adaptive/closed_loop.h"
#include "plants/diagram.h"
#include "plants/primitives.h"

namespace adaptune::plants {
namespace {

TEST(DiscretizeZeroOrderHold, MatchesTheScalarClosedForm) {
  // x' = -a x + b u with u held: x[k+1] = e^{-a h} x[k] + (b / a) (1 - e^{-a
  // h}) u[k].
  const double a = 0.7, b = 2.0, h = 0.3;
  LinearModel m{Eigen::MatrixXd::Constant(1, 1, -a),
                Eigen::MatrixXd::Constant(1, 1, b), Eigen::MatrixXd::Ones(1, 1),
                Eigen::MatrixXd::Zero(1, 1)};
  const auto d = DiscretizeZeroOrderHold(m, h);
  EXPECT_NEAR(d.Ad(0, 0), std::exp(-a * h), 1e-14);
  EXPECT_NEAR(d.Bd(0, 0), b / a * (1 - std::exp(-a * h)), 1e-14);
}

TEST(DiscretizeZeroOrderHold, MatchesTheDoubleIntegratorClosedForm) {
  // x'' = u: Ad = [[1, h], [0, 1]], Bd = [h^2 / 2, h].
  const double h = 0.25;
  LinearModel m{(Eigen::MatrixXd(2, 2) << 0, 1, 0, 0).finished(),
                Eigen::Vector2d(0, 1), Eigen::MatrixXd::Identity(2, 2),
                Eigen::MatrixXd::Zero(2, 1)};
  const auto d = DiscretizeZeroOrderHold(m, h);
  EXPECT_NEAR((d.Ad - (Eigen::MatrixXd(2, 2) << 1, h, 0, 1).finished()).norm(),
              0.0, 1e-14);
  EXPECT_NEAR((d.Bd - Eigen::Vector2d(h * h / 2, h)).norm(), 0.0, 1e-14);
}

TEST(Simulate, CallsTheObserverAtEverySampleHitIncludingBothEnds) {
  DiagramBuilder b;
  b.AddBlock<SampledSignal>(
      "clock", 0.1, 1,
      [](double t, Eigen::Ref<Eigen::VectorXd> y) { y[0] = t; });
  auto d = b.Build();
  Context c = d->CreateDefaultContext();
  SimulatorOptions o;
  o.t_final = 1.0;
  std::vector<double> seen;
  const auto summary =
      Simulate(*d, o, &c, [&](const Diagram& dd, const Context& cc) {
        seen.push_back(dd.Value(cc, dd.Signal("clock", "y"))[0]);
      });
  ASSERT_TRUE(summary.ok());
  ASSERT_EQ(seen.size(), 11u);
  EXPECT_NEAR(seen.front(), 0.0, 1e-15);
  EXPECT_NEAR(seen[5], 0.5, 1e-12);
  EXPECT_NEAR(seen.back(), 1.0, 1e-12);
  EXPECT_EQ(summary.sample_hits, 11);
}

// Largest difference in y_p and u_p between the exact path and CVODE at the
// given tolerance.
double CvodeDeparture(double rtol,
                      adaptive::RunResult* exact_out = nullptr,
                      adaptive::RunResult* cvode_out = nullptr) {
  adaptive::Region region = adaptive::DefaultAntennaRegion();
  region.simulation.rtol = rtol;
  region.simulation.atol = rtol * 1e-2;
  adaptive::ClosedLoop loop(region);
  const auto exact =
      loop.Run(region.parameters, true, SimulationMethod::kExactZoh);
  const auto cvode =
      loop.Run(region.parameters, true, SimulationMethod::kCvode);
  EXPECT_TRUE(exact.ok());
  EXPECT_TRUE(cvode.ok());
  EXPECT_EQ(exact.trace.size(), cvode.trace.size());
  double worst = 0.0;
  for (size_t k = 0; k < exact.trace.size() && k < cvode.trace.size(); ++k) {
    worst = std::max(worst, std::abs(exact.trace[k].y_p - cvode.trace[k].y_p));
    worst = std::max(worst, std::abs(exact.trace[k].u_p - cvode.trace[k].u_p));
  }
  if (exact_out) *exact_out = exact;
  if (cvode_out) *cvode_out = cvode;
  return worst;
}

TEST(Simulate, TheExactPathAndCvodeAgreeOnTheAntennaClosedLoop) {
  adaptive::RunResult exact, cvode;
  const double loose = CvodeDeparture(1e-8, &exact, &cvode);
  EXPECT_EQ(exact.summary.method, SimulationMethod::kExactZoh);
  EXPECT_EQ(cvode.summary.method, SimulationMethod::kCvode);
  EXPECT_GT(cvode.summary.rhs_evaluations, 0);
  EXPECT_EQ(exact.summary.rhs_evaluations, 0);
  // Signals are of size 0.1; 2450 restarts at rtol 1e-8 leave a few 1e-7 of
  // global error.
  EXPECT_LT(loose, 3e-6);
  EXPECT_NEAR(exact.metrics->pi, cvode.metrics->pi, 1e-5);
  EXPECT_NEAR(exact.metrics->st, cvode.metrics->st, 1e-4);
  // And CVODE converges to the exact path as its tolerance tightens.
  const double tight = CvodeDeparture(1e-11);
  EXPECT_LT(tight, 1e-8);
  EXPECT_LT(tight, 0.05 * loose);
}

TEST(Simulate, ACvodeFailureIsATerminationNotACrash) {
  // x' = x^2 from x(0) = 1 blows up at t = 1: CVODE cannot pass it.
  class Blowup final : public Block {
   public:
    Blowup() : Block("blowup") {
      DeclareOutputPort("y");
      DeclareContinuousState(Eigen::VectorXd::Ones(1));
    }
    void CalcOutput(const BlockContext& c,
                    int,
                    Eigen::Ref<Eigen::VectorXd> y) const override {
      y = c.continuous_state();
    }
    void CalcDerivatives(const BlockContext& c,
                         Eigen::Ref<Eigen::VectorXd> xdot) const override {
      xdot[0] = c.continuous_state()[0] * c.continuous_state()[0];
    }
  };
  DiagramBuilder b;
  b.AddBlock<Blowup>();
  auto d = b.Build();
  Context c = d->CreateDefaultContext();
  SimulatorOptions o;
  o.t_final = 2.0;
  o.output_period = 0.5;
  o.divergence_limit = 1e300;
  const auto summary = Simulate(*d, o, &c);
  EXPECT_EQ(summary.termination, Termination::kSolverFailed)
      << summary.FullReport();
  EXPECT_THAT(summary.message, ::testing::HasSubstr("CV_"));
  EXPECT_LT(summary.t_end, 1.0 + 1e-9);
}

TEST(Simulate, AStateBeyondTheLimitEndsTheRunAsDiverged) {
  adaptive::ClosedLoop loop(adaptive::DefaultAntennaRegion());
  auto S = loop.region().parameters;
  S.Set("L", 1e7);
  S.Set("Ltilde", 1e7);
  const auto r = loop.Run(S);
  EXPECT_EQ(r.summary.termination, Termination::kDiverged)
      << r.summary.FullReport();
  EXPECT_FALSE(r.metrics.has_value());
  EXPECT_LT(r.summary.t_end, loop.region().simulation.horizon);
}

// A plant whose A couples states {0, 3} and {1, 2, 4} (not contiguous), driven
// by a sampled input on both columns of B, a third column unused.
struct CoupledPlant {
  LinearModel model;
  Eigen::VectorXd x0;
  CoupledPlant() {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(5, 5);
    A(0, 0) = -0.5, A(0, 3) = 2.0, A(3, 0) = -2.0, A(3, 3) = -0.1;
    A(1, 1) = -1.0, A(1, 2) = 0.3, A(2, 4) = 1.0, A(4, 1) = -4.0;
    A(4, 4) = -0.2, A(2, 2) = -0.05;
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(5, 3);
    B(0, 0) = 1.0, B(3, 0) = 0.5, B(4, 1) = 2.0, B(1, 0) = -0.3;
    model = {A, B, Eigen::MatrixXd::Identity(5, 5),
             Eigen::MatrixXd::Zero(5, 3)};
    x0 = (Eigen::VectorXd(5) << 0.1, -0.2, 0.3, 0.05, 0.0).finished();
  }
};

// Simulates the plant under u_k = (sin k h, cos k h, 1) to t_final; returns
// the state at the end.
Eigen::VectorXd SimulateCoupled(const CoupledPlant& p,
                                double h,
                                double t_final) {
  DiagramBuilder b;
  b.AddBlock<SampledSignal>("u", h, 3,
                            [](double t, Eigen::Ref<Eigen::VectorXd> y) {
                              y << std::sin(t), std::cos(t), 1.0;
                            });
  b.AddBlock<LinearSystem>("plant", p.model, p.x0);
  b.Connect("u", "y", "plant", "u");
  auto d = b.Build();
  Context c = d->CreateDefaultContext();
  SimulatorOptions o;
  o.method = SimulationMethod::kExactZoh;
  o.t_final = t_final;
  EXPECT_TRUE(Simulate(*d, o, &c).ok());
  return c.continuous_state;
}

TEST(Simulate, TheExactPathStepsCoupledStateGroupsAsTheWholeDiscretisation) {
  // The exact path splits A into independent groups of states; the result
  // must be the whole model's ZOH recursion (computed here directly), with a
  // shorter last interval when t_final is not on the grid.
  const CoupledPlant p;
  const double h = 0.05, t_final = 2.02;  // 40 intervals of h, then 0.02 s
  const auto full = DiscretizeZeroOrderHold(p.model, h);
  const auto last = DiscretizeZeroOrderHold(p.model, 0.02);
  Eigen::VectorXd x = p.x0;
  for (int k = 0; k <= 40; ++k) {
    const double t = k * h;
    const Eigen::Vector3d u(std::sin(t), std::cos(t), 1.0);
    const auto& d = k < 40 ? full : last;
    x = d.Ad * x + d.Bd * u;
  }
  const Eigen::VectorXd simulated = SimulateCoupled(p, h, t_final);
  EXPECT_LT((simulated - x).lpNorm<Eigen::Infinity>(), 1e-13)
      << simulated.transpose() << "\n"
      << x.transpose();
}

TEST(Simulate, ADifferentPlantIsNeverServedFromTheDiscretisationsKept) {
  // The exact path keeps the discretisations of the models it has seen; a
  // model that differs in one entry must get its own.
  CoupledPlant p;
  const Eigen::VectorXd first = SimulateCoupled(p, 0.05, 1.0);
  EXPECT_EQ(SimulateCoupled(p, 0.05, 1.0), first);  // the same, bit for bit
  p.model.A(2, 4) = 1.5;
  const Eigen::VectorXd changed = SimulateCoupled(p, 0.05, 1.0);
  const auto d = DiscretizeZeroOrderHold(p.model, 0.05);
  Eigen::VectorXd x = p.x0;
  for (int k = 0; k < 20; ++k) {
    const Eigen::Vector3d u(std::sin(k * 0.05), std::cos(k * 0.05), 1.0);
    x = d.Ad * x + d.Bd * u;
  }
  EXPECT_LT((changed - x).lpNorm<Eigen::Infinity>(), 1e-13);
  EXPECT_GT((changed - first).lpNorm<Eigen::Infinity>(), 1e-3);
}

TEST(Simulate, ANanStateEndsTheRunAsDivergedWithItsOwnMessage) {
  CoupledPlant p;
  DiagramBuilder b;
  b.AddBlock<SampledSignal>("u", 0.1, 3,
                            [](double t, Eigen::Ref<Eigen::VectorXd> y) {
                              y << (t > 0.45 ? std::nan("") : 0.0), 0.0, 0.0;
                            });
  b.AddBlock<LinearSystem>("plant", p.model, p.x0);
  b.Connect("u", "y", "plant", "u");
  auto d = b.Build();
  Context c = d->CreateDefaultContext();
  SimulatorOptions o;
  o.t_final = 2.0;
  const auto summary = Simulate(*d, o, &c);
  EXPECT_EQ(summary.termination, Termination::kDiverged);
  EXPECT_THAT(summary.message,
              ::testing::HasSubstr("NaN or infinite at t = 0.6 s"));
}

TEST(SimulatorOptions, IsValidSaysWhatIsWrong) {
  SimulatorOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.t_final = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("t_final"));
  o = SimulatorOptions{};
  o.cvode.rtol = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("rtol"));
}

TEST(SimulatorSummary, SaysNotRunUntilItHasRun) {
  SimulatorSummary s;
  EXPECT_EQ(s.message, "not run");
  EXPECT_EQ(s.termination, Termination::kNotRun);
  EXPECT_THAT(s.FullReport(), ::testing::HasSubstr("not_run"));
}

TEST(Enums, NamesRoundTrip) {
  for (auto m : {SimulationMethod::kAuto, SimulationMethod::kCvode,
                 SimulationMethod::kExactZoh}) {
    SimulationMethod back;
    ASSERT_TRUE(FromString(ToString(m), &back));
    EXPECT_EQ(back, m);
  }
  for (auto t : {Termination::kNotRun, Termination::kFinished,
                 Termination::kDiverged, Termination::kSolverFailed}) {
    Termination back;
    ASSERT_TRUE(FromString(ToString(t), &back));
    EXPECT_EQ(back, t);
  }
  SimulationMethod m;
  EXPECT_FALSE(FromString("euler", &m));
}

}  // namespace
}  // namespace adaptune::plants
