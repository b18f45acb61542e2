// The generalized secant learner (Beigi, Li & Longman) and its rivals on the
// built-in plants: zero tracking error within mp + 1 repetitions on the linear
// plant, the lifted model checked against the plant, the nonlinear plants.

#include "ilc/ilc.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

namespace adaptune::ilc {
namespace {

constexpr int kSteps = 9;
constexpr double kHorizon = 2.0;

IlcResult Learn(const std::string& plant,
                const Eigen::MatrixXd& P0,
                IlcOptions o = {}) {
  o.max_repetitions = 40;
  return RunIlc(PlantRepetition(plant, kSteps, kHorizon),
                DefaultTrajectory(kSteps, kHorizon),
                Eigen::MatrixXd::Zero(kSteps, 1), P0, o);
}

// The plant is linear, so its lifted model maps any input change exactly.
TEST(Ilc, TheLinearPlantsLiftedModelPredictsEveryRepetition) {
  const auto repeat = PlantRepetition("linear-msd", kSteps, kHorizon);
  const Eigen::MatrixXd P = LinearMsdModel(kSteps, kHorizon);
  std::mt19937 g(3);
  std::normal_distribution<double> n;
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::MatrixXd u(kSteps, 1);
    for (int t = 0; t < kSteps; ++t) u(t, 0) = n(g);
    const Eigen::VectorXd predicted = P * Lift(u);
    EXPECT_LT((Lift(repeat(u)) - predicted).norm(), 1e-12 * predicted.norm());
  }
  // Lower triangular: an input never acts before it is applied.
  EXPECT_LT(P.triangularView<Eigen::StrictlyUpper>().toDenseMatrix().norm(),
            1e-300);
  EXPECT_GT(P(0, 0), 0.0);
}

TEST(Ilc, SecantReachesZeroErrorWithinMpPlusOneRepetitions) {
  const auto r =
      Learn("linear-msd", 0.05 * Eigen::MatrixXd::Identity(kSteps, kSteps));
  ASSERT_GE(r.converged_at, 0) << r.message;
  EXPECT_LE(r.converged_at, kSteps + 1);
  EXPECT_LE(r.sse[r.converged_at], 1e-20 * r.sse[0]);
  // With the exact model the first learned input is already the answer.
  const auto exact = Learn("linear-msd", LinearMsdModel(kSteps, kHorizon));
  EXPECT_EQ(exact.converged_at, 1);
}

// From perturbed models: at mp + 1 the error is what round-off in the secant
// updates leaves (1e-20 to 6e-17 relative here), and zero (1e-20) one
// repetition later at most.
TEST(Ilc, SecantConvergesFromPerturbedModels) {
  std::mt19937 g(1);
  std::normal_distribution<double> n;
  const Eigen::MatrixXd P = LinearMsdModel(kSteps, kHorizon);
  IlcOptions no_rejection;
  no_rejection.rho = 0.0;
  for (int trial = 0; trial < 6; ++trial) {
    Eigen::MatrixXd P0 = P;
    for (int i = 0; i < kSteps; ++i)
      for (int j = 0; j < kSteps; ++j) P0(i, j) += 0.05 * n(g);
    const auto r = Learn("linear-msd", P0, no_rejection);
    ASSERT_GE(r.converged_at, 0) << r.message;
    EXPECT_LE(r.converged_at, kSteps + 2);
    EXPECT_LE(r.sse[kSteps + 1], 1e-8 * r.sse[0]);
    std::printf("perturbed P0 %d: SSE at mp + 1 %.1e, converged at %d\n", trial,
                r.sse[kSteps + 1] / r.sse[0], r.converged_at);
  }
}

TEST(Ilc, SecantLearnsTheNonlinearPlants) {
  for (const char* plant : {"nonlinear-msd", "pendulum"}) {
    const auto r = Learn(plant, LinearMsdModel(kSteps, kHorizon));
    ASSERT_GE(r.converged_at, 0) << plant << ": " << r.message;
    EXPECT_LE(r.sse[r.converged_at], 1e-20 * r.sse[0]);
    EXPECT_LE(r.converged_at, 25) << plant;  // the paper: 8 and 9 (ceiling 10)
  }
}

// The rank-one (Sherman-Morrison) path and the direct path take the same
// steps: the same SSE history and the same learned P, to round-off.
TEST(Ilc, TheRankOneUpdateMatchesTheDirectComputation) {
  for (const char* plant : {"linear-msd", "pendulum"}) {
    IlcOptions fast, direct;
    direct.update = "direct";
    const Eigen::MatrixXd P0 = LinearMsdModel(kSteps, kHorizon) +
                               0.01 * Eigen::MatrixXd::Identity(kSteps, kSteps);
    const auto a = Learn(plant, P0, fast), b = Learn(plant, P0, direct);
    ASSERT_EQ(a.sse.size(), b.sse.size()) << plant;
    for (size_t k = 0; k < a.sse.size(); ++k) {
      if (b.sse[k] < 1e-12 * b.sse[0]) break;  // round-off from here on
      EXPECT_NEAR(a.sse[k], b.sse[k], 1e-6 * b.sse[k] + 1e-14)
          << plant << " " << k;
    }
    EXPECT_EQ(a.converged_at, b.converged_at) << plant;
    // The learned P agrees too on the linear plant; on the pendulum the last
    // updates are made from errors at round-off, where the paths part.
    if (std::string(plant) == "linear-msd") {
      EXPECT_LT((a.P - b.P).norm(), 1e-6 * b.P.norm());
    }
  }
}

// The rivals that minimise the SSE directly need far more repetitions than
// the secant method's mp + 1 (Beigi et al.'s comparison): BFGS pays mp
// repetitions per finite-difference gradient, the coordinate search one line
// search per input.
// A poorly scaled P0 (5 I, a hundred times the plant's first Markov
// parameter): with Gram-Schmidt done once, z^k loses orthogonality, and
// without Barnes' test the SSE stalls (flat at about 1e-4, the paper's Fig. 2);
// the rejection test rescues it. With Gram-Schmidt twice (the default) it
// converges without rejections.
TEST(Ilc, WithoutTheRejectionTestALossOfOrthogonalityStalls) {
  const Eigen::MatrixXd P0 = 5.0 * Eigen::MatrixXd::Identity(kSteps, kSteps);
  IlcOptions once;
  once.reorthogonalise = false;
  once.rho = 0.0;
  const auto stalled = Learn("linear-msd", P0, once);
  EXPECT_LT(stalled.converged_at, 0);
  for (size_t k = 12; k < stalled.sse.size(); ++k)
    EXPECT_GT(stalled.sse[k], 1e-6 * stalled.sse[0]) << k;
  once.rho = 1e-4;
  const auto rescued = Learn("linear-msd", P0, once);
  EXPECT_GE(rescued.converged_at, 0);
  EXPECT_GT(std::count(rescued.rejected.begin(), rescued.rejected.end(), true),
            0);
  IlcOptions twice;
  twice.rho = 0.0;
  const auto fine = Learn("linear-msd", P0, twice);
  ASSERT_GE(fine.converged_at, 0);
  EXPECT_LE(fine.converged_at, kSteps + 3);
}

TEST(Ilc, DirectMinimisersNeedManyMoreRepetitions) {
  const Eigen::MatrixXd P0 = 0.05 * Eigen::MatrixXd::Identity(kSteps, kSteps);
  auto first_below = [](const IlcResult& r, double level) {
    for (size_t k = 0; k < r.sse.size(); ++k)
      if (r.sse[k] <= level * r.sse[0]) return static_cast<int>(k);
    return -1;
  };
  IlcOptions bfgs, search;
  bfgs.method = "bfgs-fd";
  search.method = "direct-search";
  bfgs.max_repetitions = search.max_repetitions = 150;
  auto run = [&](const IlcOptions& o) {
    return RunIlc(PlantRepetition("linear-msd", kSteps, kHorizon),
                  DefaultTrajectory(kSteps, kHorizon),
                  Eigen::MatrixXd::Zero(kSteps, 1), P0, o);
  };
  const auto b = run(bfgs), d = run(search);
  const int secant = first_below(Learn("linear-msd", P0), 1e-6);
  ASSERT_GT(secant, 0);
  EXPECT_GT(first_below(b, 1e-6), 3 * secant);  // 60 here
  EXPECT_LT(first_below(b, 1e-6), 150);
  EXPECT_EQ(first_below(d, 1e-6), -1);  // 1302 here
  // Powell's conjugate directions with exact line searches on a quadratic
  // reach zero error, but in hundreds of repetitions.
  IlcOptions powell;
  powell.method = "powell";
  powell.max_repetitions = 600;
  const auto pw = run(powell);
  EXPECT_GT(first_below(pw, 1e-6), 10 * secant);  // 300 here
  EXPECT_GE(pw.converged_at, 0);                  // 480 here
  // Both make progress from the initial input.
  EXPECT_LT(*std::min_element(b.sse.begin(), b.sse.end()), b.sse[0]);
  EXPECT_LT(*std::min_element(d.sse.begin(), d.sse.end()), 0.1 * d.sse[0]);
}

// ERA / Ho-Kalman on the time-invariant plant: one impulse repetition gives
// the Markov parameters, the realisation has the plant's order (2), the
// completed P is the plant's, and the next input tracks exactly.
TEST(Ilc, EraIdentifiesTheLinearPlantFromOneImpulse) {
  IlcOptions era;
  era.method = "era";
  const auto r =
      Learn("linear-msd", Eigen::MatrixXd::Identity(kSteps, kSteps), era);
  EXPECT_EQ(r.converged_at, 2) << r.message;
  EXPECT_NE(r.message.find("ERA order 2"), std::string::npos) << r.message;
  const Eigen::MatrixXd P = LinearMsdModel(kSteps, kHorizon);
  EXPECT_LT((r.P - P).norm(), 1e-6 * P.norm());
}

TEST(Ilc, RivalsAndFailures) {
  const Eigen::MatrixXd P = LinearMsdModel(kSteps, kHorizon);
  IlcOptions inverse;
  inverse.method = "inverse";
  EXPECT_EQ(Learn("linear-msd", P, inverse).converged_at, 1);
  // The model-inverse law with a crude model stalls on a nonlinear plant that
  // the secant method learns; a repetition that fails ends the run cleanly.
  const auto pendulum = Learn(
      "pendulum", 0.05 * Eigen::MatrixXd::Identity(kSteps, kSteps), inverse);
  EXPECT_TRUE(pendulum.failed || pendulum.converged_at < 0);
  IlcOptions ptype;
  ptype.method = "p-type";
  ptype.gain = 1.0;
  const auto p = Learn("linear-msd", P, ptype);
  EXPECT_LT(p.sse[1], p.sse[0]);  // it learns, slowly
  EXPECT_THROW(RunIlc(PlantRepetition("linear-msd", kSteps, kHorizon),
                      DefaultTrajectory(kSteps, kHorizon),
                      Eigen::MatrixXd::Zero(kSteps, 1),
                      Eigen::MatrixXd::Identity(2, 2), {}),
               std::invalid_argument);
  EXPECT_THROW(PlantRepetition("crane", 9, 2.0), std::invalid_argument);
}

}  // namespace
}  // namespace adaptune::ilc
