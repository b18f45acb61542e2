// Tuning a user's own process through the evaluator protocol, as a new user
// meets it: hard bounds, zero crossings, stopping that does not depend on the
// units of PI, no repeated experiments, resume by id, reasons shown, one
// experiment by `simulate`, the input mistakes found on the first day, and
// plots that go into a report as they are.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "engine/hooke_jeeves.h"
#include "ilc/ilc.h"
#include "test_utilities/cli_fixture.h"
#include "test_utilities/svg_geometry.h"

namespace {

using adaptune::test::Cli;
using adaptune::test::Result;
using adaptune::test::Slurp;
using ::testing::HasSubstr;
using ::testing::Not;
using Json = nlohmann::json;
namespace fs = std::filesystem;

const std::string kQuadratic = std::string(EVALUATORS) + "/logged_quadratic.sh";

// A region tuning tests/evaluators/logged_quadratic.sh: PI = scale x the
// squared distance to `center`; every request is logged to `log`.
std::string QuadraticRegion(const std::string& name,
                            const std::string& parameters,
                            const std::string& center,
                            const std::string& log,
                            const std::string& extra = "",
                            double scale = 1.0) {
  std::ostringstream s;
  s << "name = \"" << name << "\"\n[parameters]\n"
    << parameters << "\n[evaluator]\ncommand = \"CENTER=" << center
    << " SCALE=" << scale << " LOG=" << log << " sh " << kQuadratic
    << "\"\ntimeout_s = 10\n[performance.weights]\nrms = 1.0\nme = 0.0\n"
       "st = 0.0\n"
    << extra;
  return s.str();
}

// The parameter values of every request in a log, in order, in the order
// the request names them.
std::vector<std::vector<double>> Requests(const fs::path& log) {
  std::vector<std::vector<double>> out;
  std::ifstream in(log);
  for (std::string line; std::getline(in, line);) {
    const auto j = nlohmann::ordered_json::parse(line);
    std::vector<double> values;
    for (const auto& [name, v] : j["params"].items())
      values.push_back(v.get<double>());
    out.push_back(values);
  }
  return out;
}

class OwnSystem : public Cli {
 protected:
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  std::string Log(const std::string& name) const {
    return (dir_ / name).string();
  }
  Json LearnJson(const std::string& args) {
    const Result r = Run("learn " + args + " --json");
    EXPECT_EQ(r.status, 0) << r.err;
    return Json::parse(r.out);
  }
};

TEST_F(OwnSystem, ABoundIsHardAndTheResultSaysTheOptimumSitsOnIt) {
  // The optimum kp = 5 lies beyond the declared upper bound 3.
  Write(
      "rig.toml",
      QuadraticRegion(
          "bounded", "kp = {initial = 1.0, lower = 0.1, upper = 3.0}\nki = 0.5",
          "kp=5,ki=-1", Log("log")));
  const Json doc = LearnJson("--region rig.toml --db k.sqlite");
  const auto requests = Requests(dir_ / "log");
  ASSERT_GT(requests.size(), 10u);
  for (const auto& v : requests) {
    EXPECT_GE(v[0], 0.1);
    EXPECT_LE(v[0], 3.0);
  }
  EXPECT_EQ(doc["optimal"]["params"]["kp"].get<double>(), 3.0);
  EXPECT_NEAR(doc["optimal"]["params"]["ki"].get<double>(), -1.0, 1e-3);
  EXPECT_EQ(doc["at_bound"], Json({{"kp", "upper"}}));
  const Result human = Run("learn --region rig.toml --db k2.sqlite");
  ASSERT_EQ(human.status, 0) << human.err;
  EXPECT_THAT(human.out, HasSubstr("kp stopped at its upper bound 3"));
}

TEST_F(OwnSystem, AParameterCrossesZeroToItsMinimum) {
  Write("b.toml", QuadraticRegion("b", "b = 1.0", "b=-3", Log("log")));
  const Json doc = LearnJson("--region b.toml --db k.sqlite");
  EXPECT_EQ(doc["termination"], "converged");
  EXPECT_NEAR(doc["optimal"]["params"]["b"].get<double>(), -3.0, 1e-3);
  EXPECT_TRUE(doc["at_bound"].empty());
}

TEST_F(OwnSystem, AZeroStartWithItsScaleFindsAMinimumCloseToZero) {
  Write("b0.toml",
        QuadraticRegion("b0", "b = {initial = 0.0, scale = 1.0}", "b=1e-5",
                        Log("log"), "[search]\nstep_tolerance = 1e-8\n"));
  const Json doc = LearnJson("--region b0.toml --db k.sqlite");
  EXPECT_NEAR(doc["optimal"]["params"]["b"].get<double>(), 1e-5, 1e-7);
}

// The model strategy (kb/model_search.clp) on a quadratic in three
// parameters: the design's seven experiments and the least-norm model find
// the exact minimum, in far fewer experiments than the 10 % / x10 line
// search needs on the same process; its bound is as hard as the others'.
TEST_F(OwnSystem, TheModelStrategyReachesAQuadraticsMinimumInFewExperiments) {
  const std::string params =
      "kp = 1.0\nki = 0.5\nkd = {initial = 2.0, lower = 0.5}";
  Write("m.toml",
        QuadraticRegion("m", params, "kp=2,ki=-1,kd=0.3", Log("mlog")));
  const Json model =
      LearnJson("--region m.toml --strategy model --db m.sqlite");
  EXPECT_EQ(model["termination"], "converged");
  EXPECT_NEAR(model["optimal"]["params"]["kp"].get<double>(), 2.0, 1e-6);
  EXPECT_NEAR(model["optimal"]["params"]["ki"].get<double>(), -1.0, 1e-6);
  EXPECT_EQ(model["optimal"]["params"]["kd"].get<double>(), 0.5);
  EXPECT_EQ(model["at_bound"], Json({{"kd", "lower"}}));
  for (const auto& v : Requests(dir_ / "mlog")) EXPECT_GE(v[2], 0.5);
  Write("g.toml",
        QuadraticRegion("g", params, "kp=2,ki=-1,kd=0.3", Log("glog")));
  const Json gao = LearnJson("--region g.toml --strategy gao --db g.sqlite");
  EXPECT_LT(3 * model["evaluations"].get<int>(), gao["evaluations"].get<int>())
      << model["evaluations"] << " vs " << gao["evaluations"];
  // The frame has its sensitivity table, from the design's coordinate steps
  // (PI = rms = (kp-2)^2 + (ki+1)^2 + (kd-0.3)^2).
  const Json table =
      Json::parse(Run("query sensitivity 1 --db m.sqlite --json").out);
  ASSERT_EQ(table.size(), 9u) << table.dump();
  // PI(S0) = 1 + 2.25 + 2.89 = 6.14; kp = 1.1 gives 5.95 and (PI fell) kp =
  // 1.2 gives 5.78: samples (-0.19 / 6.14) / 0.1 and (-0.36 / 6.14) / 0.2.
  bool seen = false;
  for (const auto& row : table)
    if (row["parameter"] == "kp" && row["metric"] == "rms") {
      seen = true;
      EXPECT_EQ(row["samples"].get<int>(), 2);
      EXPECT_NEAR(row["signed_mean"].get<double>(),
                  0.5 * (-0.19 / 6.14 / 0.1 - 0.36 / 6.14 / 0.2), 1e-12);
    }
  EXPECT_TRUE(seen) << table.dump();
}

// The model's steps depend on every experiment before them: a session the
// budget stopped and then resumed from its journal asks for the same points
// and ends where an uninterrupted one does.
TEST_F(OwnSystem, AModelSessionResumedFromItsJournalEndsAsAnUninterruptedOne) {
  Write("q.toml",
        QuadraticRegion("q", "kp = 1.0\nki = 0.5", "kp=2,ki=-1", Log("qlog")));
  const Json whole =
      LearnJson("--region q.toml --strategy model --db whole.sqlite");
  const Json part = LearnJson(
      "--region q.toml --strategy model --max-evals 8 --db part.sqlite");
  EXPECT_EQ(part["termination"], "budget");
  const Json resumed = LearnJson("--resume 1 --max-evals 500 --db part.sqlite");
  EXPECT_EQ(resumed["evaluations"], whole["evaluations"]);
  EXPECT_EQ(resumed["optimal"], whole["optimal"]);
}

TEST_F(OwnSystem, PiInOtherUnitsMakesTheSameExperiments) {
  for (const char* strategy : {"gao", "parabolic", "model"}) {
    SCOPED_TRACE(strategy);
    std::vector<std::vector<std::vector<double>>> runs;
    for (double scale : {1.0, 1e-6, 1e6}) {
      const std::string log =
          "log-" + std::string(strategy) + std::to_string(runs.size());
      Write("s.toml", QuadraticRegion("scaled-" + std::to_string(runs.size()),
                                      "kp = 1.0\nki = 0.5", "kp=2,ki=-1",
                                      Log(log), "", scale));
      LearnJson("--region s.toml --strategy " + std::string(strategy) +
                " --db " + log + ".sqlite");
      runs.push_back(Requests(dir_ / log));
    }
    ASSERT_GT(runs[0].size(), 10u);
    if (std::string(strategy) != "model") {
      // Decisions by comparisons alone: bit for bit the same points.
      EXPECT_EQ(runs[1], runs[0]);  // PI x 1e-6
      EXPECT_EQ(runs[2], runs[0]);  // PI x 1e6
      continue;
    }
    // The model's steps are computed from PI, in units of its spread: the
    // same points to within its round-off.
    for (size_t r : {1u, 2u}) {
      ASSERT_EQ(runs[r].size(), runs[0].size()) << "PI scale run " << r;
      for (size_t i = 0; i < runs[0].size(); ++i)
        for (size_t k = 0; k < runs[0][i].size(); ++k)
          EXPECT_NEAR(runs[r][i][k], runs[0][i][k],
                      1e-9 * std::max(1.0, std::abs(runs[0][i][k])))
              << "request " << i + 1;
    }
  }
}

TEST_F(OwnSystem, NoPointIsSentTwiceOnEveryStrategy) {
  for (const auto& strategy : adaptune::config::SearchStrategies()) {
    SCOPED_TRACE(strategy);
    const std::string log = "log-" + strategy;
    Write("r.toml",
          QuadraticRegion("r-" + strategy, "kp = 1.0\nki = 0.5\nkd = 2.0",
                          "kp=2,ki=-1,kd=0.3", Log(log)));
    const Json doc =
        LearnJson("--region r.toml --strategy " + strategy + " --db k.sqlite");
    const auto requests = Requests(dir_ / log);
    EXPECT_EQ(static_cast<int>(requests.size()), doc["evaluations"].get<int>());
    for (size_t i = 0; i < requests.size(); ++i) {
      for (size_t j = 0; j < i; ++j) {
        bool same = true;
        for (size_t k = 0; k < requests[i].size(); ++k)
          same = same && std::abs(requests[i][k] - requests[j][k]) <=
                             1e-9 * std::max(1.0, std::abs(requests[j][k]));
        EXPECT_FALSE(same) << "request " << i + 1 << " repeats " << j + 1;
      }
    }
  }
  // The paper's strategy does return to points: they are answered, not run.
  const auto trials =
      Json::parse(Run("query trials 1 --db k.sqlite --json").out);
  int cached = 0;
  for (const auto& t : trials) cached += t["detail"].contains("cached_from");
  EXPECT_GT(cached, 0);
  EXPECT_THAT(Run("query trials 1 --db k.sqlite").out,
              HasSubstr("not run again"));
}

// Complete lines in a file another process is writing.
size_t Lines(const fs::path& p) {
  const std::string text = Slurp(p);
  return static_cast<size_t>(std::count(text.begin(), text.end(), '\n'));
}

TEST_F(OwnSystem, KilledThenResumedByIdAloneItEndsAsAnUninterruptedRun) {
  Write("reference.toml", QuadraticRegion("kill", "kp = 1.0\nki = 0.5",
                                          "kp=2,ki=-1", Log("reference-log")));
  const Json reference =
      LearnJson("--region reference.toml --db reference.sqlite");
  Write("rig.toml", QuadraticRegion("kill", "kp = 1.0\nki = 0.5", "kp=2,ki=-1",
                                    Log("log")));
  // A session killed with SIGKILL once a few trials are journaled.
  const std::string cmd = "cd '" + dir_.string() + "' && exec '" +
                          ADAPTUNE_BINARY +
                          "' learn --region rig.toml --db k.sqlite >/dev/null "
                          "2>&1";
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  for (int i = 0; i < 400; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (Lines(dir_ / "log") >= 15) break;
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the session ended before the kill";
  const Result query = Run("query sessions --db k.sqlite --json");
  ASSERT_EQ(query.status, 0) << query.err;
  const auto sessions = Json::parse(query.out);
  EXPECT_EQ(sessions[0]["status"], "interrupted");
  // No --region: the knowledge base has the definition and the folder.
  const Json resumed = LearnJson("--resume 1 --db k.sqlite");
  EXPECT_EQ(resumed["optimal"], reference["optimal"]);
  EXPECT_GT(resumed["replayed"].get<int>(), 0);
  const auto frames = Json::parse(Run("query frames --db k.sqlite --json").out);
  EXPECT_EQ(frames.size(), 1u);
}

TEST_F(OwnSystem, ABudgetStoppedSessionContinuesAsARunWithTheLargerBudget) {
  Write("rig.toml", QuadraticRegion("budget", "kp = 1.0\nki = 0.5",
                                    "kp=2,ki=-1", Log("log")));
  const Json uninterrupted =
      LearnJson("--region rig.toml --max-evals 25 --db reference.sqlite");
  ASSERT_EQ(uninterrupted["termination"], "budget");
  const Json first = LearnJson("--region rig.toml --max-evals 8 --db k.sqlite");
  EXPECT_EQ(first["termination"], "budget");
  const Json continued = LearnJson("--resume 1 --max-evals 25 --db k.sqlite");
  EXPECT_EQ(continued["optimal"], uninterrupted["optimal"]);
  EXPECT_EQ(continued["evaluations"], uninterrupted["evaluations"]);
  EXPECT_EQ(continued["termination"], uninterrupted["termination"]);
  // One frame for the session, the continued one; it converges with more.
  auto frames = Json::parse(Run("query frames --db k.sqlite --json").out);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0]["evaluations"], 25);
  const Json done = LearnJson("--resume 1 --max-evals 500 --db k.sqlite");
  EXPECT_EQ(done["termination"], "converged");
  frames = Json::parse(Run("query frames --db k.sqlite --json").out);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0]["status"], "finished");
  // The resumed session keeps its search options: only the budget changes.
  EXPECT_EQ(
      Run("learn --resume 1 --max-evals 900 --strategy parabolic --db k.sqlite")
          .status,
      2);
}

TEST_F(OwnSystem, SigintAndSigtermLeaveTheSessionResumableWithTheHint) {
  // Each request takes 0.1 s, so the signal lands mid-session.
  Write("slow.toml",
        "name = \"slow\"\n[parameters]\nb = 1.0\n[evaluator]\ncommand = "
        "\"while IFS= read -r l; do sleep 0.1; printf '%s\\\\n' \\\"$l\\\" | "
        "CENTER=b=-3 sh " +
            kQuadratic +
            "; done\"\ntimeout_s = 5\n[performance.weights]\nrms = 1.0\nme = "
            "0.0\nst = 0.0\n");
  for (const auto& [signal, code] : {std::pair{SIGINT, 130}, {SIGTERM, 143}}) {
    SCOPED_TRACE(code);
    std::string db = "s";  // += : GCC 12 warns falsely on "s" + string
    db += std::to_string(code) + ".sqlite";
    const std::string cmd = "cd '" + dir_.string() + "' && exec '" +
                            ADAPTUNE_BINARY + "' --db " + db +
                            " learn --region slow.toml >out 2>err";
    const pid_t pid = fork();
    if (pid == 0) {
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    kill(pid, signal);
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), code);
    EXPECT_THAT(Slurp(dir_ / "err"), HasSubstr("continue with: adaptune --db " +
                                               db + " learn --resume 1"));
    const auto sessions =
        Json::parse(Run("query sessions --db " + db + " --json").out);
    EXPECT_EQ(sessions[0]["status"], "interrupted");
  }
  const Json resumed = LearnJson("--resume 1 --db s130.sqlite");
  EXPECT_NEAR(resumed["optimal"]["params"]["b"].get<double>(), -3.0, 1e-3);
}

TEST_F(OwnSystem, WhyTrialsFailedIsShown) {
  // A command that does not exist: the start fails, and says why.
  Write("missing.toml",
        "name = \"missing\"\n[parameters]\nkp = 1.0\n[evaluator]\ncommand = "
        "\"no-such-rig-command\"\ntimeout_s = 5\n");
  Result r = Run("learn --region missing.toml --db k.sqlite");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.err, HasSubstr("the evaluator exited (exit status 127)"));
  r = Run("learn --region missing.toml --db k.sqlite --json");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.err, HasSubstr("exit status 127"));
  const Json failed = Json::parse(r.out);
  EXPECT_TRUE(failed["sensitivity"]["kp"]["rms"].is_null());
  EXPECT_TRUE(failed["optimal"].is_null());
  // A rig that greets before answering: every trial fails with the reason.
  Write("greets.toml",
        "name = \"greets\"\n[parameters]\nkp = 1.0\n[evaluator]\ncommand = "
        "\"echo rig ready; cat\"\ntimeout_s = 5\n");
  r = Run("learn --region greets.toml --db g.sqlite");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.err, HasSubstr("the answer is not JSON: rig ready"));
  EXPECT_THAT(Run("query trials 1 --db g.sqlite").out,
              HasSubstr("the answer is not JSON: rig ready"));
  // Failures in the middle of a session: counted in the closing summary.
  Write("flaky.toml",
        "name = \"flaky\"\n[parameters]\nkp = 1.0\nki = 0.5\n[evaluator]\n"
        "command = \"STATE=" +
            (dir_ / "state").string() + " sh " + std::string(EVALUATORS) +
            "/flaky.sh\"\ntimeout_s = 1\n");
  r = Run("learn --region flaky.toml --db f.sqlite --max-evals 30");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("experiments failed:"));
  EXPECT_THAT(r.out, HasSubstr("rig interlock open"));
  EXPECT_THAT(r.err, HasSubstr("failed: rig interlock open"));
}

TEST_F(OwnSystem, SimulateRunsOneExperimentOfAnEvaluatorRegion) {
  Write("rig.toml",
        QuadraticRegion("one", "kp = {initial = 1.0, upper = 4.0}\nki = 0.5",
                        "kp=2,ki=-1", Log("log")));
  Result r = Run("simulate --region rig.toml --set kp=3 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const Json doc = Json::parse(r.out);
  EXPECT_DOUBLE_EQ(doc["pi"].get<double>(), 1.0 + 1.5 * 1.5);
  EXPECT_EQ(doc["params"]["kp"], 3.0);
  EXPECT_EQ(Requests(dir_ / "log").size(), 1u);
  r = Run("simulate --region rig.toml");
  EXPECT_EQ(r.status, 0);
  EXPECT_THAT(r.out, HasSubstr("3.25"));  // (1 - 2)^2 + (0.5 + 1)^2
  EXPECT_THAT(r.out, Not(HasSubstr("Gao")));
  r = Run("simulate --region rig.toml --set kp=5");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("above its upper bound 4"));
  EXPECT_EQ(Run("simulate --region rig.toml --set kd=1").status, 2);
  Write("dead.toml",
        "name = \"dead\"\n[parameters]\nkp = 1.0\n[evaluator]\ncommand = "
        "\"exit 3\"\ntimeout_s = 5\n");
  r = Run("simulate --region dead.toml");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.err, HasSubstr("exit status 3"));
  // An evaluator that answers once, closing its input first, then exits: the
  // second request's write fails, and the reason is still its exit status.
  Write("closed.toml",
        "name = \"closed\"\n[parameters]\nkp = 1.0\n[evaluator]\ncommand = "
        "\"read line; exec 0<&-; echo '{\\\"rms\\\": 1, \\\"me\\\": 0, "
        "\\\"st\\\": 0}'; sleep 0.3; exit 4\"\ntimeout_s = 5\n"
        "[search]\nmax_evals = 4\n");
  r = Run("learn --region closed.toml --db k.sqlite");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out + r.err,
              HasSubstr("trial 2 failed: the evaluator exited (exit status 4) "
                        "before answering"));
}

TEST_F(OwnSystem, TheBuiltInRegionDeclaresItsBoundsAndSearch) {
  const Result r = Run("simulate --print-region");
  ASSERT_EQ(r.status, 0);
  EXPECT_THAT(r.out, HasSubstr("sigma1 = {initial = 0.5, lower = 0.0}"));
  EXPECT_THAT(r.out, HasSubstr("[search]"));
  EXPECT_THAT(r.out, HasSubstr("pi_tolerance = 1e-04"));
  // The region file's [search] is what learn runs with; options override it.
  Write("a.toml", r.out);
  std::string text = Slurp(dir_ / "a.toml");
  text =
      std::regex_replace(text, std::regex("max_evals = 500"), "max_evals = 12");
  Write("a.toml", text);
  Json doc = LearnJson("--region a.toml --db k.sqlite");
  EXPECT_EQ(doc["evaluations"], 12);
  doc = LearnJson("--region a.toml --max-evals 7 --db k.sqlite");
  EXPECT_EQ(doc["evaluations"], 7);
  const auto sessions =
      Json::parse(Run("query sessions --db k.sqlite --json").out);
  EXPECT_EQ(sessions[1]["options"]["max_evaluations"], 7);
  EXPECT_EQ(sessions[1]["options"]["parameters"][0]["lower"], 0.0);
  EXPECT_THAT(Run("query sessions --db k.sqlite").out,
              HasSubstr("gao, budget 7"));
}

// ---- Input mistakes found on the first day ----------------------------------

TEST_F(OwnSystem, ABadRuleFileFailsBeforeTheDatabaseIsCreated) {
  Write("bad.clp", "(defrule broken =>\n");
  Result r = Run("learn --rules bad.clp --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.clp"));
  EXPECT_FALSE(fs::exists(dir_ / "k.sqlite"));
  fs::create_directories(dir_ / "kb");
  Write("kb/hooke_jeeves.clp", "(deftemplate\n");
  r = Run("learn --db k.sqlite >/dev/null 2>&1; ADAPTUNE_KB=kb '" +
          std::string(ADAPTUNE_BINARY) + "' learn --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("hooke_jeeves.clp"));
  EXPECT_TRUE(fs::exists(dir_ / "k.sqlite"));  // from the first, good run
  const auto sessions =
      Json::parse(Run("query sessions --db k.sqlite --json").out);
  EXPECT_EQ(sessions.size(), 1u);  // the bad one wrote nothing
}

TEST_F(OwnSystem, AClipsErrorIsOneLineInTables) {
  // Rules that load but fail when they run: the session fails with CLIPS's
  // (several lines of) error text, which query shows on one line.
  std::string rules = Slurp(std::string(KB_DIR) + "/hooke_jeeves.clp");
  rules +=
      "\n(defrule divide-by-zero (declare (salience 200)) (start) => (bind "
      "?x (div 1 0)))\n";
  Write("zero.clp", rules);
  const Result r = Run("learn --rules zero.clp --db k.sqlite");
  EXPECT_NE(r.status, 0);
  const std::string table = Run("query sessions --db k.sqlite").out;
  EXPECT_EQ(std::count(table.begin(), table.end(), '\n'), 2) << table;
  EXPECT_THAT(table, HasSubstr("failed"));
}

TEST_F(OwnSystem, AnInlineEvaluatorTableIsTheSameAsAnEvaluatorSection) {
  Write("inline.toml",
        "name = \"inline\"\nevaluator = {command = \"CENTER=b=-3 sh " +
            kQuadratic +
            "\", timeout_s = 5}\nperformance = {weights = {rms = 1.0, me = "
            "0.0, st = 0.0}}\n[parameters]\nb = 1.0\n");
  const Json doc = LearnJson("--region inline.toml --db k.sqlite");
  EXPECT_NEAR(doc["optimal"]["params"]["b"].get<double>(), -3.0, 1e-3);
}

TEST_F(OwnSystem, AnUnknownKeyIsReportedBeforeAMissingOne) {
  Write("typo.toml",
        "name = \"typo\"\n[parameters]\nkp = 1.0\n[evaluator]\ncomand = "
        "\"true\"\n");
  Result r = Run("learn --region typo.toml --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown key 'evaluator.comand'"));
  Write("weight.toml",
        "name = \"w\"\n[parameters]\nkp = 1.0\n[evaluator]\ncommand = "
        "\"true\"\n[performance.weights]\nme = -1.0\n");
  r = Run("learn --region weight.toml --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("performance.weights.me"));
  Write("table.toml",
        "name = \"t\"\n[parameters]\nkp = {initial = 1.0, lowr = 0.1}\n"
        "[evaluator]\ncommand = \"true\"\n");
  r = Run("learn --region table.toml --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown key 'parameters.kp.lowr'"));
  Write("order.toml",
        "name = \"o\"\n[parameters]\nkp = {initial = 5.0, lower = 0.1, upper "
        "= 3.0}\n[evaluator]\ncommand = \"true\"\n");
  r = Run("learn --region order.toml --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("order.toml:3:"));
  EXPECT_THAT(r.err, HasSubstr("within [lower, upper]"));
  Write("strategy.toml",
        "name = \"s\"\n[parameters]\nkp = 1.0\n[evaluator]\ncommand = "
        "\"true\"\n[search]\nstrategy = \"annealing\"\n");
  r = Run("learn --region strategy.toml --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("strategy.toml:7:"));
  EXPECT_THAT(r.err, HasSubstr("must be \"gao\", \"parabolic\" or \"model\""));
  // Restarts are the model strategy's: with another, in the file or on the
  // command line, a usage error that names the key.
  Write("restarts.toml",
        "name = \"s\"\n[parameters]\nkp = 1.0\n[evaluator]\ncommand = "
        "\"true\"\n[search]\nstrategy = \"gao\"\nrestarts = 2\n");
  r = Run("learn --region restarts.toml --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("restarts.toml:8:"));
  EXPECT_THAT(r.err, HasSubstr("'search.restarts' applies to the \"model\" "
                               "strategy only, not \"gao\""));
  r = Run("learn --strategy parabolic --restarts 1 --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("restarts apply to the model strategy only"));
  EXPECT_FALSE(fs::exists(dir_ / "k.sqlite"));
}

// The value after "=" in the --help line of `option`.
std::string HelpDefault(const std::string& help, const std::string& option) {
  std::istringstream lines(help);
  for (std::string line; std::getline(lines, line);) {
    if (line.find("  " + option + " ") != 0) continue;
    std::smatch m;
    if (std::regex_search(line, m, std::regex("=([^\\s]+)"))) return m[1];
  }
  return "nan";
}

TEST_F(OwnSystem, EveryHelpDefaultIsTheCodesDefault) {
  const adaptune::ilc::IlcOptions ilc;
  const std::string ilc_help = Run("ilc --help").out;
  for (const auto& [option, value] :
       std::vector<std::pair<std::string, double>>{
           {"--small-step", ilc.small_step},
           {"--rho", ilc.rho},
           {"--tol", ilc.tolerance},
           {"--cond-limit", ilc.condition_limit},
           {"--gain", ilc.gain},
           {"--reps", ilc.max_repetitions}}) {
    EXPECT_DOUBLE_EQ(std::stod(HelpDefault(ilc_help, option)), value) << option;
  }
  const adaptune::engine::HookeJeevesOptions search;
  const std::string learn_help = Run("learn --help").out;
  for (const auto& [option, value] :
       std::vector<std::pair<std::string, double>>{
           {"--max-evals", search.max_evaluations},
           {"--initial-step", search.initial_step},
           {"--pi-tolerance", search.pi_tolerance},
           {"--step-tolerance", search.step_tolerance},
           {"--restarts", search.restarts}}) {
    EXPECT_DOUBLE_EQ(std::stod(HelpDefault(learn_help, option)), value)
        << option;
  }
  EXPECT_EQ(HelpDefault(learn_help, "--strategy"), search.strategy);
  // No default is written by hand into a help text, where it could drift.
  for (const char* command : {"simulate", "learn", "supervise", "mnmv", "ilc",
                              "query", "test-rules"}) {
    EXPECT_THAT(Run(std::string(command) + " --help").out,
                Not(::testing::ContainsRegex("\\(default [0-9]")))
        << command;
  }
}

TEST_F(OwnSystem, GaosNumbersStandOnlyBesideGaosExperiment) {
  EXPECT_THAT(Run("simulate").out, HasSubstr("Gao Table 1"));
  EXPECT_THAT(Run("simulate --set sigma1=0.4").out,
              Not(HasSubstr("Gao Table 1")));
  EXPECT_THAT(Run("simulate --method cvode").out,
              Not(HasSubstr("Gao Table 1")));
  EXPECT_EQ(Run("simulate --set sigma1=-0.1").status, 2);  // below lower = 0
}

// ---- Plots
// -------------------------------------------------------------------

TEST_F(OwnSystem, EveryPlotKindGoesIntoAReportAsItIs) {
  ASSERT_EQ(Run("simulate --plot sim.svg").status, 0);
  adaptune::test::ExpectReportReady(Slurp(dir_ / "sim.svg"));
  ASSERT_EQ(Run("learn --max-evals 40 --db k.sqlite --plot learn.svg").status,
            0);
  adaptune::test::ExpectReportReady(Slurp(dir_ / "learn.svg"));
  ASSERT_EQ(Run("learn --scenario builtin --max-evals 20 --db k.sqlite").status,
            0);
  ASSERT_EQ(Run("supervise --db k.sqlite --plot supervise.svg").status, 0);
  const std::string supervise = Slurp(dir_ / "supervise.svg");
  adaptune::test::ExpectReportReady(supervise);
  EXPECT_THAT(supervise, HasSubstr(">slew-mode2-vibration<"));  // named
  EXPECT_EQ(adaptune::test::ParseSvg(supervise).plot_areas.size(), 6u);
  ASSERT_EQ(Run("mnmv --frequency-data " + std::string(EXAMPLES_DIR) +
                "/mnmv-closed-loop.json --optimise-phi --plot mnmv.svg")
                .status,
            0);
  adaptune::test::ExpectReportReady(Slurp(dir_ / "mnmv.svg"));
  ASSERT_EQ(Run("ilc --plot ilc.svg").status, 0);
  adaptune::test::ExpectReportReady(Slurp(dir_ / "ilc.svg"), /*x_axes=*/2);
}

}  // namespace
