// The secant learner's update per repetition (no plant: the repetition is
// replaced by a fixed lifted model), for p = 10, 100, 1000 steps.
//   build/bench/ilc_bench --benchmark_repetitions=3
//   --benchmark_report_aggregates_only=true
// Each repetition solves v = -pinv(P^k) e^k by a complete orthogonal
// decomposition of P^k (the direct path, O((mp)^3)) and updates P^k by the
// rank-one secant correction (O((mp)^2)).

#include <benchmark/benchmark.h>

#include "ilc/ilc.h"

namespace {

using namespace adaptune::ilc;

void BM_SecantRepetition(benchmark::State& state) {
  const int p = static_cast<int>(state.range(0));
  // A lower-triangular Toeplitz model with decaying Markov parameters.
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(p, p);
  for (int i = 0; i < p; ++i)
    for (int j = 0; j <= i; ++j) P(i, j) = 0.05 * std::pow(0.97, i - j);
  const Eigen::MatrixXd yd = Eigen::MatrixXd::Constant(p, 1, 1.0);
  const Repetition linear = [&P](const Eigen::MatrixXd& u) {
    return Unlift(P * Lift(u), 1);
  };
  IlcOptions o;
  o.max_repetitions = 3;
  o.tolerance = 0.0;
  for (auto _ : state) {
    auto r = RunIlc(linear, yd, Eigen::MatrixXd::Zero(p, 1),
                    0.05 * Eigen::MatrixXd::Identity(p, p), o);
    benchmark::DoNotOptimize(r);
  }
  state.counters["s_per_repetition"] = benchmark::Counter(
      3.0 * state.iterations(),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_SecantRepetition)
    ->Arg(10)
    ->Arg(100)
    ->Arg(1000)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
