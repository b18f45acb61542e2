// A writer killed with SIGKILL at random moments: the file stays sound, no
// committed trial is lost, the session reads as interrupted. The kill points
// come from a seeded generator (seed printed on failure).

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <random>
#include <string>

#include "database/knowledge_base.h"
#include "test_utilities/temp_dir.h"

namespace adaptune::database {
namespace {

struct Killed {
  int64_t session = 0;
  long last_reported = 0;  // the last trial the writer said it had committed
};

// Starts the writer, lets it report `trials` commits, kills it.
Killed RunAndKill(const std::string& db, long trials) {
  int out[2];
  EXPECT_EQ(pipe(out), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(out[1], STDOUT_FILENO);
    close(out[0]);
    close(out[1]);
    execl(JOURNAL_WRITER, JOURNAL_WRITER, db.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  close(out[1]);
  FILE* in = fdopen(out[0], "r");
  Killed k;
  char line[128];
  while (std::fgets(line, sizeof(line), in) != nullptr) {
    long long value = 0;
    if (std::sscanf(line, "session %lld", &value) == 1) k.session = value;
    if (std::sscanf(line, "trial %lld", &value) == 1)
      k.last_reported = static_cast<long>(value);
    if (k.last_reported >= trials) break;
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  // The writer may have run ahead of what was read: drain what it printed
  // before it died.
  while (std::fgets(line, sizeof(line), in) != nullptr) {
    long long value = 0;
    if (std::sscanf(line, "trial %lld", &value) == 1)
      k.last_reported = static_cast<long>(value);
  }
  std::fclose(in);
  EXPECT_TRUE(WIFSIGNALED(status));
  return k;
}

class JournalKill : public testing::TempDirTest {};

TEST_F(JournalKill,
       EveryCommittedTrialSurvivesASigkillAndTheSessionReadsInterrupted) {
  const unsigned seed = 20261212;
  std::mt19937 random(seed);
  std::uniform_int_distribution<long> when(1, 400);
  const std::string db = Path("kill.sqlite");
  for (int round = 0; round < 5; ++round) {
    SCOPED_TRACE("seed " + std::to_string(seed) + ", round " +
                 std::to_string(round));
    const Killed k = RunAndKill(db, when(random));
    ASSERT_GT(k.session, 0);
    OpenOptions ro;
    ro.read_only = true;
    auto reader = KnowledgeBase::Open(db, ro);
    EXPECT_EQ(reader.IntegrityCheck(), "ok");
    const auto session = reader.GetSession(k.session);
    ASSERT_TRUE(session.has_value());
    EXPECT_EQ(session->status, SessionStatus::kInterrupted);
    const auto trials = reader.ListTrials(k.session);
    // Every reported trial is there (one more may have committed before its
    // line was printed).
    ASSERT_GE(static_cast<long>(trials.size()), k.last_reported);
    ASSERT_LE(static_cast<long>(trials.size()), k.last_reported + 1);
    for (size_t i = 0; i < trials.size(); ++i) {
      ASSERT_EQ(trials[i].seq, static_cast<int64_t>(i + 1));
      EXPECT_DOUBLE_EQ(*trials[i].objective, 1.0 / static_cast<double>(i + 1));
    }
  }
  // A writer that opens the file afterwards records the interruptions for good.
  auto writer = KnowledgeBase::Open(db);
  for (const auto& s : writer.ListSessions()) {
    EXPECT_EQ(s.status, SessionStatus::kInterrupted);
    EXPECT_FALSE(s.finished.empty());
  }
}

}  // namespace
}  // namespace adaptune::database
