// The secant learner's update per repetition (no plant: the repetition is
// replaced by a fixed lifted model), for p = 10, 100, 1000 steps.
//   build/bench/ilc_bench --benchmark_repetitions=3
//   --benchmark_report_aggregates_only=true
// Rank-one path: P^-1 kept by Sherman-Morrison updates, O((mp)^2) per
// repetition, after one O((mp)^3) factorisation of P^0 (counted here: 3
// repetitions per run). Direct path: a complete orthogonal decomposition of P^k
// every repetition, O((mp)^3).

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>

#include "ilc/ilc.h"

namespace {

using namespace adaptune::ilc;

void Repetitions(benchmark::State& state,
                 const std::string& update,
                 double condition_limit = 1e4,
                 bool full = false) {
  const int p = static_cast<int>(state.range(0));
  // A lower-triangular Toeplitz model with decaying Markov parameters stands
  // in for the plant (its cost, one matrix-vector product, is in both runs).
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(p, p);
  for (int i = 0; i < p; ++i)
    for (int j = 0; j <= i; ++j) P(i, j) = 0.05 * std::pow(0.97, i - j);
  const Eigen::MatrixXd yd = Eigen::MatrixXd::Constant(p, 1, 1.0);
  const Repetition linear = [&P](const Eigen::MatrixXd& u) {
    return Unlift(P * Lift(u), 1);
  };
  auto run = [&](int repetitions) {
    IlcOptions o;
    o.max_repetitions = repetitions;
    o.tolerance = 0.0;
    o.update = update;
    o.condition_limit = condition_limit;
    const auto t0 = std::chrono::steady_clock::now();
    auto r = RunIlc(linear, yd, Eigen::MatrixXd::Zero(p, 1),
                    0.05 * Eigen::MatrixXd::Identity(p, p), o);
    benchmark::DoNotOptimize(r);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
        .count();
  };
  // The marginal cost of a repetition: (12 repetitions - 2 repetitions) / 10,
  // so the one-off factorisation of P^0 cancels; with `full`, of repetitions
  // after the window of mp - 1 steps has filled: (p + 30 - (p + 10)) / 20.
  const int first = full ? p + 10 : 2, last = full ? p + 30 : 12;
  double marginal = 0.0;
  for (auto _ : state) {
    const double a = run(first), b = run(last);
    marginal = (b - a) / (last - first);
    state.SetIterationTime(marginal);
  }
  state.counters["s_per_repetition"] = marginal;
}

void BM_SecantRankOne(benchmark::State& state) {
  Repetitions(state, "rank-one");
}
void BM_SecantDirect(benchmark::State& state) { Repetitions(state, "direct"); }
// Repetitions once the window is full, each dropping its oldest step (issue 19:
// a downdate, O(mp x window), where the basis used to be rebuilt,
// O(mp x window^2)).
void BM_SecantRankOneFullWindow(benchmark::State& state) {
  Repetitions(state, "rank-one", 1e4, true);
}
// (A fixed count: the marginal time of a converged run is too small, and too
// noisy, for the library to reach a minimum time with it.)
BENCHMARK(BM_SecantRankOneFullWindow)
    ->Arg(100)
    ->Arg(300)
    ->Iterations(5)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
// The window's conditioning test off: what the test's R^-1 costs.
void BM_SecantRankOneNoConditioningTest(benchmark::State& state) {
  Repetitions(state, "rank-one", 0.0);
}
BENCHMARK(BM_SecantRankOne)
    ->Arg(10)
    ->Arg(100)
    ->Arg(1000)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SecantRankOneNoConditioningTest)
    ->Arg(10)
    ->Arg(100)
    ->Arg(1000)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SecantDirect)
    ->Arg(10)
    ->Arg(100)
    ->Arg(1000)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
