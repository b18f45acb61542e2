// The knowledge base on a real PostgreSQL server (tests/pg_server.sh starts a
// throwaway one; ctest fixture "postgres"): the same records as SQLite from
// the same calls, what it refuses, sessions whose process dies or whose
// connection is lost, writers on two processes, and campaigns learned by
// workers that share it, one of them killed. Each test has its own schema.
// Without PostgreSQL installed every test here skips and says so.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>

#include "database/knowledge_base.h"
#include "test_utilities/cli_fixture.h"

namespace adaptune::database {
namespace {

using ::testing::HasSubstr;
using Json = nlohmann::json;

// The server's address from the fixture's file; empty without one.
std::string ServerAddress() {
  const char* file = std::getenv("ADAPTUNE_TEST_PG_FILE");
  if (file == nullptr) return "";
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  return line;
}

class Postgres : public test::Cli {
 protected:
  void SetUp() override {
    Cli::SetUp();
    server_ = ServerAddress();
    if (server_.empty())
      GTEST_SKIP() << "no PostgreSQL server for this test (tests/pg_server.sh "
                      "found no PostgreSQL installed: Debian package "
                      "postgresql)";
    schema_ = "t_" + std::to_string(getpid());
    Admin("DROP SCHEMA IF EXISTS " + schema_ + " CASCADE; CREATE SCHEMA " +
          schema_);
  }
  void TearDown() override {
    if (!schema_.empty())
      Admin("DROP SCHEMA IF EXISTS " + schema_ + " CASCADE");
    Cli::TearDown();
  }
  // The knowledge base's address: the test's schema on the server.
  std::string Url(const std::string& extra = "") const {
    return server_ + "?options=-csearch_path%3D" + schema_ + extra;
  }
  // Runs SQL on the server outside adaptune; returns the first value.
  std::string Admin(const std::string& sql) {
    PGconn* c = PQconnectdb(server_.c_str());
    EXPECT_EQ(PQstatus(c), CONNECTION_OK) << PQerrorMessage(c);
    PGresult* r = PQexec(c, ("SET client_min_messages = warning; SET "
                             "search_path = " +
                             schema_ + "; " + sql)
                                .c_str());
    const auto status = PQresultStatus(r);
    EXPECT_TRUE(status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK)
        << sql << ": " << PQresultErrorMessage(r);
    std::string value;
    if (status == PGRES_TUPLES_OK && PQntuples(r) > 0)
      value = PQgetvalue(r, 0, 0);
    PQclear(r);
    PQfinish(c);
    return value;
  }
  std::string server_, schema_;
};

// True once `done` holds, asked every 20 ms for up to 10 s: what the server
// does when a connection ends (releasing its locks) happens as that
// connection's process exits, a moment after the client has gone.
template <class Condition>
bool Eventually(Condition done) {
  for (int i = 0; i < 500; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

RegionRecord Region(const std::string& name) {
  RegionRecord r;
  r.name = name;
  r.plant = "antenna";
  r.disturbance = "none";
  r.reference_json = R"({"order":2,"omega":1.3,"zeta":1.0})";
  r.description = "a test region";
  r.definition = "name = \"" + name + "\"\n[reference]\nomega = 1.3\n";
  return r;
}

// The same calls on any knowledge base; what they leave, without the clock's
// fields (times) and the file's name.
Json Script(KnowledgeBase& kb) {
  const int64_t region = kb.EnsureRegion(Region("r1"));
  EXPECT_EQ(kb.EnsureRegion(Region("r1")), region);
  const int64_t s1 = kb.BeginSession(region, "hooke-jeeves", R"({"step":0.1})");
  // Numbers that a decimal round trip would change, a null metric, a failed
  // trial with no objective.
  const double hard[] = {0.1, 1.0 / 3.0, 1e-300, 123456789.12345678, -2.5e-17};
  for (int i = 0; i < 5; ++i) {
    TrialRecord t;
    t.session_id = s1;
    t.seq = i + 1;
    t.params = {{"sigma1", hard[i]}, {"L", 50.0 + i}};
    t.metrics = {{"rms", hard[4 - i]}, {"st", std::nullopt}};
    if (i != 2) t.objective = hard[i] * 7.0;
    t.status = i == 2 ? "diverged" : "ok";
    t.message = i == 2 ? "the run diverged" : "";
    t.wall_seconds = 0.001 * i;
    t.detail_json = i == 4 ? R"({"x":[1,2]})" : "";
    kb.AddTrial(t);
  }
  FrameRecord f;
  f.region_id = region;
  f.session_id = s1;
  f.learner = "hooke-jeeves";
  f.evaluations = 5;
  f.initial_params = {{"sigma1", 0.5}, {"L", 50.0}};
  f.initial_metrics = {{"pi", 1.82}, {"st", std::nullopt}};
  f.optimal_params = {{"sigma1", 1.0 / 7.0}, {"L", 115.5}};
  f.optimal_metrics = {{"pi", 0.3397307399712574}};
  f.sensitivity = {{"sigma1", "rms", 0.03, -0.03, 12},
                   {"L", "me", 0.26, 0.1, 3},
                   {"sigma1", "me", 0.04, 0.0, 1}};
  f.rules = "(defrule x =>)";
  kb.FinishSession(s1, f, "converged");
  const int64_t s2 = kb.BeginSession(region, "secant-ilc", "{}");
  kb.EndSession(s2, SessionStatus::kInterrupted, "stopped");
  kb.ResumeSession(s2);
  kb.EndSession(s2, SessionStatus::kFailed, "gave up");
  // An import of its own export adds nothing; of another region, a frame.
  const std::string exported = kb.ExportJson();
  const auto again = kb.ImportJson(exported, "self");
  EXPECT_EQ(again.frames_present, 1);
  EXPECT_EQ(again.frames_added, 0);
  Json other = Json::parse(exported);
  other["regions"][0]["name"] = "r2";
  other["regions"][0]["definition"] = "name = \"r2\"\n";
  other["frames"][0]["region"] = "r2";
  EXPECT_EQ(kb.ImportJson(other.dump(), "other").frames_added, 1);

  Json out;
  out["export"] = Json::parse(kb.ExportJson());
  out["export"].erase("exported");
  out["export"].erase("source");
  for (auto& r : out["export"]["regions"]) r.erase("created");
  for (auto& fr : out["export"]["frames"]) {
    fr.erase("created");
    fr.erase("origin");
  }
  for (const auto& s : kb.ListSessions()) {
    Json j{{"id", s.id},
           {"region", s.region},
           {"learner", s.learner},
           {"options", s.options_json},
           {"status", ToString(s.status)},
           {"message", s.message},
           {"trials", s.trials}};
    for (const auto& t : kb.ListTrials(s.id)) {
      Json params, metrics;
      for (const auto& [k, v] : t.params) params[k] = v;
      for (const auto& [k, v] : t.metrics) metrics[k] = v ? Json(*v) : Json();
      j["journal"].push_back(
          {{"seq", t.seq},
           {"params", params},
           {"metrics", metrics},
           {"objective", t.objective ? Json(*t.objective) : Json()},
           {"status", t.status},
           {"message", t.message},
           {"wall", t.wall_seconds},
           {"detail", t.detail_json}});
    }
    out["sessions"].push_back(j);
  }
  const auto current = kb.CurrentFrame("r1");
  EXPECT_TRUE(current.has_value());
  if (current) out["current"] = current->id;
  return out;
}

TEST_F(Postgres, TheSameCallsLeaveTheSameRecordsAsSqlite) {
  auto sqlite = KnowledgeBase::Open((dir_ / "kb.sqlite").string());
  auto pg = KnowledgeBase::Open(Url());
  EXPECT_EQ(pg.schema_version(), KnowledgeBase::kSchemaVersion);
  EXPECT_EQ(pg.IntegrityCheck(), "ok");
  const Json a = Script(sqlite), b = Script(pg);
  EXPECT_EQ(a, b) << a.dump(1) << "\n---\n" << b.dump(1);
  // Doubles come back bit for bit, not as a decimal rounding of them.
  const auto trials = pg.ListTrials(1);
  ASSERT_EQ(trials.size(), 5u);
  EXPECT_EQ(trials[1].params[0].second, 1.0 / 3.0);
  EXPECT_EQ(trials[2].params[0].second, 1e-300);
  EXPECT_FALSE(trials[2].objective.has_value());
  // The address in messages: the server and database, never a password.
  EXPECT_THAT(pg.path(), HasSubstr("postgresql://"));
  EXPECT_THAT(pg.path(), HasSubstr("/adaptune_test"));
}

TEST_F(Postgres, ASchemaWithOtherTablesIsRefusedAndLeftUntouched) {
  Admin(
      "CREATE TABLE inventory (item TEXT); INSERT INTO inventory VALUES "
      "('bolt')");
  try {
    KnowledgeBase::Open(Url());
    FAIL() << "opened a schema that is not a knowledge base";
  } catch (const DatabaseError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_THAT(e.what(), HasSubstr("not an adaptune knowledge base"));
  }
  EXPECT_EQ(Admin("SELECT item FROM inventory"), "bolt");
  EXPECT_EQ(Admin("SELECT count(*) FROM information_schema.tables WHERE "
                  "table_schema = '" +
                  schema_ + "'"),
            "1");
}

TEST_F(Postgres, ReadOnlyNeitherCreatesNorWrites) {
  OpenOptions read;
  read.read_only = true;
  try {
    KnowledgeBase::Open(Url(), read);
    FAIL() << "a read-only open of an empty schema succeeded";
  } catch (const DatabaseError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_THAT(e.what(), HasSubstr("no adaptune knowledge base here yet"));
  }
  EXPECT_EQ(Admin("SELECT count(*) FROM information_schema.tables WHERE "
                  "table_schema = '" +
                  schema_ + "'"),
            "0");
  {
    auto kb = KnowledgeBase::Open(Url());
    kb.EnsureRegion(Region("r"));
  }
  auto ro = KnowledgeBase::Open(Url(), read);
  ASSERT_TRUE(ro.FindRegion("r").has_value());
  try {
    ro.EnsureRegion(Region("s"));
    FAIL() << "a read-only knowledge base wrote";
  } catch (const DatabaseError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
  }
  EXPECT_EQ(Admin("SELECT count(*) FROM regions"), "1");
}

TEST_F(Postgres, ABadAddressIsBadInputAndAnUnreachableServerAFailure) {
  try {
    KnowledgeBase::Open("postgresql://u@127.0.0.1:notaport/db");
    FAIL();
  } catch (const DatabaseError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kBadInput);
    EXPECT_THAT(e.what(), HasSubstr("not a valid PostgreSQL connection"));
  }
  try {
    KnowledgeBase::Open("postgresql://u@127.0.0.1:1/db?connect_timeout=2");
    FAIL();
  } catch (const DatabaseError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kFailure);
    EXPECT_THAT(e.what(), HasSubstr("cannot connect to the PostgreSQL server"));
  }
  // The program: exit 2 for the address, 1 for the server, nothing written.
  const auto bad = Run("query sessions --db 'postgresql://u@h:x/db'");
  EXPECT_EQ(bad.status, 2) << bad.err;
  EXPECT_THAT(bad.err, HasSubstr("not a valid PostgreSQL connection string"));
  const auto gone =
      Run("learn --db 'postgresql://u@127.0.0.1:1/db?connect_timeout=2'");
  EXPECT_EQ(gone.status, 1) << gone.err;
  EXPECT_THAT(gone.err, HasSubstr("cannot connect"));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "adaptune.sqlite"));
}

// Blocks until the child writes a line to `fd`; returns it.
std::string ReadLine(int fd) {
  std::string line;
  char c;
  while (read(fd, &c, 1) == 1 && c != '\n') line += c;
  return line;
}

TEST_F(Postgres, AKilledWritersSessionIsInterruptedAndResumedFromItsJournal) {
  int pipe_fds[2];
  ASSERT_EQ(pipe(pipe_fds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto kb = KnowledgeBase::Open(Url());
    const int64_t s = kb.BeginSession(kb.EnsureRegion(Region("r")), "x", "{}");
    for (int i = 1; i <= 3; ++i) {
      TrialRecord t;
      t.session_id = s;
      t.seq = i;
      t.objective = i;
      kb.AddTrial(t);
    }
    const std::string line = std::to_string(s) + "\n";
    if (write(pipe_fds[1], line.data(), line.size()) < 0) _exit(3);
    pause();
    _exit(0);
  }
  close(pipe_fds[1]);
  const int64_t session = std::stoll(ReadLine(pipe_fds[0]));
  close(pipe_fds[0]);
  auto kb = KnowledgeBase::Open(Url());
  EXPECT_EQ(kb.GetSession(session)->status, SessionStatus::kRunning);
  try {
    kb.ResumeSession(session);
    FAIL() << "took over a session whose process lives";
  } catch (const DatabaseError& e) {
    EXPECT_THAT(e.what(), HasSubstr("still running"));
  }
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  // The server ends the dead connection's lease as it sees the socket close.
  EXPECT_TRUE(Eventually([&] {
    return kb.GetSession(session)->status == SessionStatus::kInterrupted;
  }));
  kb.ResumeSession(session);
  EXPECT_EQ(kb.GetSession(session)->status, SessionStatus::kRunning);
  EXPECT_EQ(kb.ListTrials(session).size(), 3u);
  // Now this process holds it: another connection cannot take it over.
  auto other = KnowledgeBase::Open(Url());
  EXPECT_EQ(other.GetSession(session)->status, SessionStatus::kRunning);
  EXPECT_THROW(other.ResumeSession(session), DatabaseError);
}

TEST_F(Postgres, ALostConnectionLeavesTheSessionResumable) {
  auto kb = KnowledgeBase::Open(Url("&application_name=lost_" + schema_));
  const int64_t s = kb.BeginSession(kb.EnsureRegion(Region("r")), "x", "{}");
  TrialRecord t;
  t.session_id = s;
  t.seq = 1;
  kb.AddTrial(t);
  Admin(
      "SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE "
      "application_name = 'lost_" +
      schema_ + "'");
  t.seq = 2;
  try {
    kb.AddTrial(t);
    FAIL() << "journaled on a terminated connection";
  } catch (const DatabaseError& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kFailure);
    EXPECT_THAT(e.what(), HasSubstr("connection"));
  }
  auto again = KnowledgeBase::Open(Url());
  // The lease ends as the terminated connection's process exits.
  EXPECT_TRUE(Eventually([&] {
    return again.GetSession(s)->status == SessionStatus::kInterrupted;
  }));
  again.ResumeSession(s);
  EXPECT_EQ(again.ListTrials(s).size(), 1u);
}

TEST_F(Postgres, WritersOnTwoProcessesTakeTurnsAndLoseNothing) {
  std::vector<pid_t> children;
  for (int w = 0; w < 2; ++w) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      try {
        auto kb = KnowledgeBase::Open(Url());
        // Both add the same new region: one inserts it, the other finds it.
        const int64_t s =
            kb.BeginSession(kb.EnsureRegion(Region("shared")), "x", "{}");
        for (int i = 1; i <= 200; ++i) {
          TrialRecord t;
          t.session_id = s;
          t.seq = i;
          t.objective = w * 1000 + i;
          kb.AddTrial(t);
        }
        kb.EndSession(s, SessionStatus::kFinished, "");
      } catch (const std::exception& e) {
        std::fprintf(stderr, "writer %d: %s\n", w, e.what());
        _exit(1);
      }
      _exit(0);
    }
    children.push_back(pid);
  }
  for (pid_t pid : children) {
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  auto kb = KnowledgeBase::Open(Url());
  EXPECT_EQ(kb.ListRegions().size(), 1u);
  const auto sessions = kb.ListSessions();
  ASSERT_EQ(sessions.size(), 2u);
  for (const auto& s : sessions) {
    EXPECT_EQ(s.trials, 200);
    EXPECT_EQ(s.status, SessionStatus::kFinished);
  }
}

TEST_F(Postgres, AClaimIsOneProcesssAtATimeAndEndsWithItsConnection) {
  auto a = std::make_optional(KnowledgeBase::Open(Url()));
  auto b = KnowledgeBase::Open(Url());
  EXPECT_TRUE(a->TryClaim("region-1"));
  EXPECT_FALSE(b.TryClaim("region-1"));
  EXPECT_TRUE(b.TryClaim("region-2"));
  a.reset();  // the connection ends
  // The server releases the claim as that connection's process exits, a
  // moment after the client has closed it.
  EXPECT_TRUE(Eventually([&] { return b.TryClaim("region-1"); }));
  b.ReleaseClaim("region-1");
  // SQLite's processes share work out on one machine instead.
  auto file = KnowledgeBase::Open((dir_ / "kb.sqlite").string());
  EXPECT_THROW(file.TryClaim("region-1"), DatabaseError);
}

// libpq is loaded when a PostgreSQL address is first opened: a program that
// works on SQLite files never loads it (or the TLS, Kerberos and LDAP
// libraries it brings, about 10 ms of every start), and one that opens a
// server does. (The dynamic loader says what it loads under LD_DEBUG.)
class LoadedLibraries : public test::Cli {};

TEST_F(LoadedLibraries, LibpqOnlyForAServer) {
  const test::Result file = Shell(
      "LD_DEBUG=libs \"$ADAPTUNE\" query sessions --db kb.sqlite 2>&1 "
      "| grep -c 'calling init: .*libpq' || true");
  EXPECT_EQ(file.out, "0\n") << file.err;
  const test::Result server = Shell(
      "LD_DEBUG=libs \"$ADAPTUNE\" query sessions --db "
      "'postgresql://u@127.0.0.1:1/db?connect_timeout=1' 2>&1 | grep -c "
      "'calling init: .*libpq' || true");
  EXPECT_EQ(server.out, "1\n") << server.err;
}

// ---- Through the program.

Json Parse(const test::Result& r) {
  EXPECT_FALSE(r.out.empty()) << r.err;
  return r.out.empty() ? Json() : Json::parse(r.out);
}

TEST_F(Postgres, LearnOnTheServerGivesTheFrameItGivesOnSqlite) {
  const Json file = Parse(Run("learn --db kb.sqlite --json"));
  const Json server = Parse(Run("learn --db '" + Url() + "' --json"));
  EXPECT_EQ(server["optimal"], file["optimal"]);
  EXPECT_EQ(server["evaluations"], file["evaluations"]);
  const Json sessions =
      Parse(Run("query sessions --db '" + Url() + "' --json"));
  ASSERT_EQ(sessions.size(), 1u);
  EXPECT_EQ(sessions[0]["status"], "finished");
  // export from the server, import into a file: the same frame.
  ASSERT_EQ(Run("query export --db '" + Url() + "' -o kb.json").status, 0);
  ASSERT_EQ(Run("query import kb.json --db copy.sqlite").status, 0);
  const Json a = Parse(Run("query frames --db copy.sqlite --json"));
  const Json b = Parse(Run("query frames --db '" + Url() + "' --json"));
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0]["optimal"], b[0]["optimal"]);
}

// The server ends a learning session's connection (an administrator, a
// restart, the network) when it has journaled 50 trials: `learn` exits 1 with
// the reason, the session is interrupted, and `learn --resume` ends it as an
// uninterrupted session ends, each trial journaled once.
TEST_F(Postgres, ALearningSessionWhoseConnectionIsLostIsResumable) {
  const Json whole = Parse(Run("learn --db whole.sqlite --json"));
  const test::Result r =
      Shell("db='" + Url("&application_name=cut_" + schema_) +
            "'\n"
            "\"$ADAPTUNE\" learn --db \"$db\" >/dev/null 2>learn.err &\n"
            "l=$!\n"
            "for i in $(seq 500); do\n"
            "  kill -STOP $l\n"
            "  n=$(\"$ADAPTUNE\" query trials 1 --db '" +
            Url() +
            "' --json 2>/dev/null | /usr/bin/python3 -c 'import json,sys; "
            "print(len(json.load(sys.stdin)))' 2>/dev/null)\n"
            "  [ \"${n:-0}\" -ge 50 ] && break\n"
            "  kill -CONT $l; sleep 0.01\n"
            "done\n"
            "echo \"cut at $n\"\n");
  ASSERT_THAT(r.out, HasSubstr("cut at ")) << r.err;
  Admin(
      "SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE "
      "application_name = 'cut_" +
      schema_ + "'");
  const test::Result ended = Shell(
      "l=$(pgrep -f 'application_name=cut_" + schema_ +
      "' | head -n 1); kill -CONT $l; while kill -0 $l 2>/dev/null; do sleep "
      "0.01; done; echo done\n");
  ASSERT_THAT(ended.out, HasSubstr("done"));
  EXPECT_THAT(test::Slurp(dir_ / "learn.err"),
              HasSubstr("the connection to the server was lost"));
  const Json before = Parse(Run("query sessions --db '" + Url() + "' --json"));
  ASSERT_EQ(before.size(), 1u);
  EXPECT_EQ(before[0]["status"], "interrupted");
  const Json resumed =
      Parse(Run("learn --resume 1 --db '" + Url() + "' --json"));
  EXPECT_EQ(resumed["optimal"], whole["optimal"]);
  EXPECT_EQ(resumed["evaluations"], whole["evaluations"]);
  const Json a = Parse(Run("query sessions --db whole.sqlite --json"));
  const Json b = Parse(Run("query sessions --db '" + Url() + "' --json"));
  EXPECT_EQ(b[0]["trials"], a[0]["trials"]);
}

// A campaign's frames: region -> (S_opt, PI at S_opt, evaluations).
std::map<std::string, Json> Frames(const Json& doc) {
  std::map<std::string, Json> out;
  for (const auto& r : doc["regions"])
    out[r["region"]] = {r["optimal"]["params"], r["optimal"]["pi"],
                        r["evaluations"]};
  return out;
}

// The acceptance grid: four first-mode frequencies times three reference
// frequencies, 12 regions. The checking build (sanitizers and coverage make a
// learning session some twenty times slower) learns a 2 x 2 corner of it in
// sessions of 120 experiments: the same code paths, a tenth of the time.
#ifdef ADAPTUNE_CHECKING_BUILD
const char* kGrid =
    "name = \"ant\"\nbase = \"builtin\"\n[grid]\n"
    "\"plant.modes[0].frequency\" = [1.1, 1.2]\n"
    "\"reference.omega\" = [1.3, 1.5]\n"
    "[search]\nmax_evals = 120\n";
constexpr size_t kRegions = 4;
#else
const char* kGrid =
    "name = \"ant\"\nbase = \"builtin\"\n[grid]\n"
    "\"plant.modes[0].frequency\" = [1.1, 1.2, 1.3, 1.4]\n"
    "\"reference.omega\" = [1.3, 1.5, 1.7]\n";
constexpr size_t kRegions = 12;
#endif

// The acceptance grid: --jobs 1 on SQLite, two --worker processes and
// --jobs 2 on the server give the same frames.
TEST_F(Postgres, TwoWorkersLearnACampaignAsOneLearnPerRegion) {
  std::ofstream(dir_ / "c.toml") << kGrid;
  const Json one = Parse(Run("campaign c.toml --db one.sqlite --json"));
  ASSERT_EQ(one["regions"].size(), kRegions);
  const test::Result two =
      Shell("\"$ADAPTUNE\" campaign c.toml --worker --db '" + Url() +
            "' --json >w1.json 2>w1.err &\n"
            "\"$ADAPTUNE\" campaign c.toml --worker --db '" +
            Url() +
            "' --json >w2.json 2>w2.err\n"
            "b=$?; wait $!; a=$?; echo \"exits $a $b\"\n");
  EXPECT_THAT(two.out, HasSubstr("exits 0 0"))
      << test::Slurp(dir_ / "w1.err") << test::Slurp(dir_ / "w2.err");
  const Json status =
      Parse(Run("campaign c.toml --status --db '" + Url() + "' --json"));
  EXPECT_EQ(Frames(status), Frames(one));
  // Both worked: each learned some regions, none twice.
  int learned = 0;
  for (const char* w : {"w1.err", "w2.err"}) {
    const std::string err = test::Slurp(dir_ / w);
    const int n = static_cast<int>(std::count(err.begin(), err.end(), '\n'));
    EXPECT_GE(n, 1) << w << ": " << err;
    learned += n;
  }
  EXPECT_EQ(learned, static_cast<int>(kRegions))
      << test::Slurp(dir_ / "w1.err") << test::Slurp(dir_ / "w2.err");
  const Json sessions =
      Parse(Run("query sessions --db '" + Url() + "' --json"));
  EXPECT_EQ(sessions.size(), kRegions);
  // --jobs 2 on the server (forked workers sharing out the regions on one
  // machine), in a schema of its own: the same frames again.
  const std::string other = schema_ + "_jobs";
  Admin("DROP SCHEMA IF EXISTS " + other + " CASCADE; CREATE SCHEMA " + other);
  const Json jobs =
      Parse(Run("campaign c.toml --jobs 2 --db '" + server_ +
                "?options=-csearch_path%3D" + other + "' --json"));
  Admin("DROP SCHEMA " + other + " CASCADE");
  EXPECT_EQ(Frames(jobs), Frames(one));
}

TEST_F(Postgres, AKilledWorkersRegionIsResumedByTheOther) {
  std::ofstream(dir_ / "c.toml") << kGrid;
  const Json whole = Parse(Run("campaign c.toml --db whole.sqlite --json"));
  // Worker 1 is killed once it has journaled 50 trials of a region; worker
  // 2, started once worker 1 holds a region (else, its experiments being
  // fast, it can take every region before worker 1 holds one), takes the
  // rest and the killed one's region.
  const test::Result r = Shell(
      "db='" + Url() +
      "'\n"
      "\"$ADAPTUNE\" campaign c.toml --worker --db \"$db\" >/dev/null 2>w1.err "
      "&\n"
      "w1=$!\n"
      "w2=\n"
      // Stopped, the worker's state holds still while it is looked at.
      "for i in $(seq 1000); do\n"
      "  kill -STOP $w1\n"
      "  v=$(\"$ADAPTUNE\" query sessions --db \"$db\" --json 2>/dev/null | "
      "/usr/bin/python3 -c 'import json,sys\n"
      "print(\" \".join(s[\"region\"] + \" \" + str(s[\"trials\"]) for s in "
      "json.load(sys.stdin) if s[\"status\"] == \"running\" and "
      "s[\"owner\"].endswith(\":'$w1'\")))' 2>/dev/null)\n"
      "  set -- $v\n"
      "  if [ -n \"$v\" ] && [ -z \"$w2\" ]; then\n"
      "    \"$ADAPTUNE\" campaign c.toml --worker --db \"$db\" --json >w2.json "
      "2>w2.err &\n"
      "    w2=$!\n"
      "  fi\n"
      "  [ -n \"$v\" ] && [ \"$2\" -ge 50 ] && break\n"
      "  kill -CONT $w1\n"
      "  sleep 0.02\n"
      "done\n"
      "kill -9 $w1; wait $w1; echo \"killed $? in $1\"\n"
      "wait $w2; echo \"survivor $?\"\n");
  EXPECT_THAT(r.out, HasSubstr("killed 137 in ant-")) << r.err;
  const std::string victim = r.out.substr(
      r.out.find(" in ") + 4,
      r.out.find('\n', r.out.find(" in ")) - r.out.find(" in ") - 4);
  EXPECT_THAT(r.out, HasSubstr("survivor 0"))
      << r.err << test::Slurp(dir_ / "w2.err");
  const Json status =
      Parse(Run("campaign c.toml --status --db '" + Url() + "' --json"));
  EXPECT_EQ(Frames(status), Frames(whole));
  // The killed region was resumed in its own session: one session per
  // region, each trial journaled once and none missing.
  const Json sessions =
      Parse(Run("query sessions --db '" + Url() + "' --json"));
  EXPECT_EQ(sessions.size(), kRegions);
  // The survivor finished the victim's region (resumed, or resumed to its
  // budget: "partial").
  EXPECT_THAT(test::Slurp(dir_ / "w2.err"),
              HasSubstr("campaign: " + victim + ": "));
  for (const auto& s : sessions) {
    const Json trials =
        Parse(Run("query trials " + std::to_string(s["id"].get<int>()) +
                  " --db '" + Url() + "' --json"));
    std::set<int> seqs;
    for (const auto& t : trials) seqs.insert(t["seq"].get<int>());
    EXPECT_EQ(seqs.size(), trials.size());
    EXPECT_EQ(*seqs.rbegin(), static_cast<int>(trials.size()));
  }
}

TEST_F(Postgres, WorkerNeedsAServer) {
  std::ofstream(dir_ / "c.toml") << kGrid;
  const auto r = Run("campaign c.toml --worker --db kb.sqlite");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("--worker needs a PostgreSQL knowledge base"));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "kb.sqlite"));
}

}  // namespace
}  // namespace adaptune::database
