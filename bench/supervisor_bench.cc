// The online supervisor's cost.
//   build/bench/supervisor_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
// - one supervisor cycle: assert a window's facts, run the rules (the
//   hand-written ones and the four frames' generated ones, each firing and the
//   facts it matched recorded for the explanation trace), collect the changes.
//   Counters p50_us and p99_us are the median and 99th percentile of single
//   cycles; /0 keeps the whole trace, /1 drops each window's as a live loop;
// - the whole built-in scenario (288 s simulated, supervised and fixed runs);
// - filling the knowledge base for it (`learn --scenario builtin`).

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "engine/learn_session.h"
#include "engine/supervisor.h"
#include "tests/test_utilities/supervisor_windows.h"

namespace {

using namespace adaptune;

std::string TempDb() {
  return (std::filesystem::temp_directory_path() /
          ("adaptune_supervisor_bench_" + std::to_string(::getpid()) +
           ".sqlite"))
      .string();
}

void Remove(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm"})
    std::filesystem::remove(path + suffix);
}

void Learn(database::KnowledgeBase* kb, const adaptive::Scenario& s) {
  for (const auto& region : engine::ScenarioLearningRegions(s)) {
    engine::RunLearningSession(kb, engine::ScenarioProblem(s, region),
                               engine::RegionExperimenter(region), {});
  }
}

// The knowledge base of the built-in scenario, learned once.
const std::vector<engine::KnownRegion>& Known() {
  static const auto known = [] {
    const std::string path = TempDb();
    Remove(path);
    auto kb = database::KnowledgeBase::Open(path);
    Learn(&kb, adaptive::BuiltinScenario());
    auto k = engine::LoadKnownRegions(kb, nullptr);
    Remove(path);
    return k;
  }();
  return known;
}

// Arg 0: the whole trace kept (every firing and the facts it matched, as an
// in-process scenario keeps them; rendered once at the end, its cost per
// cycle in render_us_per_cycle); arg 1: each window's firings read and
// dropped within the timed cycle, as a live loop does once it has journaled
// them (engine/live_supervision.h), the matched facts still copied.
void BM_SupervisorCycle(benchmark::State& state) {
  const bool live = state.range(0) == 1;
  const adaptive::Scenario s = adaptive::BuiltinScenario();
  const adaptive::Region nominal = adaptive::ScenarioRegion(s, 0);
  engine::Supervisor supervisor(Known(), s.parameters,
                                s.base.performance.weights);
  supervisor.Start(&nominal);
  std::vector<double> micros;
  int k = 0;
  size_t firings = 0;
  for (auto _ : state) {
    // The supervisor tests' window stream: every other window intolerable.
    const adaptive::WindowReport w = adaptune::testing::AlternatingWindow(k++);
    const auto t0 = std::chrono::steady_clock::now();
    auto changes = supervisor.Cycle(w, &nominal);
    if (live) {  // the window's firings read, as a live loop journals them
      firings += supervisor.firings().size();
      supervisor.ForgetFirings();
    }
    micros.push_back(std::chrono::duration<double, std::micro>(
                         std::chrono::steady_clock::now() - t0)
                         .count());
    benchmark::DoNotOptimize(changes);
  }
  if (!live) {
    // The whole trace rendered once at the end, as `supervise --json` does:
    // its cost per cycle.
    const auto t0 = std::chrono::steady_clock::now();
    firings = supervisor.trace().size();
    state.counters["render_us_per_cycle"] =
        std::chrono::duration<double, std::micro>(
            std::chrono::steady_clock::now() - t0)
            .count() /
        k;
  }
  std::sort(micros.begin(), micros.end());
  state.counters["p50_us"] = micros[micros.size() / 2];
  state.counters["p99_us"] = micros[micros.size() * 99 / 100];
  state.counters["firings_per_cycle"] = static_cast<double>(firings) / k;
}
BENCHMARK(BM_SupervisorCycle)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMicrosecond)
    ->Iterations(2000);

void BM_BuiltinScenarioSupervisedAndFixed(benchmark::State& state) {
  const adaptive::Scenario s = adaptive::BuiltinScenario();
  const auto& known = Known();
  engine::SupervisedScenario r;
  for (auto _ : state) r = engine::RunSupervisedScenario(s, known, {});
  state.counters["supervisor_s"] = r.supervisor_seconds;
  state.counters["simulation_s"] = r.simulation_seconds;
}
BENCHMARK(BM_BuiltinScenarioSupervisedAndFixed)->Unit(benchmark::kMillisecond);

void BM_LearnBuiltinScenario(benchmark::State& state) {
  const adaptive::Scenario s = adaptive::BuiltinScenario();
  const std::string path = TempDb();
  for (auto _ : state) {
    state.PauseTiming();
    Remove(path);
    auto kb = database::KnowledgeBase::Open(path);
    state.ResumeTiming();
    Learn(&kb, s);
  }
  Remove(path);
}
BENCHMARK(BM_LearnBuiltinScenario)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
