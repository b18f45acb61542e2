// The whole built-in learning session (Hooke-Jeeves rules in CLIPS, antenna
// experiments on the exact path), with and without journaling into a database
// file, and with its answers replayed (CLIPS's caches kept warm); the model
// strategy's session; and the floor under any rulebase that speaks the
// session's protocol.
//   build/bench/learn_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
// Counters: evaluations, the seconds per session spent in CLIPS and in
// experiments, CLIPS's share of the two and its time per experiment.

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>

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
  state.counters["clips_us_per_experiment"] =
      1e6 * s.rules_seconds / std::max(1, s.evaluations + s.cached);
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

// The built-in session with its answers replayed: the session is run once with
// the antenna's experiments, then again with each answer looked up from the
// first run (the same requests in the same order, the same decisions), so no
// simulation runs between two firings and CLIPS's memory stays in the caches.
// Its time in CLIPS is the rules' own work, cache misses aside; against
// BM_LearnBuiltInRegionRulesOnly/1 it shows what the experiments' eviction of
// CLIPS's memory adds.
void BM_LearnBuiltInRegionReplayed(benchmark::State& state) {
  const auto region = adaptive::DefaultAntennaRegion();
  const auto experimenter = engine::RegionExperimenter(region);
  const auto specs = Specs(region);
  std::map<std::vector<double>, engine::ExperimentOutcome> answers;
  const engine::Experimenter record = [&](const engine::Experiment& e) {
    return answers[e.values] = experimenter(e);
  };
  engine::RunHookeJeeves(specs, engine::HookeJeevesOptions{}, record);
  const engine::Experimenter replay = [&](const engine::Experiment& e) {
    return answers.at(e.values);
  };
  engine::HookeJeevesSummary s;
  for (auto _ : state)
    s = engine::RunHookeJeeves(specs, engine::HookeJeevesOptions{}, replay);
  Report(state, s);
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

// The model strategy (kb/model_search.clp) on the built-in region, its
// environment kept: arg 0 with the default settings (120 experiments), arg 1
// as BENCHMARKS.md's antenna table runs it, four restarts and tight
// tolerances (621 experiments), where the model's data grows the longest.
void BM_LearnModelStrategy(benchmark::State& state) {
  const auto region = adaptive::DefaultAntennaRegion();
  const auto experimenter = engine::RegionExperimenter(region);
  const auto specs = Specs(region);
  engine::HookeJeevesOptions options;
  options.strategy = "model";
  if (state.range(0) != 0) {
    options.restarts = 4;
    options.pi_tolerance = 1e-14;
    options.step_tolerance = 1e-10;
    options.max_evaluations = 1000;
  }
  engine::HookeJeevesSummary s;
  for (auto _ : state) s = engine::RunHookeJeeves(specs, options, experimenter);
  Report(state, s);
}

// The floor under any rulebase that speaks the session's protocol: one rule
// that answers each (result) by asserting the next (request), 387 of them
// (the built-in session's count, each a new point near S0), through the
// session's request loop. Arg 0: an experiment that costs nothing (CLIPS's
// memory stays in the caches); arg 1: the built-in region's antenna
// experiment between two firings, as in a session. Its time in CLIPS per
// experiment is what a session's rules cannot go below with one firing and one
// assertion per experiment; against the experiments' time it is the smallest
// CLIPS share the protocol allows.
void BM_RequestLoopFloor(benchmark::State& state) {
  engine::ClipsEnvironment env;
  env.LoadString(
      R"((deftemplate request (slot id) (multislot values) (slot purpose))
(deftemplate result (slot id) (slot status) (slot pi) (slot rms) (slot me) (slot st)
  (slot cached))
(deftemplate search-done (slot best) (slot outcome) (slot reason))
(deftemplate bounds (multislot lower) (multislot upper) (multislot scale))
(defrule ask-the-first (not (request)) =>
  (assert (request (id 1) (values 0.5 6.0 50.0 50.0) (purpose initial))))
(defrule ask-the-next (result (id ?id&:(< ?id 387))) =>
  (assert (request (id (+ ?id 1)) (values (+ 0.5 (* ?id 0.001)) 6.0 50.0 50.0)
                   (purpose coordinate))))
(defrule stop (result (id 387)) =>
  (assert (search-done (best 1) (outcome converged) (reason "floor")))))",
      "floor.clp");
  engine::ExperimentOutcome outcome;
  outcome.ok = true;
  outcome.status = "ok";
  outcome.pi = 3.0;
  outcome.rms = 0.01;
  outcome.me = 0.1;
  outcome.st = 2.0;
  const engine::Experimenter free = [&](const engine::Experiment&) {
    return outcome;
  };
  const engine::Experimenter answer =
      state.range(0) == 0
          ? free
          : engine::RegionExperimenter(adaptive::DefaultAntennaRegion());
  engine::HookeJeevesSummary s;
  for (auto _ : state) {
    env.Reset();
    s = engine::HookeJeevesSummary{};
    engine::RunRequestLoop(&env, answer, {1000, 1000}, &s.rules_seconds,
                           &s.experiment_seconds, &s.history);
    s.evaluations = static_cast<int>(s.history.size());
  }
  Report(state, s);
}

BENCHMARK(BM_LearnBuiltInRegionRulesOnly)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LearnBuiltInRegionReplayed)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LearnModelStrategy)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RequestLoopFloor)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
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
