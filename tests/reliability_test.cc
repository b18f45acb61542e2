// What a fault or hostile input must never do: destroy what a path points at,
// leave a session broken, hang on a process, or take hours on a typo. Each
// test is a repro that failed before the fix it pins.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include "test_utilities/cli_fixture.h"

namespace {

using adaptune::test::Cli;
using adaptune::test::Result;
using adaptune::test::Slurp;
using ::testing::HasSubstr;
using ::testing::Not;
using Json = nlohmann::json;
namespace fs = std::filesystem;

const std::string kQuadratic = std::string(EVALUATORS) + "/logged_quadratic.sh";
const std::string kMisbehaving = std::string(EVALUATORS) + "/misbehaving.sh";

class Reliability : public Cli {
 protected:
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  // An evaluator region around `command` (PI = rms).
  void Rig(const std::string& file,
           const std::string& command,
           double timeout_s = 5.0,
           const std::string& extra = "",
           const std::string& weights = "rms = 1.0\nme = 0.0\nst = 0.0\n") {
    std::ostringstream s;
    s << "name = \"" << fs::path(file).stem().string()
      << "\"\n[parameters]\nkp = 1.0\n[evaluator]\ncommand = \"" << command
      << "\"\ntimeout_s = " << timeout_s << "\n"
      << extra << "[performance.weights]\n"
      << weights;
    Write(file, s.str());
  }
  std::string FileType(const std::string& name) {
    struct stat st {};
    if (lstat((dir_ / name).c_str(), &st) != 0) return "missing";
    if (S_ISLNK(st.st_mode)) return "symlink";
    if (S_ISCHR(st.st_mode)) return "character device";
    if (S_ISFIFO(st.st_mode)) return "fifo";
    if (S_ISDIR(st.st_mode)) return "directory";
    if (S_ISREG(st.st_mode)) return "regular file";
    return "other";
  }
};

// ---- Destroys data ----------------------------------------------------------

TEST_F(Reliability, AnOutputPathIsNeverReplacedByAnotherKindOfFile) {
  // A device node (as root only; a copy of /dev/null) is written in place.
  if (getuid() == 0) {
    ASSERT_EQ(mknod((dir_ / "dev").c_str(), S_IFCHR | 0666, makedev(1, 3)), 0);
    EXPECT_EQ(Run("simulate --plot dev").status, 0);
    EXPECT_EQ(FileType("dev"), "character device");
    ASSERT_EQ(mknod((dir_ / "full").c_str(), S_IFCHR | 0666, makedev(1, 7)), 0);
    const Result full = Run("simulate --plot full");
    EXPECT_EQ(full.status, 1);
    EXPECT_THAT(full.err, HasSubstr("No space left"));
    EXPECT_EQ(FileType("full"), "character device");
  }
  // A FIFO is written into, and its reader gets the plot.
  ASSERT_EQ(mkfifo((dir_ / "fifo").c_str(), 0644), 0);
  std::string received;
  std::thread reader([&] { received = Slurp(dir_ / "fifo"); });
  EXPECT_EQ(Run("simulate --plot fifo").status, 0);
  reader.join();
  EXPECT_EQ(FileType("fifo"), "fifo");
  EXPECT_THAT(received, HasSubstr("</svg>"));
  // A symbolic link is followed: the link stays, its target is replaced.
  Write("target.svg", "old");
  fs::create_symlink("target.svg", dir_ / "link.svg");
  EXPECT_EQ(Run("simulate --plot link.svg").status, 0);
  EXPECT_EQ(FileType("link.svg"), "symlink");
  EXPECT_THAT(Slurp(dir_ / "target.svg"), HasSubstr("</svg>"));
  // /dev/stdout is written to, not replaced.
  const Result out = Run("simulate --record --db k.sqlite >/dev/null && '" +
                         std::string(ADAPTUNE_BINARY) +
                         "' query export --db k.sqlite -o /dev/stdout");
  EXPECT_EQ(out.status, 0) << out.err;
  EXPECT_THAT(out.out, HasSubstr("adaptune-knowledge"));
  // A directory is an error, and no temporary file is left behind.
  fs::create_directories(dir_ / "folder");
  EXPECT_EQ(Run("simulate --plot folder").status, 2);
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_THAT(e.path().filename().string(), Not(HasSubstr(".XXXXXX")));
}

TEST_F(Reliability, AFrameTheDatabaseRefusesEndsTheSessionFailedAndResumable) {
  // Rules that put a negative magnitude into the sensitivity table.
  std::string rules = Slurp(std::string(KB_DIR) + "/hooke_jeeves.clp");
  const std::string good =
      "(magnitude (if (> ?n 0) then (/ ?sum-abs ?n) else 0.0))";
  ASSERT_NE(rules.find(good), std::string::npos);
  rules.replace(rules.find(good), good.size(), "(magnitude -1.0)");
  Write("negative.clp", rules);
  Result r = Run("learn --rules negative.clp --max-evals 10 --db k.sqlite");
  EXPECT_EQ(r.status, 1);  // not the user's input: exit 1
  EXPECT_THAT(r.err, HasSubstr("storing the frame of session 1"));
  auto sessions = Json::parse(Run("query sessions --db k.sqlite --json").out);
  EXPECT_EQ(sessions[0]["status"], "failed");
  EXPECT_THAT(sessions[0]["message"].get<std::string>(),
              HasSubstr("magnitude"));
  // Resumed with good rules, it ends as it should, from its journal.
  r = Run("learn --resume 1 --rules " + std::string(KB_DIR) +
          "/hooke_jeeves.clp --db k.sqlite --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Json::parse(r.out)["replayed"], 10);
  sessions = Json::parse(Run("query sessions --db k.sqlite --json").out);
  EXPECT_EQ(sessions[0]["status"], "finished");
}

TEST_F(Reliability, TinyMetricsGiveAFiniteSensitivityTable) {
  Rig("tiny.toml", "MODE=tiny sh " + kMisbehaving);
  const Result r = Run("learn --region tiny.toml --db k.sqlite");
  EXPECT_EQ(r.status, 0) << r.err;
  const auto sessions =
      Json::parse(Run("query sessions --db k.sqlite --json").out);
  EXPECT_EQ(sessions[0]["status"], "finished");
}

TEST_F(Reliability, AWriteErrorOnStandardOutputIsExitOneAClosedPipeIsQuiet) {
  Result r = Shell("\"$ADAPTUNE\" simulate --json >/dev/full");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.err, HasSubstr("cannot write standard output"));
  r = Shell("\"$ADAPTUNE\" learn --max-evals 30 --db k.sqlite | head -1");
  EXPECT_EQ(r.err, "");
  EXPECT_THAT(r.out, HasSubstr("session 1"));
}

TEST_F(Reliability, ImportingWhatIsAlreadyThereAddsNothing) {
  ASSERT_EQ(Run("learn --max-evals 15 --db a.sqlite").status, 0);
  ASSERT_EQ(Run("query export --db a.sqlite -o k.json").status, 0);
  EXPECT_THAT(Run("query import k.json --db b.sqlite").out,
              HasSubstr("imported 1 frame(s)"));
  const Result again = Run("query import k.json --db b.sqlite");
  EXPECT_EQ(again.status, 0);
  EXPECT_THAT(again.out, HasSubstr("imported 0 frame(s), 1 already present"));
  EXPECT_EQ(Json::parse(Run("query frames --db b.sqlite --json").out).size(),
            1u);
  // Back into the knowledge base it came from: already there as well.
  EXPECT_THAT(Run("query import k.json --db a.sqlite").out,
              HasSubstr("1 already present"));
}

// ---- Crashes and wrong outcomes --------------------------------------------

TEST_F(Reliability,
       AnOverflowingOrNegativeMetricIsAFailedTrialAndTheSearchGoesOn) {
  // rms = 1e307 beyond kp = 1.05, rms = -1 between kp = 0.85 and 0.95.
  // Gao et al.'s weights: PI = 100 x 1e307 overflows.
  Rig("wild.toml", "MODE=wild sh " + kMisbehaving, 5.0, "",
      "rms = 100.0\nme = 10.0\nst = 0.1\n");
  const Result r = Run("learn --region wild.toml --db k.sqlite --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = Json::parse(r.out);
  EXPECT_EQ(doc["termination"], "converged");
  EXPECT_LT(doc["optimal"]["pi"].get<double>(), 100 * 0.2 * 0.2);
  const auto trials =
      Json::parse(Run("query trials 1 --db k.sqlite --json").out);
  std::set<std::string> statuses;
  for (const auto& t : trials) statuses.insert(t["status"].get<std::string>());
  EXPECT_EQ(statuses.count("overflow"), 1u)
      << Run("query trials 1 --db k.sqlite").out;
  EXPECT_EQ(statuses.count("bad_reply"), 1u);
  EXPECT_THAT(r.err, HasSubstr("overflows"));
  EXPECT_THAT(r.err, HasSubstr("below 0"));
}

TEST_F(Reliability, ARunTooLargeIsBadInputNamingTheKey) {
  Result r = Run("simulate --print-region");
  std::string region = r.out;
  const auto at = region.find("sample_period = 0.01");
  ASSERT_NE(at, std::string::npos);
  for (const char* period : {"1e-7", "1e-9", "1e-20"}) {
    std::string text = region;
    text.replace(at, std::string("sample_period = 0.01").size(),
                 std::string("sample_period = ") + period);
    Write("small.toml", text);
    r = Run("simulate --region small.toml");
    EXPECT_EQ(r.status, 2) << period;
    EXPECT_THAT(r.err, HasSubstr("controller.sample_period")) << period;
    EXPECT_THAT(r.err, HasSubstr("samples per run")) << period;
  }
  // 5000 modes.
  std::string modes;
  for (int k = 0; k < 5000; ++k)
    modes += "[[plant.modes]]\nfrequency = " + std::to_string(1 + k) +
             ".0\ndamping = 0.01\ngain = 0.01\nq0 = 0.0\nqdot0 = 0.0\n";
  std::string text = region;
  const auto first = text.find("[[plant.modes]]");
  const auto end = text.find("\n# the digital controller");
  ASSERT_NE(end, std::string::npos);
  text.replace(first, end - first, modes);
  Write("modes.toml", text);
  r = Run("simulate --region modes.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("plant.modes"));
  EXPECT_THAT(r.err, HasSubstr("5000 modes"));
  r = Run("simulate --horizon 100000 --trace t.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("--trace"));
  EXPECT_FALSE(fs::exists(dir_ / "t.csv"));
}

TEST_F(Reliability, WritersMeetingOnANewDatabaseAndRegionTakeTurns) {
  // Four writers start together on a new file, ten rounds; every one must
  // succeed (schema and region created under BEGIN IMMEDIATE).
  for (int round = 0; round < 10; ++round) {
    const std::string db = "race" + std::to_string(round) + ".sqlite";
    const Result r = Shell("for i in 1 2 3 4; do \"$ADAPTUNE\" --db " + db +
                           " simulate --record >/dev/null & done; wait");
    EXPECT_EQ(r.err, "") << "round " << round;
    const auto sessions =
        Json::parse(Run("query sessions --db " + db + " --json").out);
    EXPECT_EQ(sessions.size(), 4u) << "round " << round;
    EXPECT_EQ(
        Json::parse(Run("query regions --db " + db + " --json").out).size(),
        1u);
  }
}

TEST_F(Reliability, AKnowledgeBaseInAReadOnlyFolderCanBeQueried) {
  ASSERT_EQ(Run("simulate --record --db ro/k.sqlite").status, 2);  // no folder
  fs::create_directories(dir_ / "ro");
  ASSERT_EQ(Run("simulate --record --db ro/k.sqlite").status, 0);
  std::string as_reader;
  if (getuid() == 0) {
    // Root writes anywhere: read as an unprivileged user instead.
    if (std::system("command -v runuser >/dev/null && id nobody >/dev/null") !=
        0)
      GTEST_SKIP() << "runuser or the user nobody is missing";
    fs::permissions(dir_, fs::perms::owner_all | fs::perms::group_read |
                              fs::perms::group_exec | fs::perms::others_read |
                              fs::perms::others_exec);
    // The build tree may sit where that user cannot reach (a clone in a
    // mktemp -d folder, mode 0700): it runs a copy of the program from here.
    fs::copy_file(ADAPTUNE_BINARY, dir_ / "adaptune-copy");
    as_reader = "runuser -u nobody -- ./adaptune-copy";
  } else {
    fs::permissions(dir_ / "ro", fs::perms::owner_read | fs::perms::owner_exec);
    as_reader = "\"$ADAPTUNE\"";
  }
  const Result r = Shell(as_reader + " query sessions --db '" +
                         (dir_ / "ro" / "k.sqlite").string() + "' --json");
  fs::permissions(dir_ / "ro", fs::perms::owner_all);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Json::parse(r.out).size(), 1u);
}

// ---- Hangs ------------------------------------------------------------------

TEST_F(Reliability, AProcessThatClosesItsOutputDoesNotOutwaitTheTimeout) {
  Rig("closes.toml", "MODE=closes exec sh " + kMisbehaving, 2.0);
  const auto start = std::chrono::steady_clock::now();
  const Result r = Run("simulate --region closes.toml");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.err, HasSubstr("closed its output"));
  EXPECT_LT(seconds, 20.0);  // a hang (25 s before the fix), not a timing
  // The same through the learning-control protocol.
  const Result ilc = Run("ilc --process 'MODE=closes exec sh " + kMisbehaving +
                         "' --timeout 2");
  EXPECT_EQ(ilc.status, 1);
  EXPECT_THAT(ilc.err, HasSubstr("closed its output"));
}

bool Alive(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text;
  std::getline(stat, text);
  if (text.empty()) return false;
  const auto close = text.rfind(')');
  return close != std::string::npos && text.size() > close + 2 &&
         text[close + 2] != 'Z';  // a zombie has ended
}

TEST_F(Reliability, AnEvaluatorsBackgroundChildEndsWithTheSession) {
  Rig("bg.toml", "MODE=background PIDFILE=bg.pid sh " + kMisbehaving);
  ASSERT_EQ(Run("learn --region bg.toml --max-evals 5 --db k.sqlite").status,
            0);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const pid_t child = std::stoi(Slurp(dir_ / "bg.pid"));
  EXPECT_FALSE(Alive(child)) << "the background sleep " << child << " survived";
  if (Alive(child)) kill(child, SIGKILL);
}

TEST_F(Reliability, AnAnswerLongerThanTheCapFailsTheTrialWithTheReason) {
  Rig("flood.toml", "MODE=flood BYTES=3000000 sh " + kMisbehaving, 30.0,
      "max_reply_mib = 1\n");
  Result r = Run("simulate --region flood.toml");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.err, HasSubstr("longer than 1 MiB"));
  // Under the default cap (64 MiB) the same answer is read.
  Rig("flood64.toml", "MODE=flood BYTES=3000000 sh " + kMisbehaving, 30.0);
  r = Run("simulate --region flood64.toml --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Json::parse(r.out)["rms"], 1.0);
}

// ---- Messages and exit codes -----------------------------------------------

TEST_F(Reliability, ANonRegularDatabasePathIsRefused) {
  Result r = Run("--db /dev/null query sessions");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("not a regular file"));
  r = Run("--db /dev/null learn --max-evals 3");
  EXPECT_EQ(r.status, 2);
  EXPECT_FALSE(fs::exists("/dev/null-journal"));
  EXPECT_FALSE(fs::exists("/dev/null-wal"));
}

TEST_F(Reliability, ControlCharactersInNamesAreEscapedInTables) {
  Rig("esc.toml", "CENTER=kp=2 sh " + kQuadratic);
  std::string text = Slurp(dir_ / "esc.toml");
  text.replace(text.find("name = \"esc\""),
               std::string("name = \"esc\"").size(),
               "name = \"red\\u001b[31mtext\"");
  Write("esc.toml", text);
  ASSERT_EQ(Run("learn --region esc.toml --max-evals 3 --db k.sqlite").status,
            0);
  for (const char* table : {"regions", "sessions", "frames"}) {
    const std::string out =
        Run(std::string("query ") + table + " --db k.sqlite").out;
    EXPECT_EQ(out.find('\x1b'), std::string::npos) << table;
    EXPECT_THAT(out, HasSubstr("red\\x1b[31mtext")) << table;
  }
}

TEST_F(Reliability, MessagesNameTheTimeoutAndTheKeyThatDiffers) {
  Rig("slow.toml", "sleep 5", 0.5);
  Result r = Run("simulate --region slow.toml");
  EXPECT_THAT(r.err, HasSubstr("no answer within 0.5 s"));
  ASSERT_EQ(Run("simulate --record --db k.sqlite").status, 0);
  r = Run("simulate --method cvode --record --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("key 'simulation.method' is \"cvode\" here"));
}

}  // namespace
