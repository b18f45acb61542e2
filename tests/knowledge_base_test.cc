// The knowledge base on a real SQLite file: what it stores, what it refuses,
// what it survives.

#include "database/knowledge_base.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "database/sqlite.h"  // the statements kept for reuse, tested below
#include "test_utilities/temp_dir.h"

namespace adaptune::database {
namespace {

using ::testing::HasSubstr;

RegionRecord Region(const std::string& name,
                    const std::string& definition = "name = \"x\"\n") {
  RegionRecord r;
  r.name = name;
  r.plant = "antenna";
  r.disturbance = "none";
  r.reference_json = R"({"order":2,"omega":1.3,"zeta":1.0})";
  r.description = "a test region";
  r.definition = definition;
  return r;
}

FrameRecord Frame(int64_t region_id,
                  const std::string& learner = "hooke-jeeves",
                  FrameStatus status = FrameStatus::kFinished) {
  FrameRecord f;
  f.region_id = region_id;
  f.learner = learner;
  f.status = status;
  f.evaluations = 57;
  f.initial_params = {
      {"sigma1", 0.5}, {"sigma2", 6.0}, {"L", 50.0}, {"Ltilde", 50.0}};
  f.initial_metrics = {
      {"rms", 0.012}, {"me", 0.021}, {"st", 4.35}, {"pi", 1.82}};
  f.optimal_params = {
      {"sigma1", 0.061}, {"sigma2", 8.49}, {"L", 115.5}, {"Ltilde", 178.4}};
  f.optimal_metrics = {
      {"rms", 0.008}, {"me", 0.019}, {"st", 4.45}, {"pi", 1.39}};
  // Gao et al. Table 2, with made-up signed means.
  const char* params[] = {"sigma1", "sigma2", "L", "Ltilde"};
  const double table[4][3] = {{0.03, 0.04, 0.00},
                              {0.01, 0.08, 0.00},
                              {0.10, 0.26, 0.01},
                              {0.17, 0.25, 0.05}};
  const char* metrics[] = {"rms", "me", "st"};
  for (int p = 0; p < 4; ++p) {
    for (int m = 0; m < 3; ++m)
      f.sensitivity.push_back(
          {params[p], metrics[m], table[p][m], -table[p][m], 12});
  }
  f.rules = "(defrule tune-Ltilde-for-rms ...)\n";
  f.ilc_json = R"({"u":[[0.1],[0.2]]})";
  return f;
}

class KnowledgeBaseTest : public testing::TempDirTest {
 protected:
  std::string db() const { return Path("k.sqlite"); }
};

ErrorKind KindOf(const std::function<void()>& f,
                 std::string* message = nullptr) {
  try {
    f();
  } catch (const DatabaseError& e) {
    if (message) *message = e.what();
    return e.kind();
  }
  ADD_FAILURE() << "no DatabaseError";
  return ErrorKind::kFailure;
}

TEST_F(KnowledgeBaseTest,
       AFreshFileGetsTheCurrentSchemaAndPassesIntegrityCheck) {
  auto kb = KnowledgeBase::Open(db());
  EXPECT_EQ(kb.schema_version(), KnowledgeBase::kSchemaVersion);
  EXPECT_EQ(kb.IntegrityCheck(), "ok");
  EXPECT_TRUE(kb.ListRegions().empty());
  auto again =
      KnowledgeBase::Open(db());  // a second open does not migrate twice
  EXPECT_EQ(again.schema_version(), 1);
}

TEST_F(KnowledgeBaseTest, RegionsAreKeyedByNameAndAChangedDefinitionIsRefused) {
  auto kb = KnowledgeBase::Open(db());
  const int64_t id = kb.EnsureRegion(Region("antenna"));
  EXPECT_EQ(kb.EnsureRegion(Region("antenna")), id);
  std::string message;
  EXPECT_EQ(
      KindOf(
          [&] { kb.EnsureRegion(Region("antenna", "name = \"changed\"\n")); },
          &message),
      ErrorKind::kBadInput);
  EXPECT_THAT(message, HasSubstr("different definition"));
  EXPECT_EQ(kb.ListRegions().size(), 1u);
}

// A definition is its keys and values: comments (which adaptune's writer may
// word differently from one version to the next) and blank lines do not make
// it another region; a '#' inside a string is a value, not a comment.
TEST_F(KnowledgeBaseTest, CommentsDoNotMakeADefinitionDifferent) {
  auto kb = KnowledgeBase::Open(db());
  const int64_t id = kb.EnsureRegion(
      Region("r", "name = \"a # b\"  # the name\n\n[x]\nk = 1.0\n"));
  EXPECT_EQ(
      kb.EnsureRegion(Region(
          "r", "# header\nname = \"a # b\"   # reworded\n[x]\nk = 1.0\n")),
      id);
  EXPECT_EQ(KindOf([&] {
              kb.EnsureRegion(Region("r", "name = \"a # c\"\n[x]\nk = 1.0\n"));
            }),
            ErrorKind::kBadInput);
  EXPECT_EQ(KindOf([&] {
              kb.EnsureRegion(Region("r", "name = \"a # b\"\n[x]\nk = 2.0\n"));
            }),
            ErrorKind::kBadInput);
  EXPECT_TRUE(SameDefinition("a = 'x#y' # c\n", "a = 'x#y'\n"));
}

TEST_F(KnowledgeBaseTest, NamesWithQuotesSqlAndNonAsciiAreStoredLiterally) {
  auto kb = KnowledgeBase::Open(db());
  const std::string evil =
      "Robert'); DROP TABLE regions;-- \"quoted\" \xCE\xA9 r\xC3\xA9gion "
      "\xE5\xA4\xA9\xE7\xBA\xBF";
  const int64_t id = kb.EnsureRegion(Region(evil));
  ASSERT_TRUE(kb.FindRegion(evil).has_value());
  EXPECT_EQ(kb.FindRegion(evil)->id, id);
  EXPECT_EQ(kb.ListRegions().at(0).name, evil);
  EXPECT_FALSE(kb.FindRegion("Robert").has_value());
  EXPECT_EQ(kb.IntegrityCheck(), "ok");
}

TEST_F(KnowledgeBaseTest, SessionsJournalTrialsInOrderWithNullMetricsKept) {
  auto kb = KnowledgeBase::Open(db());
  const int64_t region = kb.EnsureRegion(Region("antenna"));
  const int64_t session =
      kb.BeginSession(region, "hooke-jeeves", R"({"max_evals":100})");
  EXPECT_EQ(kb.GetSession(session)->status,
            SessionStatus::kRunning);  // this process is alive
  for (int k = 1; k <= 3; ++k) {
    TrialRecord t;
    t.session_id = session;
    t.seq = k;
    t.params = {{"sigma1", 0.5}, {"L", 50.0 * k}};
    if (k == 2) {
      t.metrics = {{"rms", std::nullopt}, {"pi", std::nullopt}};
      t.status = "diverged";
    } else {
      t.metrics = {{"rms", 0.01 * k}, {"pi", 1.0 * k}};
      t.objective = 1.0 * k;
    }
    t.wall_seconds = 0.001;
    kb.AddTrial(t);
  }
  kb.EndSession(session, SessionStatus::kFinished, "done");
  const auto trials = kb.ListTrials(session);
  ASSERT_EQ(trials.size(), 3u);
  EXPECT_EQ(trials[1].status, "diverged");
  EXPECT_FALSE(trials[1].objective.has_value());
  EXPECT_FALSE(trials[1].metrics[0].second.has_value());
  EXPECT_DOUBLE_EQ(trials[2].params[1].second, 150.0);
  EXPECT_EQ(trials[2].params[1].first, "L");  // order kept
  const auto s = kb.GetSession(session);
  EXPECT_EQ(s->status, SessionStatus::kFinished);
  EXPECT_EQ(s->trials, 3);
  EXPECT_FALSE(s->finished.empty());
}

TEST_F(KnowledgeBaseTest, FramesRoundTripAndTheNewestFinishedOneIsCurrent) {
  auto kb = KnowledgeBase::Open(db());
  const int64_t region = kb.EnsureRegion(Region("antenna"));
  const int64_t first = kb.AddFrame(Frame(region));
  const int64_t second = kb.AddFrame(Frame(region));
  kb.AddFrame(Frame(region, "hooke-jeeves",
                    FrameStatus::kPartial));  // newer, but not finished
  const int64_t ilc = kb.AddFrame(Frame(region, "secant-ilc"));
  EXPECT_EQ(kb.CurrentFrame("antenna", std::string("hooke-jeeves"))->id,
            second);
  EXPECT_EQ(kb.CurrentFrame("antenna")->id, ilc);
  EXPECT_FALSE(kb.CurrentFrame("elsewhere").has_value());
  const auto f = kb.GetFrame(first);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->region, "antenna");
  EXPECT_EQ(f->evaluations, 57);
  ASSERT_EQ(f->sensitivity.size(), 12u);
  EXPECT_EQ(f->sensitivity[11].parameter, "Ltilde");
  EXPECT_EQ(f->sensitivity[11].metric, "st");
  EXPECT_DOUBLE_EQ(f->sensitivity[11].magnitude, 0.05);
  EXPECT_DOUBLE_EQ(f->optimal_params[3].second, 178.4);
  EXPECT_EQ(f->ilc_json, R"({"u":[[0.1],[0.2]]})");
  EXPECT_EQ(kb.ListFrames(std::string("antenna")).size(), 4u);
}

TEST_F(KnowledgeBaseTest, ANegativeSensitivityIsRefusedAndNothingIsWritten) {
  auto kb = KnowledgeBase::Open(db());
  const int64_t region = kb.EnsureRegion(Region("antenna"));
  FrameRecord f = Frame(region);
  f.sensitivity.back().magnitude = -0.1;
  EXPECT_EQ(KindOf([&] { kb.AddFrame(f); }), ErrorKind::kBadInput);
  EXPECT_TRUE(kb.ListFrames().empty());
}

TEST_F(KnowledgeBaseTest, ExportThenImportReproducesTheKnowledgeElsewhere) {
  auto kb = KnowledgeBase::Open(db());
  const int64_t region = kb.EnsureRegion(Region("antenna"));
  const int64_t id = kb.AddFrame(Frame(region));
  const std::string doc = kb.ExportJson();
  auto other = KnowledgeBase::Open(Path("other.sqlite"));
  const auto summary = other.ImportJson(doc, "export.json");
  EXPECT_EQ(summary.regions_added, 1);
  EXPECT_EQ(summary.frames_added, 1);
  const auto original = kb.GetFrame(id);
  const auto copy = other.GetFrame(summary.frame_ids.at(0));
  ASSERT_TRUE(copy.has_value());
  EXPECT_EQ(copy->region, original->region);
  EXPECT_EQ(copy->optimal_params, original->optimal_params);
  EXPECT_EQ(copy->initial_metrics, original->initial_metrics);
  ASSERT_EQ(copy->sensitivity.size(), original->sensitivity.size());
  for (size_t i = 0; i < copy->sensitivity.size(); ++i) {
    EXPECT_EQ(copy->sensitivity[i].parameter,
              original->sensitivity[i].parameter);
    EXPECT_DOUBLE_EQ(copy->sensitivity[i].magnitude,
                     original->sensitivity[i].magnitude);
    EXPECT_DOUBLE_EQ(copy->sensitivity[i].signed_mean,
                     original->sensitivity[i].signed_mean);
  }
  EXPECT_EQ(copy->rules, original->rules);
  EXPECT_THAT(copy->origin, HasSubstr("frame " + std::to_string(id)));
  EXPECT_EQ(other.FindRegion("antenna")->definition,
            kb.FindRegion("antenna")->definition);
  // A second import matches the region instead of adding it.
  EXPECT_EQ(other.ImportJson(doc, "export.json").regions_matched, 1);
}

// Found by the frequency_json fuzzer in the same JSON library: a number too
// large for a double is an out_of_range exception, not a parse_error.
TEST_F(KnowledgeBaseTest, AnImportWithANumberTooLargeIsBadInput) {
  auto kb = KnowledgeBase::Open(db());
  std::string message;
  EXPECT_EQ(KindOf(
                [&] {
                  kb.ImportJson("{\"version\": 1" + std::string(400, '1') + "}",
                                "big.json");
                },
                &message),
            ErrorKind::kBadInput);
  EXPECT_THAT(message, HasSubstr("big.json: not valid JSON"));
}

TEST_F(KnowledgeBaseTest, AMalformedOrInconsistentImportIsRejectedWhole) {
  auto source = KnowledgeBase::Open(Path("source.sqlite"));
  const int64_t region = source.EnsureRegion(Region("antenna"));
  source.AddFrame(Frame(region));
  source.AddFrame(Frame(region));
  auto good = nlohmann::json::parse(source.ExportJson());

  auto kb = KnowledgeBase::Open(db());
  auto expect_rejected = [&](nlohmann::json doc, const std::string& where) {
    std::string message;
    EXPECT_EQ(KindOf([&] { kb.ImportJson(doc.dump(), "in.json"); }, &message),
              ErrorKind::kBadInput);
    EXPECT_THAT(message, HasSubstr(where));
    EXPECT_TRUE(kb.ListRegions().empty())
        << "a rejected import left a region behind";
    EXPECT_TRUE(kb.ListFrames().empty());
  };
  auto bad = good;
  bad["frames"][1]["sensitivity"]["L"]["me"] =
      -1.0;  // the second frame is bad: the first must not land
  expect_rejected(bad, "frames[1].sensitivity.L.me");
  bad = good;
  bad["frames"][0].erase("optimal");
  expect_rejected(bad, "frames[0]: missing \"optimal\"");
  bad = good;
  bad["frames"][0]["region"] = "nowhere";
  expect_rejected(bad, "'nowhere'");
  bad = good;
  bad["format"] = "something-else";
  expect_rejected(bad, "format");
  std::string message;
  EXPECT_EQ(
      KindOf([&] { kb.ImportJson("{\"format\": ", "in.json"); }, &message),
      ErrorKind::kBadInput);
  EXPECT_THAT(message, HasSubstr("not valid JSON"));
  // Inconsistent with what is there: same region name, other definition.
  kb.EnsureRegion(Region("antenna", "name = \"mine\"\n"));
  EXPECT_EQ(KindOf([&] { kb.ImportJson(good.dump(), "in.json"); }, &message),
            ErrorKind::kBadInput);
  EXPECT_THAT(message, HasSubstr("different definition"));
  EXPECT_TRUE(kb.ListFrames().empty());
}

TEST_F(KnowledgeBaseTest,
       ASecondWriterWaitsForTheTimeoutThenFailsWritingNothing) {
  auto holder = KnowledgeBase::Open(db());
  const int64_t region = holder.EnsureRegion(Region("antenna"));
  const int64_t session = holder.BeginSession(region, "test", "{}");
  OpenOptions o;
  o.busy_timeout_ms = 300;
  auto second = KnowledgeBase::Open(db(), o);
  {
    auto batch = holder.BeginBatch();  // holds the write lock
    TrialRecord t;
    t.session_id = session;
    t.seq = 1;
    const auto start = std::chrono::steady_clock::now();
    std::string message;
    EXPECT_EQ(KindOf([&] { second.AddTrial(t); }, &message), ErrorKind::kBusy);
    const double waited =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
    EXPECT_GE(waited, 0.25);
    EXPECT_THAT(message, HasSubstr("locked"));
    EXPECT_EQ(second.ListSessions().size(),
              1u);  // readers are not blocked by the writer
  }                 // the batch rolls back
  EXPECT_TRUE(second.ListTrials(session).empty());
}

// ---- Files that are not what they should be
// -------------------------------------------------------

void PatchBigEndian32(const std::string& path,
                      std::streamoff offset,
                      uint32_t value) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(offset);
  const char bytes[4] = {
      static_cast<char>(value >> 24), static_cast<char>(value >> 16),
      static_cast<char>(value >> 8), static_cast<char>(value)};
  f.write(bytes, 4);
}

TEST_F(KnowledgeBaseTest, AFileThatIsNotADatabaseIsBadInputAndLeftUntouched) {
  Write(db(), "these are some notes, not a database\n");
  std::string message;
  EXPECT_EQ(KindOf([&] { KnowledgeBase::Open(db()); }, &message),
            ErrorKind::kBadInput);
  EXPECT_THAT(message, HasSubstr(db()));
  EXPECT_EQ(Slurp(db()), "these are some notes, not a database\n");
}

TEST_F(KnowledgeBaseTest, ATruncatedDatabaseIsBadInputNotACrash) {
  {
    auto kb = KnowledgeBase::Open(db());
    const int64_t region = kb.EnsureRegion(Region("antenna"));
    for (int i = 0; i < 200; ++i) kb.AddFrame(Frame(region));
  }
  std::filesystem::resize_file(db(), 6000);
  OpenOptions ro;
  ro.read_only = true;
  EXPECT_EQ(KindOf([&] {
              auto kb = KnowledgeBase::Open(db(), ro);
              kb.ListFrames();
            }),
            ErrorKind::kBadInput);
}

TEST_F(KnowledgeBaseTest, AnotherProgramsDatabaseIsRefusedAndLeftUntouched) {
  { KnowledgeBase::Open(db()); }
  PatchBigEndian32(db(), 68,
                   0x12345678);  // application_id of the SQLite header
  const std::string before = Slurp(db());
  std::string message;
  EXPECT_EQ(KindOf([&] { KnowledgeBase::Open(db()); }, &message),
            ErrorKind::kBadInput);
  EXPECT_THAT(message, HasSubstr("not an adaptune knowledge base"));
  EXPECT_EQ(Slurp(db()), before);
}

TEST_F(KnowledgeBaseTest, ADatabaseFromANewerSchemaIsRefusedAndLeftUntouched) {
  { KnowledgeBase::Open(db()); }
  PatchBigEndian32(db(), 60, 99);  // user_version of the SQLite header
  const std::string before = Slurp(db());
  std::string message;
  EXPECT_EQ(KindOf([&] { KnowledgeBase::Open(db()); }, &message),
            ErrorKind::kBadInput);
  EXPECT_THAT(message, HasSubstr("newer adaptune (schema 99"));
  EXPECT_EQ(Slurp(db()), before);
}

TEST_F(KnowledgeBaseTest, AReadOnlyFileCanBeQueriedButNotWritten) {
  {
    auto kb = KnowledgeBase::Open(db());
    kb.EnsureRegion(Region("antenna"));
  }
  std::filesystem::permissions(db(), std::filesystem::perms::owner_read |
                                         std::filesystem::perms::group_read);
  std::string message;
  EXPECT_EQ(KindOf([&] { KnowledgeBase::Open(db()); }, &message),
            ErrorKind::kBadInput);
  EXPECT_THAT(message, HasSubstr("read-only"));
  OpenOptions ro;
  ro.read_only = true;
  EXPECT_EQ(KnowledgeBase::Open(db(), ro).ListRegions().size(), 1u);
}

TEST_F(KnowledgeBaseTest, ADirectoryOrAMissingFileIsBadInput) {
  std::filesystem::create_directory(Path("folder"));
  std::string message;
  EXPECT_EQ(KindOf([&] { KnowledgeBase::Open(Path("folder")); }, &message),
            ErrorKind::kBadInput);
  EXPECT_THAT(message, HasSubstr("is a directory"));
  OpenOptions ro;
  ro.read_only = true;
  EXPECT_EQ(KindOf([&] { KnowledgeBase::Open(Path("missing.sqlite"), ro); }),
            ErrorKind::kBadInput);
  EXPECT_FALSE(std::filesystem::exists(
      Path("missing.sqlite")));  // a reader never creates
  OpenOptions existing;  // nor does a writer that continues what is there
  existing.existing = true;
  EXPECT_EQ(
      KindOf([&] { KnowledgeBase::Open(Path("missing.sqlite"), existing); },
             &message),
      ErrorKind::kBadInput);
  EXPECT_THAT(message, HasSubstr("missing.sqlite: no knowledge database"));
  EXPECT_FALSE(std::filesystem::exists(Path("missing.sqlite")));
  KnowledgeBase::Open(Path("made.sqlite")).EnsureRegion(Region("antenna"));
  EXPECT_EQ(
      KnowledgeBase::Open(Path("made.sqlite"), existing).ListRegions().size(),
      1u);
}

TEST(SessionStatus, NamesRoundTrip) {
  for (auto s : {SessionStatus::kRunning, SessionStatus::kFinished,
                 SessionStatus::kFailed, SessionStatus::kInterrupted}) {
    SessionStatus back;
    ASSERT_TRUE(FromString(ToString(s), &back));
    EXPECT_EQ(back, s);
  }
  FrameStatus f;
  EXPECT_TRUE(FromString("partial", &f));
  EXPECT_FALSE(FromString("current", &f));
}

// A SQLite statement is kept for its next use (database/sqlite.h): one dropped
// after its first row comes back from the first row, with no binding left
// over, and an idle one holds no read lock that would keep another
// connection's write out or this one's schema change.
TEST_F(KnowledgeBaseTest, AKeptStatementStartsAfreshAndHoldsNothing) {
  const std::string file = Path("kept.sqlite");
  sql::SqliteConnection db(file, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                           50);
  db.Exec("CREATE TABLE t (x INTEGER); INSERT INTO t VALUES (1), (2), (3)",
          "making the table");
  const std::string query = "SELECT x FROM t WHERE x >= ?1 ORDER BY x";
  {
    sql::Statement s(db, query);
    s.Bind(1, int64_t{2});
    ASSERT_TRUE(s.Step());
    EXPECT_EQ(s.Int(0), 2);
  }  // dropped with a row pending
  {
    sql::Statement s(db, query);
    s.Bind(1, int64_t{1});
    std::vector<int64_t> rows;
    while (s.Step()) rows.push_back(s.Int(0));
    EXPECT_EQ(rows, (std::vector<int64_t>{1, 2, 3}));
  }
  {
    sql::Statement s(db, query);  // unbound: x >= NULL holds for no row
    EXPECT_FALSE(s.Step());
  }
  {
    sql::Statement s(db, query);
    s.Bind(1, int64_t{1});
    ASSERT_TRUE(s.Step());
  }  // idle again, stepped partway before
  sql::SqliteConnection other(file, SQLITE_OPEN_READWRITE, 50);
  other.Begin();
  other.Exec("DELETE FROM t WHERE x = 3", "deleting");
  EXPECT_NO_THROW(other.Commit());
  EXPECT_NO_THROW(db.Exec("DROP TABLE t", "dropping the table"));
}

TEST(KnowledgeBaseInMemory, OpensWithoutTouchingTheDisk) {
  // SQLite's ":memory:" (the import fuzzer's database) is not WAL and makes
  // no file; the fuzzer found the WAL switch waiting on it for the timeout.
  const auto before = std::filesystem::exists(":memory:");
  auto kb = KnowledgeBase::Open(":memory:");
  const int64_t id = kb.EnsureRegion(Region("in-memory"));
  EXPECT_GT(id, 0);
  EXPECT_EQ(kb.ListRegions().size(), 1u);
  EXPECT_EQ(std::filesystem::exists(":memory:"), before);
}

}  // namespace
}  // namespace adaptune::database
