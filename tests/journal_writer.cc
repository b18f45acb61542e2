// Test helper for the kill drill: journals trials into a session as fast as it
// can, printing "trial SEQ" after each commit, until it is killed (or writes
// `limit` trials).
//   journal_writer DB_PATH [limit]

#include <cstdio>
#include <cstdlib>
#include <string>

#include "database/knowledge_base.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: journal_writer DB_PATH [limit]\n");
    return 2;
  }
  const long limit = argc > 2 ? std::atol(argv[2]) : 1000000;
  try {
    using namespace adaptune::database;
    auto kb = KnowledgeBase::Open(argv[1]);
    RegionRecord r;
    r.name = "kill-drill";
    r.plant = "antenna";
    r.disturbance = "none";
    r.reference_json = "{}";
    r.definition = "name = \"kill-drill\"\n";
    const int64_t session =
        kb.BeginSession(kb.EnsureRegion(r), "journal-writer", "{}");
    std::printf("session %lld\n", static_cast<long long>(session));
    std::fflush(stdout);
    for (long seq = 1; seq <= limit; ++seq) {
      TrialRecord t;
      t.session_id = session;
      t.seq = seq;
      t.params = {{"sigma1", 0.5}, {"L", 50.0 + static_cast<double>(seq)}};
      t.metrics = {{"pi", 1.0 / static_cast<double>(seq)}};
      t.objective = 1.0 / static_cast<double>(seq);
      kb.AddTrial(t);
      std::printf("trial %ld\n", seq);
      std::fflush(stdout);
    }
    kb.EndSession(session, SessionStatus::kFinished, "wrote every trial");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "journal_writer: %s\n", e.what());
    return 1;
  }
  return 0;
}
