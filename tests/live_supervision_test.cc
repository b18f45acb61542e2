// `adaptune supervise --process`: the online supervisor beside a loop that
// runs in another process (tests/live_loop.cc), over the JSON-lines protocol
// of engine/live_supervision.h.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "test_utilities/cli_fixture.h"

namespace {

using adaptune::test::Cli;
using adaptune::test::Result;
using ::testing::HasSubstr;
using Json = nlohmann::json;

const std::string kLoop = LIVE_LOOP;

class LiveSupervision : public Cli {
 protected:
  void SetUp() override {
    Cli::SetUp();
    ASSERT_EQ(Run("learn --scenario builtin").status, 0);
  }
  Result Live(const std::string& loop_args, const std::string& extra = "") {
    return Run("supervise --process '" + kLoop + " " + loop_args + "' " +
               extra);
  }
};

TEST_F(LiveSupervision, ALoopElsewhereIsSupervisedAsTheInProcessOne) {
  const Result in_process = Run("supervise --json");
  ASSERT_EQ(in_process.status, 0) << in_process.err;
  const Json expected = Json::parse(in_process.out);
  const Result live = Live("--pi-file pi.json", "--json");
  ASSERT_EQ(live.status, 0) << live.err;
  const Json doc = Json::parse(live.out);
  EXPECT_EQ(doc["status"], "finished");
  EXPECT_EQ(doc["windows"], 48);
  EXPECT_THAT(doc["message"].get<std::string>(),
              HasSubstr("closed its output after 48 windows"));
  // The same decisions, at the same windows ...
  ASSERT_EQ(doc["decisions"].size(), expected["decisions"].size());
  for (size_t i = 0; i < doc["decisions"].size(); ++i) {
    EXPECT_EQ(doc["decisions"][i]["window"],
              expected["decisions"][i]["window"]);
    EXPECT_EQ(doc["decisions"][i]["region"],
              expected["decisions"][i]["region"]);
    EXPECT_EQ(doc["decisions"][i]["how"], expected["decisions"][i]["how"]);
  }
  // ... so the loop's own PI is the in-process supervised one, below fixed S.
  const double pi = Json::parse(adaptune::test::Slurp(dir_ / "pi.json"));
  EXPECT_NEAR(pi, expected["pi_supervised"].get<double>(), 1e-12);
  EXPECT_LT(pi, expected["pi_fixed"].get<double>());
  // The supervision is a session; every window a journaled trial with its
  // answer.
  const Json trials =
      Json::parse(Run("query trials " +
                      std::to_string(doc["session"].get<int>()) + " --json")
                      .out);
  ASSERT_EQ(trials.size(), 48u);
  EXPECT_TRUE(trials[0]["detail"]["answer"]["params"].contains("sigma1"));
  const Json sessions = Json::parse(Run("query sessions --json").out);
  EXPECT_EQ(sessions.back()["learner"], "supervisor");
  EXPECT_EQ(sessions.back()["status"], "finished");
}

TEST_F(LiveSupervision, EveryProtocolFaultEndsTheSupervisionWithItsReason) {
  const std::pair<const char*, const char*> faults[] = {
      {"exit", "exit status 3"},
      {"half", "after half a line"},
      {"notjson", "not a JSON object"},
      {"nan", "not a JSON object"},
      {"missing", "has no \"st\""},
      {"older", "is not after the last window"},
      {"timeout", "1 s"},
  };
  for (const auto& [fault, reason] : faults) {
    SCOPED_TRACE(fault);
    const Result r =
        Live(std::string("--fault ") + fault, "--timeout 1 --json");
    EXPECT_EQ(r.status, 1) << r.err;
    const Json doc = Json::parse(r.out);
    EXPECT_EQ(doc["status"], "failed");
    EXPECT_THAT(doc["message"].get<std::string>(), HasSubstr(reason));
    EXPECT_THAT(r.err, HasSubstr(reason));
    EXPECT_EQ(doc["windows"], 2);  // the windows answered before it stay
    const Json trials =
        Json::parse(Run("query trials " +
                        std::to_string(doc["session"].get<int>()) + " --json")
                        .out);
    EXPECT_EQ(trials.size(), 2u);
  }
  const Json sessions = Json::parse(Run("query sessions --json").out);
  EXPECT_EQ(sessions.back()["status"], "failed");
}

TEST_F(LiveSupervision, AnUnknownStartRegionIsBadUsage) {
  const Result r = Live("", "--region nowhere");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("--region: no region named 'nowhere'"));
}

}  // namespace
