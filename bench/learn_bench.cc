// The whole built-in learning session (Hooke-Jeeves rules in CLIPS, antenna
// experiments on the exact path), with and without journaling into a database
// file.
//   build/bench/learn_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
// Counters: evaluations, and the seconds per session spent in CLIPS and in
// experiments.

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "adaptive/region.h"
#include "database/knowledge_base.h"
#include "engine/clips.h"
#include "engine/hooke_jeeves.h"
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

// S of the built-in region as the rules' coordinates.
std::vector<engine::ParameterSpec> Specs(const adaptive::Region& region) {
  std::vector<engine::ParameterSpec> specs;
  for (const auto& name : adaptive::ControllerParameters::MracNames()) {
    specs.push_back(
        {name, region.parameters.Get(name), region.parameters.Limits(name)});
  }
  return specs;
}

// Arg 0: each session makes its environment and loads the rules (a
// process's first session); arg 1: each takes the one the session before it
// left (engine/hooke_jeeves.h, ForgetLoadedRules).
void BM_LearnBuiltInRegionRulesOnly(benchmark::State& state) {
  const bool kept = state.range(0) != 0;
  const auto region = adaptive::DefaultAntennaRegion();
  const auto experimenter = engine::RegionExperimenter(region);
  const auto specs = Specs(region);
  engine::HookeJeevesSummary s;
  for (auto _ : state) {
    if (!kept) engine::ForgetLoadedRules();
    s = engine::RunHookeJeeves(specs, engine::HookeJeevesOptions{},
                               experimenter);
  }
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

// The rules' load with the crash-safe check every session (arg 0: the
// verdicts forgotten before each, none on disk: the cost before issue 19) or
// with the verdict kept (arg 1: what every session after a process's first,
// and every process after the first, pays). Wall time per session, load
// included; the counters as above.
void BM_LearnRuleLoadChecked(benchmark::State& state) {
  const bool keep = state.range(0) != 0;
  setenv("ADAPTUNE_CACHE_DIR", "off", 1);
  const auto region = adaptive::DefaultAntennaRegion();
  const auto experimenter = engine::RegionExperimenter(region);
  const auto specs = Specs(region);
  engine::HookeJeevesSummary s;
  const long checks = engine::ClipsEnvironment::parser_checks();
  for (auto _ : state) {
    engine::ForgetLoadedRules();  // the rules loaded every session
    if (!keep) engine::ClipsEnvironment::ForgetVerdicts();
    s = engine::RunHookeJeeves(specs, engine::HookeJeevesOptions{},
                               experimenter);
  }
  Report(state, s);
  state.counters["checks_per_session"] =
      static_cast<double>(engine::ClipsEnvironment::parser_checks() - checks) /
      static_cast<double>(state.iterations());
  unsetenv("ADAPTUNE_CACHE_DIR");
}

// What every session pays before its first rule fires and after its last:
// a CLIPS environment made (with adaptune's helpers), the rules loaded (the
// crash-safe check's verdict kept, as after a process's first session), reset,
// and destroyed (arg 1; arg 0: the environment made and destroyed alone). The
// floor under a session's time in CLIPS.
void BM_SessionRulesFixedCost(benchmark::State& state) {
  const std::string rules = engine::DefaultRulesFile();
  const bool load = state.range(0) != 0;
  for (auto _ : state) {
    engine::ClipsEnvironment env;
    if (load) {
      env.LoadFile(rules);
      env.Reset();
    }
  }
}

BENCHMARK(BM_LearnBuiltInRegionRulesOnly)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SessionRulesFixedCost)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LearnRuleLoadChecked)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LearnBuiltInRegionJournaled)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
