// The generalized secant learner (Beigi, Li & Longman) and its rivals on the
// built-in plants: zero tracking error within mp + 1 repetitions on the linear
// plant, the lifted model checked against the plant, the nonlinear plants.

#include "ilc/ilc.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <random>

#include "ilc/step_window.h"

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

// "Any reasonable P0": scaled identities from 0.4 to 400 times the plant's
// first Markov parameter (0.025 at p = 9), the model scaled by 1/2 and 2, and
// random models: the exact one plus noise of 0.05 per entry (about half its
// norm), or each entry off by up to 50 %. Zero error (1e-20 relative) by
// repetition mp + 1 = 10 from every one.
TEST(Ilc, SecantReachesZeroErrorWithinMpPlusOneFromAnyReasonableP0) {
  const Eigen::MatrixXd P = LinearMsdModel(kSteps, kHorizon);
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(kSteps, kSteps);
  std::vector<std::pair<std::string, Eigen::MatrixXd>> starts;
  for (double s : {0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0})
    starts.emplace_back("identity x " + std::to_string(s), s * I);
  starts.emplace_back("model / 2", 0.5 * P);
  starts.emplace_back("model x 2", 2.0 * P);
  std::mt19937 g(1);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(-0.5, 0.5);
  for (int trial = 0; trial < 6; ++trial) {
    Eigen::MatrixXd noisy = P, relative = P;
    for (int i = 0; i < kSteps; ++i) {
      for (int j = 0; j < kSteps; ++j) {
        noisy(i, j) += 0.05 * normal(g);
        relative(i, j) *= 1.0 + uniform(g);
      }
    }
    starts.emplace_back("model + noise " + std::to_string(trial), noisy);
    starts.emplace_back("model x (1 +- 50 %) " + std::to_string(trial),
                        relative);
  }
  for (const auto& [name, P0] : starts) {
    const auto r = Learn("linear-msd", P0);
    ASSERT_GE(r.converged_at, 0) << name << ": " << r.message;
    EXPECT_LE(r.converged_at, kSteps + 1) << name;
    EXPECT_LE(r.sse[r.converged_at], 1e-20 * r.sse[0]) << name;
  }
}

// The window's |R^-1|_F is |pinv(W)|_F of its normalised steps and the new
// one, computed here independently by an SVD, also for nearly dependent
// steps and after the oldest step has dropped out; z is orthogonal to every
// step in the window.
TEST(Ilc, TheStepWindowMeasuresItsConditioning) {
  constexpr int kDim = 7;
  StepWindow window(4, 2);
  std::deque<Eigen::VectorXd> kept;
  std::mt19937 g(5);
  std::normal_distribution<double> n;
  auto random = [&]() {
    Eigen::VectorXd v(kDim);
    for (int i = 0; i < kDim; ++i) v(i) = n(g);
    return v;
  };
  for (int k = 0; k < 9; ++k) {
    Eigen::VectorXd v = random();
    if (k >= 3) v = kept.back() + 1e-3 * v;  // leaning on the last step
    const auto along = window.Project(v);
    Eigen::MatrixXd W(kDim, static_cast<long>(kept.size()) + 1);
    for (size_t j = 0; j < kept.size(); ++j)
      W.col(static_cast<long>(j)) = kept[j] / kept[j].norm();
    W.col(W.cols() - 1) = v / v.norm();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(W);
    const double pinv_f = svd.singularValues().cwiseInverse().norm();
    EXPECT_NEAR(along.amplification, pinv_f, 1e-8 * pinv_f) << k;
    for (const auto& step : kept)
      EXPECT_LT(std::abs(step.dot(along.z)), 1e-12 * step.norm() * v.norm());
    EXPECT_NEAR(along.cosine, along.z.norm() / v.norm(), 1e-15);
    window.Push(v);
    kept.push_back(v);
    if (kept.size() > 4) kept.pop_front();
  }
}

// Once full, the window drops its oldest step by rotations instead of being
// rebuilt: over 60 steps (ten times its capacity, one step a copy of an
// earlier one, which adds no direction and makes the next drops rebuild), its
// projections equal those of a window made afresh from the same last steps.
TEST(Ilc, TheFullWindowDowndatesAsARebuildWould) {
  constexpr int kDim = 9, kCapacity = 6;
  StepWindow window(kCapacity, 2);
  std::deque<Eigen::VectorXd> kept;
  std::mt19937 g(11);
  std::normal_distribution<double> n;
  auto random = [&]() {
    Eigen::VectorXd v(kDim);
    for (int i = 0; i < kDim; ++i) v(i) = n(g);
    return v;
  };
  for (int k = 0; k < 60; ++k) {
    // Steps of many sizes, as near convergence; step 30 repeats step 28.
    Eigen::VectorXd v = std::pow(10.0, -(k % 5)) * random();
    if (k == 30) v = kept[kept.size() - 2];
    window.Push(v);
    kept.push_back(v);
    if (kept.size() > kCapacity) kept.pop_front();
    StepWindow fresh(kCapacity, 2);
    for (const auto& step : kept) fresh.Push(step);
    const Eigen::VectorXd probe = random();
    const auto a = window.Project(probe), b = fresh.Project(probe);
    EXPECT_LT((a.z - b.z).norm(), 1e-12 * probe.norm()) << k;
    EXPECT_NEAR(a.cosine, b.cosine, 1e-12) << k;
    EXPECT_NEAR(a.amplification, b.amplification, 1e-9 * b.amplification) << k;
  }
  // Rebuilt only while the copy was in the window (its six drops), and at
  // most once more, if the copy's own drop left the rest to rebuild.
  EXPECT_GE(window.rebuilds(), 1u);
  EXPECT_LE(window.rebuilds(), static_cast<size_t>(kCapacity) + 1);
}

// Without the window's conditioning test the mp + 1 bound holds only in exact
// arithmetic: from P0 = I the steps collapse towards one direction (their
// cosines against the window fall to 1e-3, each above Barnes' rho, but their
// window becomes numerically singular), so P^mp is wrong along the last
// direction and repetition mp + 1 misses (1e-4 relative here). With it, the
// steps that would make the window worse conditioned than 1e4 are replaced by
// steps along z^k, and repetition mp + 1 is at zero error.
TEST(Ilc, WithoutTheConditioningTestRoundOffCostsTheBound) {
  const Eigen::MatrixXd P0 = Eigen::MatrixXd::Identity(kSteps, kSteps);
  IlcOptions off;
  off.condition_limit = 0.0;
  const auto collapsed = Learn("linear-msd", P0, off);
  EXPECT_GT(collapsed.sse[kSteps + 1], 1e-12 * collapsed.sse[0]);
  EXPECT_EQ(std::count(collapsed.steps.begin(), collapsed.steps.end(),
                       StepKind::kConditioning),
            0);
  const auto kept = Learn("linear-msd", P0);
  EXPECT_LE(kept.sse[kSteps + 1], 1e-20 * kept.sse[0]);
  EXPECT_GT(
      std::count(kept.steps.begin(), kept.steps.end(), StepKind::kConditioning),
      0);
  // A replacement moves along z^k by the model's best step there (at least
  // the rejected step's own part along z^k, at most its size), so the error
  // grows little if at all (at most 1.6 times over P0 = s I, s = 0.1 .. 10),
  // where a step of the rejected step's size along z^k (Barnes' rule) took it
  // from 0.005 to 19 times the first repetition's from P0 = 2 I.
  for (double s : {0.1, 1.0, 2.0, 10.0}) {
    const auto r =
        Learn("linear-msd", s * Eigen::MatrixXd::Identity(kSteps, kSteps));
    for (size_t k = 1; k < r.sse.size(); ++k) {
      if (r.steps[k] == StepKind::kConditioning) {
        EXPECT_LE(r.sse[k], 2.0 * r.sse[k - 1]) << s << " " << k;
      }
    }
  }
}

// Once the model satisfies mp secant pairs it is the linear plant, and its
// step is exact even where it lies almost in the window of the last mp - 1
// steps (Barnes' test would reject it: from P0 = 0.02 I its cosine is 1e-8).
// It is applied without an update of P, and the error is zero.
TEST(Ilc, AStepOfACompleteModelIsAppliedWithoutAnUpdate) {
  const auto r =
      Learn("linear-msd", 0.02 * Eigen::MatrixXd::Identity(kSteps, kSteps));
  const auto at =
      std::find(r.steps.begin(), r.steps.end(), StepKind::kNoUpdate) -
      r.steps.begin();
  ASSERT_LT(at, static_cast<long>(r.steps.size())) << "no step without update";
  EXPECT_GT(at, kSteps);  // only after mp updates
  EXPECT_EQ(r.converged_at, at);
  EXPECT_LE(r.sse[at], 1e-20 * r.sse[0]);
  // The learned model is the plant's.
  const Eigen::MatrixXd P = LinearMsdModel(kSteps, kHorizon);
  EXPECT_LT((r.P - P).norm(), 1e-8 * P.norm());
}

// One step identifies a time-invariant single-input model exactly: the
// linear plant's (against its impulse response, LinearMsdModel), and a random
// two-output one; a step that leaves the first input alone cannot.
TEST(Ilc, OneStepIdentifiesATimeInvariantModel) {
  const auto repeat = PlantRepetition("linear-msd", kSteps, kHorizon);
  Eigen::VectorXd v = Eigen::VectorXd::LinSpaced(kSteps, 1.0, -0.5);
  const Eigen::VectorXd de = Lift(repeat(Unlift(v, 1))) -
                             Lift(repeat(Eigen::MatrixXd::Zero(kSteps, 1)));
  const Eigen::MatrixXd P = LinearMsdModel(kSteps, kHorizon);
  EXPECT_LT((IdentifyToeplitz(v, de, 1) - P).norm(), 1e-10 * P.norm());
  std::mt19937 g(3);
  std::normal_distribution<double> n;
  Eigen::MatrixXd H(2, kSteps), T = Eigen::MatrixXd::Zero(2 * kSteps, kSteps);
  for (int t = 0; t < kSteps; ++t) H.col(t) << n(g), n(g);
  for (int t = 0; t < kSteps; ++t)
    for (int j = 0; j <= t; ++j) T.block(2 * t, j, 2, 1) = H.col(t - j);
  EXPECT_LT((IdentifyToeplitz(v, T * v, 2) - T).norm(), 1e-10 * T.norm());
  v(0) = 0.0;
  EXPECT_THROW(IdentifyToeplitz(v, T * v, 2), std::invalid_argument);
  // The learner with it: the linear plant tracks exactly at repetition 2.
  IlcOptions o;
  o.identify_p0 = true;
  EXPECT_EQ(
      Learn("linear-msd", 0.05 * Eigen::MatrixXd::Identity(kSteps, kSteps), o)
          .converged_at,
      2);
}

TEST(Ilc, SecantLearnsTheNonlinearPlants) {
  for (const char* plant : {"nonlinear-msd", "pendulum"}) {
    const auto r = Learn(plant, LinearMsdModel(kSteps, kHorizon));
    ASSERT_GE(r.converged_at, 0) << plant << ": " << r.message;
    EXPECT_LE(r.sse[r.converged_at], 1e-20 * r.sse[0]);
    EXPECT_LE(r.converged_at, 25) << plant;  // the paper: 8 and 9 (ceiling 10)
  }
}

// The self-tuning start (Beigi et al. began with a self-tuning regulator's
// repetition): the held linear plant is exactly a second-order ARX model, so
// the regulator's least-squares estimate ends at it (to the prior's weight,
// 1/covariance) and its model is the exact lifted model; once the estimate has
// seen four samples the one-step-ahead law tracks the trajectory.
TEST(Ilc, TheSelfTuningRegulatorIdentifiesTheLinearPlant) {
  const auto repeat = PlantRepetition("linear-msd", kSteps, kHorizon);
  const Eigen::MatrixXd yd = DefaultTrajectory(kSteps, kHorizon);
  const auto start = SelfTuningRepetition(repeat, yd, 0.05);
  const Eigen::MatrixXd P = LinearMsdModel(kSteps, kHorizon);
  EXPECT_LT((start.P - P).norm(), 1e-4 * P.norm());
  // The exact discrete model: y(t+1) = tr(Ad) y(t) - det(Ad) y(t-1) + ...
  // with Ad = expm(A h) of x' = [0 1; -1 -1] x (m = c = k = 1), i.e.
  // a1 = 2 exp(-h/2) cos(w h), a2 = -exp(-h), w = sqrt(3)/2.
  const double h = kHorizon / kSteps, w = std::sqrt(3.0) / 2.0;
  EXPECT_NEAR(start.theta(0), 2.0 * std::exp(-h / 2.0) * std::cos(w * h), 1e-5);
  EXPECT_NEAR(start.theta(1), -std::exp(-h), 1e-5);
  EXPECT_NEAR(start.theta(2), P(0, 0), 1e-5 * std::abs(P(0, 0)));
  const Eigen::MatrixXd y = repeat(start.u);
  for (int t = 5; t < kSteps; ++t)
    EXPECT_NEAR(y(t, 0), yd(t, 0), 1e-3 * std::abs(yd(t, 0))) << t;
  EXPECT_THROW(SelfTuningRepetition(repeat, yd, 0.0), std::invalid_argument);
}

// From the self-tuning start the secant learner reaches zero error (1e-20 of
// repetition 0) on the pendulum at repetition 9, the paper's figure; the
// nonlinear spring takes 12 (the paper: 8), the linear plant 2.
TEST(Ilc, FromTheSelfTuningStartThePendulumTracksAtThePapersRepetition) {
  const Eigen::MatrixXd yd = DefaultTrajectory(kSteps, kHorizon);
  for (const auto& [plant, expected] :
       {std::pair<const char*, int>{"linear-msd", 2},
        {"nonlinear-msd", 12},
        {"pendulum", 9}}) {
    const auto repeat = PlantRepetition(plant, kSteps, kHorizon);
    const auto start = SelfTuningRepetition(repeat, yd, 0.05);
    IlcOptions o;
    o.max_repetitions = 40;
    const auto r = RunIlc(repeat, yd, start.u, start.P, o);
    EXPECT_EQ(r.converged_at, expected) << plant << ": " << r.message;
    EXPECT_FALSE(r.diverged) << plant;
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
  IlcOptions once;  // the paper's learner: Barnes' test, no conditioning test
  once.reorthogonalise = false;
  once.condition_limit = 0.0;
  once.rho = 0.0;
  const auto stalled = Learn("linear-msd", P0, once);
  EXPECT_LT(stalled.converged_at, 0);
  for (size_t k = 12; k < stalled.sse.size(); ++k)
    EXPECT_GT(stalled.sse[k], 1e-6 * stalled.sse[0]) << k;
  once.rho = 1e-4;
  const auto rescued = Learn("linear-msd", P0, once);
  EXPECT_GE(rescued.converged_at, 0);
  EXPECT_GT(std::count_if(rescued.steps.begin(), rescued.steps.end(), Replaced),
            0);
  IlcOptions twice;
  twice.rho = 0.0;
  twice.condition_limit = 0.0;
  const auto fine = Learn("linear-msd", P0, twice);
  ASSERT_GE(fine.converged_at, 0);
  EXPECT_LE(fine.converged_at, kSteps + 3);
  // adaptune's default (twice, Barnes' test, the conditioning test).
  const auto best = Learn("linear-msd", P0);
  ASSERT_GE(best.converged_at, 0);
  EXPECT_LE(best.converged_at, kSteps + 1);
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
  // Rosenbrock's rotating coordinates turn the set towards the valley and
  // beat the fixed coordinates (1e-3 against 2.3e-3 after 150 repetitions
  // here), but need 1945 repetitions to reach 1e-6.
  IlcOptions rosenbrock;
  rosenbrock.method = "rosenbrock";
  rosenbrock.max_repetitions = 150;
  const auto ro = run(rosenbrock);
  EXPECT_EQ(first_below(ro, 1e-6), -1);
  const auto least = [](const IlcResult& r) {
    return *std::min_element(r.sse.begin(), r.sse.end());
  };
  EXPECT_LT(least(ro), 0.7 * least(d));
  // All make progress from the initial input.
  EXPECT_LT(least(b), b.sse[0]);
  EXPECT_LT(least(d), 0.1 * d.sse[0]);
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

// A plant with more inputs than outputs (m = 2, q = 1: x(k+1) = 0.5 x(k) +
// u1(k) + 0.3 u2(k), y = x), once a silent divergence (SSE 1e13 times the
// start): from the time-structured identity model the secant learner reaches
// zero error (by mp + 1 = 13 repetitions here), and its minimum-norm input
// tracks exactly.
TEST(Ilc, MoreInputsThanOutputsConverges) {
  const int p = 6;
  const Repetition wide = [](const Eigen::MatrixXd& u) {
    Eigen::MatrixXd y(u.rows(), 1);
    double x = 0.0;
    for (Eigen::Index k = 0; k < u.rows(); ++k) {
      x = 0.5 * x + u(k, 0) + 0.3 * u(k, 1);
      y(k, 0) = x;
    }
    return y;
  };
  const Eigen::MatrixXd yd = Eigen::VectorXd::LinSpaced(p, 0.2, 1.0);
  const auto r = RunIlc(wide, yd, Eigen::MatrixXd::Zero(p, 2),
                        IdentityModel(p, 1, 2, 0.05), IlcOptions{});
  EXPECT_FALSE(r.failed);
  EXPECT_FALSE(r.diverged);
  ASSERT_GE(r.converged_at, 0) << r.message;
  EXPECT_LE(r.converged_at, 2 * p + 1);
  EXPECT_LE((wide(r.u) - yd).squaredNorm(), 1e-20 * r.sse[0]);
}

TEST(Ilc, IdentityModelIsTimeStructured) {
  EXPECT_TRUE(IdentityModel(4, 1, 1, 0.05)
                  .isApprox(0.05 * Eigen::MatrixXd::Identity(4, 4)));
  const Eigen::MatrixXd P = IdentityModel(3, 1, 2, 2.0);  // q = 1, m = 2
  ASSERT_EQ(P.rows(), 3);
  ASSERT_EQ(P.cols(), 6);
  for (int t = 0; t < 3; ++t) {
    for (int c = 0; c < 6; ++c)
      EXPECT_EQ(P(t, c), c == 2 * t ? 2.0 : 0.0) << t << ", " << c;
  }
}

// A run that ends tracking worse than it started says so: the model-inverse
// law with a crude identity model (in effect p-type with gain 100) on the
// nonlinear spring (SSE 15.5 -> 841 when measured); and on the linear one,
// where the state runs away at repetition 8, the failure and the growth both.
TEST(Ilc, ARunThatEndsWorseSaysSo) {
  IlcOptions inverse;
  inverse.method = "inverse";
  const auto r =
      Learn("nonlinear-msd", IdentityModel(kSteps, 1, 1, 0.01), inverse);
  ASSERT_GT(r.sse.back(), r.sse.front());
  EXPECT_FALSE(r.failed);
  EXPECT_TRUE(r.diverged);
  EXPECT_EQ(r.message.rfind("diverged: the last repetition's SSE is", 0), 0u)
      << r.message;
  const auto away =
      Learn("linear-msd", IdentityModel(kSteps, 1, 1, 0.01), inverse);
  EXPECT_TRUE(away.failed);
  EXPECT_TRUE(away.diverged);
  EXPECT_NE(away.message.find("failed"), std::string::npos) << away.message;
  // One that ends better is not flagged.
  const auto ok =
      Learn("linear-msd", LinearMsdModel(kSteps, kHorizon), inverse);
  EXPECT_FALSE(ok.diverged);
}

}  // namespace
}  // namespace adaptune::ilc
