// The whole built-in learning session (Hooke-Jeeves rules in CLIPS, antenna
// experiments on the exact path), with and without journaling into a database
// file.
//   build/bench/learn_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
// Counters: evaluations, and the seconds per session spent in CLIPS and in
// experiments.

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include "adaptive/region.h"
#include "database/knowledge_base.h"
#include "engine/learn_session.h"

namespace {

using namespace adaptune;

void Report(benchmark::State& state, const engine::HookeJeevesSummary& s) {
  state.counters["evaluations"] = s.evaluations;
  state.counters["clips_s"] = s.rules_seconds;
  state.counters["experiments_s"] = s.experiment_seconds;
  state.counters["clips_share_%"] =
      100.0 * s.rules_seconds / (s.rules_seconds + s.experiment_seconds);
}

void BM_LearnBuiltInRegionRulesOnly(benchmark::State& state) {
  const auto region = adaptive::DefaultAntennaRegion();
  const auto experimenter = engine::RegionExperimenter(region);
  std::vector<engine::ParameterSpec> specs;
  for (const auto& name : adaptive::ControllerParameters::MracNames()) {
    specs.push_back(
        {name, region.parameters.Get(name), region.parameters.Limits(name)});
  }
  engine::HookeJeevesSummary s;
  for (auto _ : state)
    s = engine::RunHookeJeeves(specs, engine::HookeJeevesOptions{},
                               experimenter);
  Report(state, s);
}

void BM_LearnBuiltInRegionJournaled(benchmark::State& state) {
  const auto region = adaptive::DefaultAntennaRegion();
  const std::string path =
      (std::filesystem::temp_directory_path() /
       ("adaptune_learn_bench_" + std::to_string(getpid()) + ".sqlite"))
          .string();
  engine::LearnResult r;
  for (auto _ : state) {
    state.PauseTiming();
    for (const char* suffix : {"", "-wal", "-shm"})
      std::filesystem::remove(path + suffix);
    auto kb = database::KnowledgeBase::Open(path);
    state.ResumeTiming();
    r = engine::RunLearningSession(&kb, region,
                                   engine::RegionExperimenter(region),
                                   engine::LearnOptions{});
  }
  for (const char* suffix : {"", "-wal", "-shm"})
    std::filesystem::remove(path + suffix);
  Report(state, r.summary);
}

BENCHMARK(BM_LearnBuiltInRegionRulesOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LearnBuiltInRegionJournaled)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
