// Knowledge-base throughput and latency on a real file in the system temp
// folder.
//   build/bench/database_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
// Trials: one commit per trial (what a learning session does) against batches
// of 1000. Queries: on a database of 10,000 sessions with 5 trials each, in
// process and through the CLI. With $ADAPTUNE_BENCH_PG (a PostgreSQL address
// whose schemas bench_commit and bench_batch exist and are empty;
// bench/postgres_bench.sh makes them on a throwaway server) the two trial
// benchmarks run on PostgreSQL too.

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

#include "database/knowledge_base.h"

namespace {

using namespace adaptune::database;
namespace fs = std::filesystem;

std::string TempPath(const std::string& name) {
  return (fs::temp_directory_path() /
          ("adaptune_bench_" + std::to_string(getpid()) + "_" + name))
      .string();
}

void Remove(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(path + suffix);
}

RegionRecord BenchRegion() {
  RegionRecord r;
  r.name = "bench";
  r.plant = "antenna";
  r.disturbance = "none";
  r.reference_json = R"({"order":2,"omega":1.3,"zeta":1.0})";
  r.definition = "name = \"bench\"\n";
  return r;
}

TrialRecord BenchTrial(int64_t session, int64_t seq) {
  TrialRecord t;
  t.session_id = session;
  t.seq = seq;
  t.params = {{"sigma1", 0.5},
              {"sigma2", 6.0},
              {"L", 50.0 + static_cast<double>(seq)},
              {"Ltilde", 50.0}};
  t.metrics = {{"rms", 0.001}, {"me", 0.003}, {"st", 4.0}, {"pi", 0.51}};
  t.objective = 0.51;
  t.wall_seconds = 0.0004;
  t.detail_json = R"({"method":"exact","steps":2450})";
  return t;
}

// Each repetition journals into a session of its own (a server's schema is
// not emptied between them).
void TrialsOneCommitEach(benchmark::State& state, const std::string& path) {
  auto kb = KnowledgeBase::Open(path);
  const int64_t session =
      kb.BeginSession(kb.EnsureRegion(BenchRegion()), "bench", "{}");
  int64_t seq = 0;
  for (auto _ : state) kb.AddTrial(BenchTrial(session, ++seq));
  state.SetItemsProcessed(state.iterations());
}

void TrialsBatchedByThousand(benchmark::State& state, const std::string& path) {
  auto kb = KnowledgeBase::Open(path);
  const int64_t session =
      kb.BeginSession(kb.EnsureRegion(BenchRegion()), "bench", "{}");
  int64_t seq = 0;
  for (auto _ : state) {
    auto batch = kb.BeginBatch();
    for (int i = 0; i < 1000; ++i) kb.AddTrial(BenchTrial(session, ++seq));
    batch.Commit();
  }
  state.SetItemsProcessed(state.iterations() * 1000);
}

void BM_TrialsOneCommitEach(benchmark::State& state) {
  const std::string path = TempPath("commit_each.sqlite");
  Remove(path);
  TrialsOneCommitEach(state, path);
  Remove(path);
}

void BM_TrialsBatchedByThousand(benchmark::State& state) {
  const std::string path = TempPath("batched.sqlite");
  Remove(path);
  TrialsBatchedByThousand(state, path);
  Remove(path);
}

// A database of 10,000 finished sessions with 5 trials each and one frame,
// built once.
const std::string& LargeDatabase() {
  static const std::string path = [] {
    const std::string p = TempPath("large.sqlite");
    Remove(p);
    auto kb = KnowledgeBase::Open(p);
    const int64_t region = kb.EnsureRegion(BenchRegion());
    for (int block = 0; block < 10; ++block) {
      auto batch = kb.BeginBatch();
      for (int s = 0; s < 1000; ++s) {
        const int64_t session =
            kb.BeginSession(region, "hooke-jeeves", R"({"max_evals":5})");
        for (int t = 1; t <= 5; ++t) kb.AddTrial(BenchTrial(session, t));
        kb.EndSession(session, SessionStatus::kFinished, "bench");
      }
      batch.Commit();
    }
    FrameRecord f;
    f.region_id = region;
    f.learner = "hooke-jeeves";
    f.optimal_params = {{"L", 115.5}};
    f.sensitivity = {{"L", "rms", 0.1, -0.1, 5}};
    kb.AddFrame(f);
    std::atexit([] { Remove(TempPath("large.sqlite")); });
    return p;
  }();
  return path;
}

KnowledgeBase OpenLarge() {
  OpenOptions o;
  o.read_only = true;
  return KnowledgeBase::Open(LargeDatabase(), o);
}

void BM_QueryAllSessionsOf10k(benchmark::State& state) {
  auto kb = OpenLarge();
  for (auto _ : state) benchmark::DoNotOptimize(kb.ListSessions());
}

void BM_QueryTrialsOfOneSessionOf10k(benchmark::State& state) {
  auto kb = OpenLarge();
  std::mt19937 random(7);
  std::uniform_int_distribution<int64_t> pick(1, 10000);
  for (auto _ : state) benchmark::DoNotOptimize(kb.ListTrials(pick(random)));
}

void BM_QueryCurrentFrameOf10k(benchmark::State& state) {
  auto kb = OpenLarge();
  for (auto _ : state) benchmark::DoNotOptimize(kb.CurrentFrame("bench"));
}

void BM_OpenReadOnly(benchmark::State& state) {
  LargeDatabase();
  for (auto _ : state) benchmark::DoNotOptimize(OpenLarge().schema_version());
}

// The user's view: one `adaptune query` process, start to exit.
void RunCli(benchmark::State& state, const std::string& args) {
  const std::string command = std::string(ADAPTUNE_BINARY) + " query " + args +
                              " --db " + LargeDatabase() +
                              " --json > /dev/null";
  for (auto _ : state) {
    if (std::system(command.c_str()) != 0)
      state.SkipWithError("the query failed");
  }
}
void BM_CliQueryTrialsOf10k(benchmark::State& state) {
  RunCli(state, "trials 5000");
}
void BM_CliQuerySessionsOf10k(benchmark::State& state) {
  RunCli(state, "sessions");
}

BENCHMARK(BM_TrialsOneCommitEach)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_TrialsBatchedByThousand)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_QueryAllSessionsOf10k)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_QueryTrialsOfOneSessionOf10k)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_QueryCurrentFrameOf10k)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_OpenReadOnly)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CliQueryTrialsOf10k)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CliQuerySessionsOf10k)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  if (const char* pg = std::getenv("ADAPTUNE_BENCH_PG"); pg && *pg) {
    const std::string server = pg;
    benchmark::RegisterBenchmark(
        "BM_TrialsOneCommitEachPostgres",
        [server](benchmark::State& s) {
          TrialsOneCommitEach(s,
                              server + "?options=-csearch_path%3Dbench_commit");
        })
        ->Unit(benchmark::kMicrosecond)
        ->UseRealTime();
    benchmark::RegisterBenchmark(
        "BM_TrialsBatchedByThousandPostgres",
        [server](benchmark::State& s) {
          TrialsBatchedByThousand(
              s, server + "?options=-csearch_path%3Dbench_batch");
        })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
