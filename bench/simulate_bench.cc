// One closed-loop antenna experiment (24.5 s simulated, 2450 controller
// samples) per simulation path. Counters: rhs = CVODE right-hand-side
// evaluations per run, steps = integrator steps per run.
//   build/bench/simulate_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include "adaptive/closed_loop.h"

namespace {

using adaptune::adaptive::ClosedLoop;
using adaptune::adaptive::DefaultAntennaRegion;
using adaptune::plants::CvodeMethod;
using adaptune::plants::SimulationMethod;

void Run(benchmark::State& state,
         SimulationMethod method,
         const char* integrator) {
  auto region = DefaultAntennaRegion();
  region.simulation.integrator = integrator;
  ClosedLoop loop(region);
  long rhs = 0, steps = 0;
  for (auto _ : state) {
    auto r = loop.Run(region.parameters, false, method);
    benchmark::DoNotOptimize(r.metrics);
    if (!r.ok()) state.SkipWithError("the run did not finish");
    rhs = r.summary.rhs_evaluations;
    steps = r.summary.steps;
  }
  state.counters["rhs"] = static_cast<double>(rhs);
  state.counters["steps"] = static_cast<double>(steps);
}

void BM_ClosedLoopExactZoh(benchmark::State& state) {
  Run(state, SimulationMethod::kExactZoh, "bdf");
}
void BM_ClosedLoopCvodeBdf(benchmark::State& state) {
  Run(state, SimulationMethod::kCvode, "bdf");
}
void BM_ClosedLoopCvodeAdams(benchmark::State& state) {
  Run(state, SimulationMethod::kCvode, "adams");
}

BENCHMARK(BM_ClosedLoopExactZoh)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ClosedLoopCvodeBdf)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ClosedLoopCvodeAdams)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
