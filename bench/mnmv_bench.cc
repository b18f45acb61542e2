// Uncertainty bounds per second (Lim's closed form), n_y = 2, blocks 1x1 +
// 2x2 (n_xi = 3: one complex degree of freedom in phi), closed loop.
//   build/bench/mnmv_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
// Each benchmark iteration bounds 10^5 frequencies (the example's 30 points
// repeated), with phi = 0 and with phi optimised.

#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "uncertainty/dft.h"

#include "uncertainty/frequency_data.h"
#include "uncertainty/mnmv.h"

namespace {

using namespace adaptune::uncertainty;

void Bounds(benchmark::State& state, bool optimise) {
  const FrequencyData data = ExampleData(true, nullptr);
  MnmvOptions o;
  o.optimise_phi = optimise;
  const int n = 100000;
  double sum = 0.0;
  for (auto _ : state) {
    for (int i = 0; i < n; ++i) {
      const auto r =
          SolveMnmv(data.points[i % data.points.size()], data.blocks, o);
      sum += r.best().delta;
    }
  }
  benchmark::DoNotOptimize(sum);
  state.counters["bounds_per_s"] = benchmark::Counter(
      static_cast<double>(n) * state.iterations(), benchmark::Counter::kIsRate);
}

void BM_BoundsPhiZero(benchmark::State& state) { Bounds(state, false); }
void BM_BoundsPhiOptimised(benchmark::State& state) { Bounds(state, true); }
// The transform behind `mnmv --data` (uncertainty/dft.h), against the O(N^2)
// definition it replaced; N = 1000003 is prime (the chirp-z path).
void BM_Dft(benchmark::State& state) {
  std::vector<double> x(static_cast<size_t>(state.range(0)));
  for (size_t i = 0; i < x.size(); ++i) x[i] = std::sin(0.001 * i * i);
  for (auto _ : state) benchmark::DoNotOptimize(Dft(x));
}
BENCHMARK(BM_Dft)
    ->Arg(1000)
    ->Arg(100000)
    ->Arg(1000000)
    ->Arg(1000003)
    ->Unit(benchmark::kMillisecond);
void BM_NaiveDft(benchmark::State& state) {
  std::vector<double> x(static_cast<size_t>(state.range(0)));
  for (size_t i = 0; i < x.size(); ++i) x[i] = std::sin(0.001 * i * i);
  for (auto _ : state) benchmark::DoNotOptimize(NaiveDft(x));
}
BENCHMARK(BM_NaiveDft)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond);

BENCHMARK(BM_BoundsPhiZero)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_BoundsPhiOptimised)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
