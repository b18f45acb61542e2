// The adaptune program as a user meets it: exit codes, the JSON document, the
// files it writes.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_utilities/cli_fixture.h"

namespace {

using adaptune::test::Cli;
using adaptune::test::Result;
using adaptune::test::Slurp;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

TEST_F(Cli, SimulateJsonIsOneDocumentWithTheDocumentedFields) {
  const Result r = Run("simulate --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc =
      nlohmann::json::parse(r.out);  // throws if stdout holds anything else
  for (const char* key : {"params", "rms", "me", "st", "pi", "settled"})
    EXPECT_TRUE(doc.contains(key)) << key;
  for (const char* p : {"sigma1", "sigma2", "L", "Ltilde"})
    EXPECT_TRUE(doc["params"].contains(p)) << p;
  EXPECT_DOUBLE_EQ(doc["params"]["sigma2"].get<double>(), 6.0);
  EXPECT_TRUE(doc["settled"].get<bool>());
  const double pi = doc["pi"].get<double>();
  EXPECT_NEAR(pi,
              100 * doc["rms"].get<double>() + 10 * doc["me"].get<double>() +
                  0.1 * doc["st"].get<double>(),
              1e-9);
}

TEST_F(Cli, TheOpenLoopIsChargedTheHorizon) {
  const Result r = Run("simulate --open-loop --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_FALSE(doc["settled"].get<bool>());
  EXPECT_DOUBLE_EQ(doc["st"].get<double>(), 24.5);
}

TEST_F(Cli, ADivergingRunIsAnOutcomeWithNullMetrics) {
  const Result r = Run("simulate --set L=1e7,Ltilde=1e7 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_TRUE(doc["rms"].is_null());
  EXPECT_TRUE(doc["pi"].is_null());
  EXPECT_TRUE(doc["st"].is_null());
  EXPECT_EQ(doc["status"], "diverged");
  EXPECT_DOUBLE_EQ(doc["params"]["L"].get<double>(), 1e7);
}

TEST_F(Cli, SetOverridesParameters) {
  const Result a = Run("simulate --json");
  const Result b = Run("simulate --set sigma1=0.1,L=80 --json");
  ASSERT_EQ(b.status, 0) << b.err;
  const auto da = nlohmann::json::parse(a.out),
             db = nlohmann::json::parse(b.out);
  EXPECT_DOUBLE_EQ(db["params"]["sigma1"].get<double>(), 0.1);
  EXPECT_DOUBLE_EQ(db["params"]["L"].get<double>(), 80.0);
  EXPECT_NE(da["pi"].get<double>(), db["pi"].get<double>());
}

TEST_F(Cli, ThePrintedRegionReadsBackToTheSameResult) {
  ASSERT_EQ(Run("simulate --print-region").status, 0);
  std::ofstream(dir_ / "region.toml") << Slurp(dir_ / "stdout");
  const Result builtin = Run("simulate --json");
  const Result file = Run("simulate --region region.toml --json");
  ASSERT_EQ(file.status, 0) << file.err;
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(builtin.out)["pi"].get<double>(),
                   nlohmann::json::parse(file.out)["pi"].get<double>());
}

TEST_F(Cli, BadInputExitsWithStatusTwoNamingWhatIsWrong) {
  std::ofstream(dir_ / "bad.toml")
      << "name = \"x\"\n[parameters]\nsigma3 = 1.0\n";
  Result r = Run("simulate --region bad.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.toml:3:"));
  EXPECT_THAT(r.err, HasSubstr("parameters.sigma3"));
  EXPECT_TRUE(r.out.empty());

  r = Run("simulate --set sigma3=1");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("sigma3"));
  r = Run("simulate --set L=fast");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("'L'"));
  r = Run("simulate --region missing.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("missing.toml"));
  r = Run("simulate --method euler");
  EXPECT_EQ(r.status, 2);
  r = Run("");
  EXPECT_EQ(r.status, 2);
}

TEST_F(Cli, ANumberThatMustBePositiveIsRefusedNamingTheOption) {
  for (const char* bad : {"0", "-1", "nan", "inf", "1e999", "fast"}) {
    for (const std::string& command :
         {std::string("learn --initial-step "), std::string("ilc --horizon "),
          std::string("simulate --horizon ")}) {
      const Result r = Run(command + bad);
      EXPECT_EQ(r.status, 2) << command << bad;
      const std::string option = command.substr(command.find("--"));
      EXPECT_THAT(r.err, HasSubstr(option.substr(0, option.size() - 1) + ": " +
                                   bad + " is not a positive finite number"))
          << command << bad;
    }
  }
  EXPECT_FALSE(fs::exists(dir_ / "adaptune.sqlite"));
}

TEST_F(Cli, AnOutputIntoAMissingFolderIsBadUsageAndWritesNothing) {
  const Result r = Run("simulate --trace nowhere/trace.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("--trace"));
  EXPECT_FALSE(fs::exists(dir_ / "nowhere"));
}

TEST_F(Cli, TraceAndPlotFilesAreWritten) {
  const Result r = Run("simulate --trace trace.csv --plot response.svg");
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream csv(dir_ / "trace.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("t,y_p,y_m,e_y,u_p,deflection,KI_e_y", 0), 0u)
      << header;
  int rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_EQ(rows, 2451);  // 24.5 s at 10 ms, both ends
  const std::string svg = Slurp(dir_ / "response.svg");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_THAT(svg, HasSubstr("</svg>"));
  EXPECT_THAT(svg, HasSubstr("class=\"series\""));
}

TEST_F(Cli, TheDatabaseOptionIsAcceptedBeforeOrAfterTheSubcommand) {
  EXPECT_EQ(Run("--db k.sqlite simulate --json").status, 0);
  EXPECT_EQ(Run("simulate --db k.sqlite --json").status, 0);
  EXPECT_FALSE(fs::exists(
      dir_ / "k.sqlite"));  // simulate writes nothing to the database
}

// An export document as another machine would write it: one region, one frame
// with Gao et al.'s Table 2 as its sensitivity table.
const char* kExport = R"({
  "format": "adaptune-knowledge", "version": 1, "source": "elsewhere.sqlite",
  "regions": [{"name": "antenne \u00e9t\u00e9; DROP TABLE frames", "plant": "antenna", "disturbance": "none",
               "reference": {"order": 2, "omega": 1.3, "zeta": 1.0}, "description": "imported",
               "definition": "name = \"x\"\n"}],
  "frames": [{"id": 7, "region": "antenne \u00e9t\u00e9; DROP TABLE frames", "learner": "hooke-jeeves",
              "status": "finished", "evaluations": 40,
              "initial": {"params": {"sigma1": 0.5, "sigma2": 6.0, "L": 50, "Ltilde": 50},
                          "metrics": {"rms": 0.012, "me": 0.021, "st": 4.35, "pi": 1.82}},
              "optimal": {"params": {"sigma1": 0.061, "sigma2": 8.49, "L": 115.5, "Ltilde": 178.4},
                          "metrics": {"rms": 0.008, "me": 0.019, "st": 4.45, "pi": 1.39}},
              "sensitivity": {"sigma1": {"rms": 0.03, "me": 0.04, "st": 0.0},
                              "sigma2": {"rms": 0.01, "me": 0.08, "st": 0.0},
                              "L": {"rms": 0.10, "me": 0.26, "st": 0.01},
                              "Ltilde": {"rms": 0.17, "me": 0.25, "st": 0.05}},
              "signed_mean": {"Ltilde": {"rms": -0.17}},
              "rules": "(defrule rms-high => (tune Ltilde))\n"}]
})";

TEST_F(Cli, RecordStoresARunAsAOneTrialSessionThatQueryShows) {
  const Result run = Run("simulate --record --db k.sqlite --json");
  ASSERT_EQ(run.status, 0) << run.err;
  const auto doc = nlohmann::json::parse(run.out);
  EXPECT_EQ(doc["session"], 1);
  const Result sessions = Run("query sessions --db k.sqlite --json");
  ASSERT_EQ(sessions.status, 0) << sessions.err;
  const auto list = nlohmann::json::parse(sessions.out);
  ASSERT_EQ(list.size(), 1u);
  for (const char* key :
       {"id", "region", "learner", "status", "started", "finished"}) {
    EXPECT_TRUE(list[0].contains(key)) << key;
  }
  EXPECT_EQ(list[0]["status"], "finished");
  EXPECT_EQ(list[0]["learner"], "simulate");
  const auto trials =
      nlohmann::json::parse(Run("query trials 1 --db k.sqlite --json").out);
  ASSERT_EQ(trials.size(), 1u);
  EXPECT_DOUBLE_EQ(trials[0]["objective"].get<double>(),
                   doc["pi"].get<double>());
  EXPECT_DOUBLE_EQ(trials[0]["params"]["Ltilde"].get<double>(), 50.0);
  const auto regions =
      nlohmann::json::parse(Run("--db k.sqlite query regions --json").out);
  ASSERT_EQ(regions.size(), 1u);
  EXPECT_EQ(regions[0]["name"], "antenna-initial-deflection");
  EXPECT_TRUE(regions[0]["current_frame"].is_null());
  EXPECT_THAT(Run("query sessions --db k.sqlite").out, HasSubstr("finished"));
}

TEST_F(Cli, RunsFromDifferentStartingParametersShareTheirRegion) {
  ASSERT_EQ(Run("simulate --record --db k.sqlite").status, 0);
  const Result r = Run("simulate --record --set L=80 --db k.sqlite");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto regions =
      nlohmann::json::parse(Run("query regions --db k.sqlite --json").out);
  EXPECT_EQ(regions.size(), 1u);
  // A changed operating condition under the same name is still refused.
  ASSERT_EQ(Run("simulate --print-region > r.toml").status, 0);
  const Result changed =
      Run("simulate --region r.toml --horizon 10 --record --db k.sqlite");
  EXPECT_EQ(changed.status, 2);
  EXPECT_THAT(changed.err, HasSubstr("different definition"));
}

TEST_F(Cli, ImportedFramesAreShownLiterallyAndExportedBack) {
  std::ofstream(dir_ / "in.json") << kExport;
  const Result imported = Run("query import in.json --db k.sqlite --json");
  ASSERT_EQ(imported.status, 0) << imported.err;
  const std::string name = "antenne \xc3\xa9t\xc3\xa9; DROP TABLE frames";
  const auto frames =
      nlohmann::json::parse(Run("query frames --db k.sqlite --json").out);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0]["region"], name);
  EXPECT_DOUBLE_EQ(frames[0]["optimal_pi"].get<double>(), 1.39);
  const auto by_region = nlohmann::json::parse(
      Run("query frames --region '" + name + "' --db k.sqlite --json").out);
  EXPECT_EQ(by_region.size(), 1u);
  const auto frame =
      nlohmann::json::parse(Run("query frame 1 --db k.sqlite --json").out);
  EXPECT_DOUBLE_EQ(frame[0]["sensitivity"]["Ltilde"]["rms"].get<double>(),
                   0.17);
  EXPECT_DOUBLE_EQ(frame[0]["optimal"]["params"]["Ltilde"].get<double>(),
                   178.4);
  const auto table = nlohmann::json::parse(
      Run("query sensitivity 1 --db k.sqlite --json").out);
  EXPECT_EQ(table.size(), 12u);
  EXPECT_EQ(table[0]["id"], 1);
  const Result human = Run("query sensitivity 1 --db k.sqlite");
  EXPECT_THAT(human.out, HasSubstr("Ltilde"));
  EXPECT_THAT(human.out, HasSubstr("0.26"));
  EXPECT_THAT(Run("query rules 1 --db k.sqlite").out,
              HasSubstr("defrule rms-high"));
  const auto regions =
      nlohmann::json::parse(Run("query regions --db k.sqlite --json").out);
  EXPECT_EQ(regions[0]["name"], name);
  EXPECT_EQ(regions[0]["current_frame"], 1);
  // Export to a file and into a second database.
  ASSERT_EQ(Run("query export --db k.sqlite -o out.json").status, 0);
  const Result again = Run("query import out.json --db second.sqlite");
  ASSERT_EQ(again.status, 0) << again.err;
  const auto copy =
      nlohmann::json::parse(Run("query frame 1 --db second.sqlite --json").out);
  EXPECT_EQ(copy[0]["sensitivity"], frame[0]["sensitivity"]);
  EXPECT_EQ(copy[0]["optimal"], frame[0]["optimal"]);
}

TEST_F(Cli, ABadImportIsExitTwoAndWritesNothing) {
  auto doc = nlohmann::json::parse(kExport);
  doc["frames"][0]["sensitivity"]["L"]["me"] = -0.26;
  std::ofstream(dir_ / "bad.json") << doc.dump();
  // Into a knowledge base not there yet: none is made.
  Result r = Run("query import bad.json --db new.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.json.frames[0].sensitivity.L.me"));
  EXPECT_FALSE(fs::exists(dir_ / "new.sqlite"));
  ASSERT_EQ(Run("simulate --record --db k.sqlite").status, 0);
  r = Run("query import bad.json --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.json.frames[0].sensitivity.L.me"));
  EXPECT_EQ(nlohmann::json::parse(Run("query regions --db k.sqlite --json").out)
                .size(),
            1u);
}

TEST_F(Cli, QueriesOnBadDatabasesExitTwo) {
  Result r = Run("query sessions --db missing.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("missing.sqlite"));
  EXPECT_FALSE(fs::exists(dir_ / "missing.sqlite"));
  std::ofstream(dir_ / "notes.sqlite")
      << "not a database at all, just some text that is long enough";
  r = Run("query regions --db notes.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("notes.sqlite"));
  r = Run("simulate --record --db notes.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(Slurp(dir_ / "notes.sqlite"),
            "not a database at all, just some text that is long enough");
  fs::create_directory(dir_ / "folder");
  EXPECT_EQ(Run("query regions --db folder").status, 2);
  ASSERT_EQ(Run("simulate --record --db k.sqlite").status, 0);
  EXPECT_EQ(Run("query frame 99 --db k.sqlite").status, 2);
  EXPECT_EQ(Run("query trials 99 --db k.sqlite").status, 2);
  EXPECT_EQ(Run("query frames --region nowhere --db k.sqlite").status, 2);
  EXPECT_EQ(Run("query --db k.sqlite").status, 2);
}

TEST_F(Cli, TheDatabaseComesFromTheEnvironmentWhenNotGiven) {
  const Result r =
      Run("simulate --record >/dev/null && ADAPTUNE_DB=env.sqlite '" +
          std::string(ADAPTUNE_BINARY) + "' simulate --record");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / "adaptune.sqlite"));
  EXPECT_TRUE(fs::exists(dir_ / "env.sqlite"));
}

TEST_F(Cli, LearnImprovesTheBuiltInRegionAndStoresTheFrame) {
  const Result r = Run("learn --db k.sqlite --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  for (const char* key : {"session", "region", "frame", "evaluations",
                          "initial", "optimal", "sensitivity"}) {
    EXPECT_TRUE(doc.contains(key)) << key;
  }
  for (const char* key : {"params", "rms", "me", "st", "pi"})
    EXPECT_TRUE(doc["optimal"].contains(key)) << key;
  EXPECT_LE(doc["optimal"]["pi"].get<double>(),
            0.8 * doc["initial"]["pi"].get<double>());
  EXPECT_DOUBLE_EQ(doc["initial"]["params"]["L"].get<double>(), 50.0);
  EXPECT_TRUE(doc["sensitivity"]["Ltilde"].contains("rms"));
  const auto frame = nlohmann::json::parse(
      Run("query frame " + doc["frame"].dump() + " --db k.sqlite --json").out);
  EXPECT_EQ(frame[0]["optimal"]["params"], doc["optimal"]["params"]);
  const auto trials =
      nlohmann::json::parse(Run("query trials 1 --db k.sqlite --json").out);
  EXPECT_EQ(trials.size(),
            doc["evaluations"].get<size_t>() + doc["cached"].get<size_t>());
  const Result human = Run("learn --db k.sqlite --max-evals 20 --plot pi.svg");
  ASSERT_EQ(human.status, 0) << human.err;
  EXPECT_THAT(human.out, HasSubstr("closed loop with learning"));
  EXPECT_THAT(human.out, HasSubstr("[1.39]"));  // Gao et al. beside adaptune
  EXPECT_THAT(Slurp(dir_ / "pi.svg"), HasSubstr("best so far"));
}

TEST_F(Cli, TheParabolicStrategyLearnsAsWellWithFarFewerEvaluations) {
  const auto gao = nlohmann::json::parse(Run("learn --db a.sqlite --json").out);
  const Result r = Run("learn --strategy parabolic --db b.sqlite --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto parabolic = nlohmann::json::parse(r.out);
  EXPECT_LE(parabolic["optimal"]["pi"].get<double>(),
            0.8 * parabolic["initial"]["pi"].get<double>());
  EXPECT_LE(parabolic["optimal"]["pi"].get<double>(),
            gao["optimal"]["pi"].get<double>() * 1.01);
  EXPECT_LT(parabolic["evaluations"].get<int>(),
            gao["evaluations"].get<int>() / 2);
  const auto sessions =
      nlohmann::json::parse(Run("query sessions --db b.sqlite --json").out);
  EXPECT_EQ(sessions[0]["options"]["strategy"], "parabolic");
  EXPECT_EQ(Run("learn --strategy golden --db c.sqlite").status, 2);
}

TEST_F(Cli, ResumingAnUnknownOrFinishedSessionIsBadUsage) {
  // No knowledge base yet: refused, and none is made.
  Result missing = Run("learn --db k.sqlite --resume 7");
  EXPECT_EQ(missing.status, 2);
  EXPECT_THAT(missing.err, HasSubstr("k.sqlite: no knowledge database here"));
  EXPECT_FALSE(fs::exists(dir_ / "k.sqlite"));
  missing = Run(
      "learn --db k.sqlite --resume 7 --region " +
      (fs::path(KB_DIR).parent_path() / "examples/fopdt-pid.toml").string());
  EXPECT_EQ(missing.status, 2);
  EXPECT_FALSE(fs::exists(dir_ / "k.sqlite"));
  ASSERT_EQ(Run("learn --db k.sqlite --max-evals 5").status, 0);
  missing = Run("learn --db k.sqlite --resume 7");  // no such session
  EXPECT_EQ(missing.status, 2);
  EXPECT_THAT(missing.err, HasSubstr("no session 7"));
  // Stopped by its budget: it continues only with a larger one.
  Result r = Run("learn --db k.sqlite --resume 1");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("larger --max-evals"));
  EXPECT_EQ(Run("learn --db k.sqlite --resume 1 --max-evals 5").status, 2);
  ASSERT_EQ(Run("learn --db k.sqlite").status, 0);  // session 2 converges
  r = Run("learn --db k.sqlite --resume 2 --max-evals 1000");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("converged"));
}

std::string RigRegion(const std::string& name,
                      const std::string& command,
                      double timeout) {
  return "name = \"" + name +
         "\"\n[parameters]\nkp = 1.0\nki = 0.5\n[evaluator]\ncommand = \"" +
         command + "\"\ntimeout_s = " + std::to_string(timeout) + "\n";
}

TEST_F(Cli, AnExternalEvaluatorIsTunedEndToEnd) {
  std::ofstream(dir_ / "rig.toml") << RigRegion(
      "quadratic-rig", "sh " + std::string(EVALUATORS) + "/quadratic.sh", 5);
  const Result r = Run("learn --region rig.toml --db k.sqlite --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_NEAR(doc["optimal"]["params"]["kp"].get<double>(), 2.0, 1e-3);
  EXPECT_NEAR(doc["optimal"]["params"]["ki"].get<double>(), 1.0, 1e-3);
  // PI = 100 * 0.01 + 10 * 0.05 + 0.1 * 1 at the optimum.
  EXPECT_NEAR(doc["optimal"]["pi"].get<double>(), 1.6, 1e-4);
  EXPECT_TRUE(doc["open_loop"].is_null());
  const auto regions =
      nlohmann::json::parse(Run("query regions --db k.sqlite --json").out);
  EXPECT_EQ(regions[0]["plant"], "external");
}

TEST_F(Cli, EvaluatorFaultsAreFailedTrialsWithReasonsAndTheSessionGoesOn) {
  std::ofstream(dir_ / "flaky.toml")
      << RigRegion("flaky-rig",
                   "STATE=" + (dir_ / "state").string() + " sh " +
                       std::string(EVALUATORS) + "/flaky.sh",
                   1);
  const Result r =
      Run("learn --region flaky.toml --db k.sqlite --max-evals 20 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(
      r.err,
      HasSubstr("stderr noise 1999"));  // its standard error passes through
  const auto trials =
      nlohmann::json::parse(Run("query trials 1 --db k.sqlite --json").out);
  ASSERT_EQ(trials.size(), 20u);
  const std::map<int, std::string> expected = {
      {3, "bad_reply"},  {5, "timeout"}, {7, "exited"},
      {9, "error"},      {11, "exited"}, {13, "bad_reply"},
      {15, "bad_reply"}, {17, "ok"},     {1, "ok"}};
  for (const auto& [seq, status] : expected) {
    EXPECT_EQ(trials[seq - 1]["status"], status)
        << "trial " << seq << ": " << trials[seq - 1]["message"];
    if (status != "ok") {
      EXPECT_TRUE(trials[seq - 1]["objective"].is_null());
    }
  }
  EXPECT_EQ(trials[8]["message"], "rig interlock open");
  EXPECT_THAT(trials[10]["message"].get<std::string>(),
              HasSubstr("half a line"));
  EXPECT_THAT(trials[14]["message"].get<std::string>(), HasSubstr("\"st\""));
  const auto sessions =
      nlohmann::json::parse(Run("query sessions --db k.sqlite --json").out);
  EXPECT_EQ(sessions[0]["status"], "finished");
}

TEST_F(Cli, AnEvaluatorThatDiesAtOnceFailsTheSessionCleanly) {
  std::ofstream(dir_ / "dead.toml") << RigRegion(
      "dead-rig", "sh " + std::string(EVALUATORS) + "/exits_at_once.sh", 5);
  const Result r = Run("learn --region dead.toml --db k.sqlite");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.out, HasSubstr("starting point failed"));
  const auto sessions =
      nlohmann::json::parse(Run("query sessions --db k.sqlite --json").out);
  EXPECT_EQ(sessions[0]["status"], "failed");
  const auto trials =
      nlohmann::json::parse(Run("query trials 1 --db k.sqlite --json").out);
  EXPECT_EQ(trials[0]["status"], "exited");
}

TEST_F(Cli, AMalformedEvaluatorRegionIsExitTwoWithItsLine) {
  std::ofstream(dir_ / "bad.toml")
      << "name = \"x\"\n[parameters]\nkp = 1.0\n[evaluator]\ncommand = "
         "\"true\"\nretries = 3\n";
  Result r = Run("learn --region bad.toml --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.toml:6:"));
  EXPECT_THAT(r.err, HasSubstr("evaluator.retries"));
  std::ofstream(dir_ / "bad2.toml")
      << "name = \"x\"\n[parameters]\nkp = \"one\"\n[evaluator]\ncommand = "
         "\"true\"\n";
  r = Run("learn --region bad2.toml --db k.sqlite");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("parameters.kp"));
  EXPECT_FALSE(fs::exists(dir_ / "k.sqlite"));  // nothing written
}

TEST_F(Cli, TestRulesRunsTheProjectsRuleTests) {
  const Result r = Run("test-rules " + std::string(KB_DIR) +
                       "/tests/grows_step_tenfold_after_three_decreases.toml");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("1 passed, 0 failed"));
  std::ofstream(dir_ / "wrong.toml")
      << "rules = [\"" << KB_DIR << "/hooke_jeeves.clp\"]\n"
      << "facts = [\"(settings)\", \"(parameter (name x) (index 1) (initial "
         "1.0))\", "
         "\"(start (values 1.0))\"]\n[[expect_request]]\nvalues = [2.0]\n";
  const Result w = Run("test-rules wrong.toml");
  EXPECT_EQ(w.status, 1);
  EXPECT_THAT(w.out, HasSubstr("FAIL"));
  EXPECT_THAT(w.out, HasSubstr("0 passed, 1 failed"));
}

TEST_F(Cli, SuperviseWithoutAKnowledgeBaseSaysSoAndKeepsTheStartingS) {
  const Result r = Run("supervise --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["scenario"], "antenna-mission");
  EXPECT_EQ(doc["pi_supervised"], doc["pi_fixed"]);
  ASSERT_EQ(doc["segments"].size(), 6u);
  for (const auto& s : doc["segments"]) {
    for (const char* key :
         {"region", "start", "end", "pi_supervised", "pi_fixed"})
      EXPECT_TRUE(s.contains(key)) << key;
  }
  for (const auto& e : doc["trace"]) EXPECT_TRUE(e["change"].empty());
  EXPECT_THAT(doc["notes"].dump(),
              HasSubstr("no knowledge base at adaptune.sqlite"));
  EXPECT_FALSE(
      fs::exists(dir_ / "adaptune.sqlite"));  // supervise writes nothing
  const Result human = Run("supervise");
  EXPECT_THAT(human.err, HasSubstr("keeps the starting S"));
  // A live loop that is to start in a learned region: refused before the
  // process starts, and no knowledge base made.
  const Result live = Run("supervise --process cat --region antenna");
  EXPECT_EQ(live.status, 2);
  EXPECT_THAT(live.err, HasSubstr("--region: 'antenna' is not in "
                                  "adaptune.sqlite"));
  EXPECT_FALSE(fs::exists(dir_ / "adaptune.sqlite"));
}

TEST_F(Cli, LearnAScenarioThenSuperviseItBetterThanFixedS) {
  const Result learn = Run("learn --scenario builtin --json");
  ASSERT_EQ(learn.status, 0) << learn.err;
  const auto learned = nlohmann::json::parse(learn.out);
  ASSERT_EQ(learned["regions"].size(), 4u);  // the noisy sensor is not learned
  for (const auto& r : learned["regions"]) EXPECT_TRUE(r["learned"]) << r;
  // A second call finds every frame and learns nothing.
  const auto again =
      nlohmann::json::parse(Run("learn --scenario builtin --json").out);
  for (const auto& r : again["regions"]) EXPECT_FALSE(r["learned"]) << r;

  const Result r = Run("supervise --json --plot mission.svg");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_LT(doc["pi_supervised"].get<double>(), doc["pi_fixed"].get<double>());
  int changes = 0;
  for (const auto& e : doc["trace"]) {
    EXPECT_TRUE(e["t"].is_number());
    EXPECT_FALSE(e["rule"].get<std::string>().empty());
    if (e["change"].empty()) continue;
    ++changes;
    EXPECT_FALSE(e["facts"].empty()) << e;
    for (const auto& [name, values] : e["change"].items()) {
      ASSERT_EQ(values.size(), 2u);
      EXPECT_NE(values[0], values[1]);
    }
  }
  EXPECT_GE(changes, 4);
  EXPECT_THAT(Slurp(dir_ / "mission.svg"), HasSubstr("<svg"));
  EXPECT_THAT(doc["notes"].dump(), HasSubstr("nearest"));
  // The frames' rules are stored and shown by query.
  EXPECT_THAT(Run("query rules 1").out, HasSubstr("(defrule slew-nominal/"));
}

TEST_F(Cli, BadScenariosExitTwoAndLearnNothing) {
  std::ofstream(dir_ / "bad.toml")
      << "name = \"x\"\nduration = 12.0\n"
         "interval = 6.0\n[[segments]]\n"
         "start = 0.0\nregion = \"a\"\nspeed = 2\n";
  const Result r = Run("learn --scenario bad.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.toml:7"));
  EXPECT_EQ(Run("supervise --scenario bad.toml").status, 2);
  EXPECT_EQ(Run("supervise --scenario missing.toml").status, 2);
  // A scenario that gives a stored region other conditions learns nothing.
  ASSERT_EQ(Run("supervise --print-scenario").status, 0);
  std::string text = Run("supervise --print-scenario").out;
  std::ofstream(dir_ / "mission.toml") << text;
  const auto at = text.find("omega = 3.0");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 11, "omega = 4.0");
  std::ofstream(dir_ / "changed.toml") << text;
  ASSERT_EQ(Run("learn --scenario mission.toml --max-evals 20").status, 0);
  const auto before = Run("query sessions --json").out;
  const Result conflict = Run("learn --scenario changed.toml");
  EXPECT_EQ(conflict.status, 2);
  EXPECT_THAT(conflict.err, HasSubstr("slew-fast-reference"));
  EXPECT_EQ(Run("query sessions --json").out, before);
}

TEST_F(Cli, MnmvBoundsTheShippedExamplesAndStoresAFrame) {
  for (const char* kind : {"open-loop", "closed-loop"}) {
    const Result ex = Run(std::string("mnmv --example ") + kind);
    ASSERT_EQ(ex.status, 0) << ex.err;
    std::ofstream(dir_ / "data.json") << ex.out;
    const Result r = Run(
        "mnmv --frequency-data data.json --optimise-phi --json --plot d.svg");
    ASSERT_EQ(r.status, 0) << r.err;
    const auto doc = nlohmann::json::parse(r.out);
    ASSERT_EQ(doc["bounds"].size(), 30u);
    for (const auto& b : doc["bounds"]) {
      EXPECT_TRUE(b["omega"].is_number());
      EXPECT_LE(b["delta"].get<double>(), b["phi_zero"]["delta"].get<double>());
      EXPECT_EQ(b["blocks"].size(), 2u);
      EXPECT_LT(b["residual"].get<double>(), 1e-10);
      EXPECT_GE(b["overbound"].get<double>(),
                b["delta"].get<double>() * (1 - 1e-12));
    }
    EXPECT_TRUE(doc["frame"].is_null());
    EXPECT_THAT(Slurp(dir_ / "d.svg"), HasSubstr("<svg"));
  }
  EXPECT_FALSE(fs::exists(dir_ / "adaptune.sqlite"));
  // Storing needs a region in the knowledge base: none yet, so exit 2 and
  // nothing written.
  const Result missing = Run(
      "mnmv --frequency-data data.json --region antenna-initial-deflection");
  EXPECT_EQ(missing.status, 2);
  EXPECT_THAT(missing.err, HasSubstr("antenna-initial-deflection"));
  ASSERT_EQ(Run("simulate --record").status, 0);
  const Result stored =
      Run("mnmv --frequency-data data.json --region antenna-initial-deflection "
          "--json");
  ASSERT_EQ(stored.status, 0) << stored.err;
  const auto frame = nlohmann::json::parse(stored.out)["frame"];
  ASSERT_TRUE(frame.is_number());
  const auto frames = nlohmann::json::parse(Run("query frames --json").out);
  bool found = false;
  for (const auto& f : frames)
    found = found || (f["id"] == frame && f["learner"] == "mnmv");
  EXPECT_TRUE(found) << frames.dump();
}

TEST_F(Cli, EachLearnersKindHasItsOwnCurrentFrame) {
  // S_opt from `learn`, then uncertainty bounds for the same region: the
  // region's current S_opt frame stays the learned one (what the supervisor
  // uses), and the bounds are the current frame of their own kind.
  ASSERT_EQ(Run("learn --strategy parabolic").status, 0);
  std::ofstream(dir_ / "data.json") << Run("mnmv --example closed-loop").out;
  const Result bounds =
      Run("mnmv --frequency-data data.json --region antenna-initial-deflection "
          "--json");
  ASSERT_EQ(bounds.status, 0) << bounds.err;
  const auto mnmv_frame = nlohmann::json::parse(bounds.out)["frame"];
  const auto regions = nlohmann::json::parse(Run("query regions --json").out);
  ASSERT_EQ(regions.size(), 1u);
  EXPECT_EQ(regions[0]["current_frame"], 1);
  EXPECT_EQ(regions[0]["current_frames"]["hooke-jeeves"], 1);
  EXPECT_EQ(regions[0]["current_frames"]["mnmv"], mnmv_frame);
  EXPECT_THAT(Run("query regions").out,
              HasSubstr("hooke-jeeves:1 mnmv:" + mnmv_frame.dump()));
}

TEST_F(Cli, MnmvRejectsBadDataNamingThePath) {
  std::ofstream(dir_ / "bad.json")
      << R"({"blocks": [[1, 1]], "frequencies": [{"omega": 1}]})";
  const Result r = Run("mnmv --frequency-data bad.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.json: frequencies[0]"));
  EXPECT_EQ(Run("mnmv --frequency-data nothing.json").status, 2);
  EXPECT_EQ(Run("mnmv").status, 2);
  // A region to store into, of a knowledge base that is not there: refused,
  // and none is made.
  const Result no_base =
      Run("mnmv --frequency-data " +
          (fs::path(KB_DIR).parent_path() / "examples/mnmv-open-loop.json")
              .string() +
          " --region antenna --db none.sqlite");
  EXPECT_EQ(no_base.status, 2);
  EXPECT_THAT(no_base.err, HasSubstr("'antenna' is not in none.sqlite"));
  EXPECT_FALSE(fs::exists(dir_ / "none.sqlite"));
}

TEST_F(Cli, MnmvWorksFromAStateSpaceModelAndATimeHistory) {
  std::ofstream(dir_ / "p.toml") << Run("mnmv --example plant").out;
  std::ofstream(dir_ / "r.csv") << Run("mnmv --example time-history").out;
  const Result r =
      Run("mnmv --plant p.toml --data r.csv --optimise-phi --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  ASSERT_EQ(doc["bounds"].size(), 12u);
  for (const auto& b : doc["bounds"])
    EXPECT_LE(b["delta"].get<double>(), 0.2 + 1e-9);
  EXPECT_EQ(Run("mnmv --plant p.toml").status, 2);  // --data missing
  std::ofstream(dir_ / "bad.csv") << "t,r1,r2,u1,u2,y1\n0,1,2,3,4,5\n";
  const Result bad = Run("mnmv --plant p.toml --data bad.csv");
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, HasSubstr("bad.csv:1: missing column 'y2'"));
}

TEST_F(Cli, IlcLearnsTheLinearPlantAndStoresTheTask) {
  const Result r = Run("ilc --json --plot sse.svg");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  for (const char* key : {"method", "steps", "inputs", "outputs", "sse",
                          "rejected", "converged_at", "u"})
    EXPECT_TRUE(doc.contains(key)) << key;
  EXPECT_EQ(doc["method"], "secant");
  EXPECT_EQ(doc["steps"], 9);
  ASSERT_TRUE(doc["converged_at"].is_number());
  EXPECT_LE(doc["converged_at"].get<int>(), 10);
  EXPECT_EQ(doc["sse"].size(), doc["rejected"].size());
  EXPECT_EQ(doc["u"].size(), 9u);
  EXPECT_FALSE(fs::exists(dir_ / "adaptune.sqlite"));
  EXPECT_THAT(Slurp(dir_ / "sse.svg"), HasSubstr("<svg"));
  const Result stored =
      Run("ilc --plant pendulum --p0 model --reps 30 --store --json");
  ASSERT_EQ(stored.status, 0) << stored.err;
  const auto s = nlohmann::json::parse(stored.out);
  ASSERT_TRUE(s["frame"].is_number());
  const auto frame = nlohmann::json::parse(
      Run("query frame " + std::to_string(s["frame"].get<int>()) + " --json")
          .out);
  EXPECT_EQ(frame[0]["ilc"]["u"].size(), 9u);
  EXPECT_EQ(frame[0]["ilc"]["P"].size(), 9u);
  // The session keeps the settings that decide its repetitions.
  const Result tuned =
      Run("ilc --plant pendulum --p0 self-tuning --rls-covariance 1e4 --store "
          "--json");
  ASSERT_EQ(tuned.status, 0) << tuned.err;
  const auto sessions = nlohmann::json::parse(Run("query sessions --json").out);
  const auto& options = sessions.back()["options"];
  EXPECT_EQ(options["p0"], "self-tuning");
  EXPECT_EQ(options["p0_scale"], 0.05);
  EXPECT_EQ(options["rls_covariance"], 1e4);
  EXPECT_EQ(Run("ilc --plant crane").status, 2);
  EXPECT_EQ(Run("ilc --rho 2").status, 2);
  EXPECT_EQ(Run("ilc --cond-limit -1").status, 2);
  // P^0 identified from the first repetition: the linear plant is time
  // invariant, so its model is exact after one step.
  const Result identified = Run("ilc --p0 identified --json");
  ASSERT_EQ(identified.status, 0) << identified.err;
  EXPECT_EQ(nlohmann::json::parse(identified.out)["converged_at"], 2);
  const Result p_type = Run("ilc --p0 identified --method p-type");
  EXPECT_EQ(p_type.status, 2);
  EXPECT_THAT(p_type.err, HasSubstr("for the secant method"));
  // The self-tuning start runs repetition 0 sample by sample: a process,
  // answering whole repetitions, cannot; a covariance must be positive.
  const Result stc = Run("ilc --p0 self-tuning --process true");
  EXPECT_EQ(stc.status, 2);
  EXPECT_THAT(stc.err, HasSubstr("for the built-in plants"));
  EXPECT_EQ(Run("ilc --p0 self-tuning --rls-covariance 0").status, 2);
}

// The default P0 (auto): the linear model for the built-in plants, which
// reaches zero error (SSE 1e-20 of the start) on all three within the default
// 20 repetitions; the scaled identity, which --p0-scale asks for, does not on
// the nonlinear spring.
TEST_F(Cli, IlcConvergesOnEveryBuiltInPlantByDefault) {
  for (const char* plant : {"linear-msd", "nonlinear-msd", "pendulum"}) {
    SCOPED_TRACE(plant);
    const Result r = Run(std::string("ilc --json --plant ") + plant);
    ASSERT_EQ(r.status, 0) << r.err;
    const auto doc = nlohmann::json::parse(r.out);
    ASSERT_TRUE(doc["converged_at"].is_number()) << r.out;
    EXPECT_LE(doc["converged_at"].get<int>(), 20);
    const auto sse = doc["sse"];
    EXPECT_LE(sse.back().get<double>(), 1e-20 * sse.front().get<double>());
  }
  const Result identity =
      Run("ilc --json --plant nonlinear-msd --p0-scale 0.05");
  ASSERT_EQ(identity.status, 0) << identity.err;
  const auto doc = nlohmann::json::parse(identity.out);
  EXPECT_TRUE(doc["converged_at"].is_null());
  EXPECT_EQ(doc["sse"].size(), 21u);
}

// A MIMO rig behind the JSON-lines protocol: the learner needs no equations.
TEST_F(Cli, IlcLearnsAnExternalMimoProcess) {
  std::ofstream csv(dir_ / "track.csv");
  csv << "t,y1,y2\n";
  for (int k = 1; k <= 6; ++k)
    csv << 0.1 * k << "," << 0.1 * k << "," << -0.05 * k * k << "\n";
  csv.close();
  const std::string rig = std::string("'") + ILC_RIG + "'";
  const Result r =
      Run("ilc --process \"" + rig +
          " ok\" --inputs 2 --trajectory track.csv --json --reps 30");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["inputs"], 2);
  EXPECT_EQ(doc["outputs"], 2);
  EXPECT_EQ(doc["steps"], 6);
  ASSERT_TRUE(doc["converged_at"].is_number()) << doc["message"];
  EXPECT_LE(doc["converged_at"].get<int>(), 2 * 6 + 1);  // mp + 1
  EXPECT_EQ(doc["u"][0].size(), 2u);
  // One step cannot identify a two-input model.
  const Result two = Run("ilc --process \"" + rig +
                         " ok\" --inputs 2 --trajectory track.csv --p0 "
                         "identified");
  EXPECT_EQ(two.status, 2);
  EXPECT_THAT(two.err, HasSubstr("needs one input"));
}

// Protocol faults end the learning cleanly: exit status 1, the reason on
// standard error, the repetitions before the fault reported, nothing stored
// half-written.
TEST_F(Cli, IlcProcessFaultsEndTheLearningWithTheirReason) {
  std::ofstream csv(dir_ / "track.csv");
  csv << "t,y1,y2\n0.1,0.1,0\n0.2,0.2,0\n0.3,0.3,0\n";
  csv.close();
  const std::string rig = std::string("'") + ILC_RIG + "'";
  const std::pair<const char*, const char*> faults[] = {
      {"exit:0", "exited"},      {"half:2", "half a line"},
      {"nonjson:2", "not JSON"}, {"nan:2", "not a finite number"},
      {"shape:2", "rows"},       {"error:2", "brake engaged"},
      {"sleep:2", "timeout"}};
  for (const auto& [mode, reason] : faults) {
    const Result r = Run("ilc --process \"" + rig + " " + mode +
                         "\" --inputs 2 --trajectory track.csv --timeout 1 "
                         "--json --store");
    EXPECT_EQ(r.status, 1) << mode << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr(reason)) << mode;
    if (r.out.empty()) continue;
    const auto doc = nlohmann::json::parse(r.out);
    EXPECT_TRUE(doc["failed"].get<bool>()) << mode;
    EXPECT_TRUE(doc["converged_at"].is_null()) << mode;
  }
  // The stored sessions are whole and say they failed.
  const auto sessions = nlohmann::json::parse(Run("query sessions --json").out);
  for (const auto& s : sessions) EXPECT_EQ(s["status"], "failed") << s;
  // A flood on standard error changes nothing.
  const Result flood =
      Run("ilc --process \"" + rig +
          " flood\" --inputs 2 --trajectory track.csv --json 2>/dev/null");
  EXPECT_EQ(flood.status, 0);
}

TEST_F(Cli, HelpExitsZero) {
  EXPECT_EQ(Run("--help").status, 0);
  const Result r = Run("simulate --help");
  EXPECT_EQ(r.status, 0);
  EXPECT_THAT(r.out, HasSubstr("--print-region"));
}

}  // namespace
