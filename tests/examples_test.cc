// The shipped examples of plants and controllers (examples/, docs/plants.md),
// learned end to end through the program as a user runs them.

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

const std::string kExamples = EXAMPLES_DIR;

class Examples : public Cli {
 protected:
  Json Learn(const std::string& example, const std::string& extra = "") {
    const Result r = Run("learn --region " + kExamples + "/" + example +
                         " --db k.sqlite --json " + extra);
    EXPECT_EQ(r.status, 0) << r.err;
    return Json::parse(r.out);
  }
};

TEST_F(Examples, LearningImprovesEveryPlantAndControllerExample) {
  // A little learning must beat each example's published or classical start.
  struct Case {
    const char* file;
    double at_most;  // the learned PI over the starting one
  } cases[] = {{"fopdt-pid.toml", 0.99},          // SIMC start
               {"high-order-lag-pid.toml", 0.9},  // Ziegler-Nichols start
               {"wood-berry-pi.toml", 0.8},       // BLT start
               {"dc-motor-mrac.toml", 0.95},
               {"two-zone-mrac.toml", 0.99}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.file);
    const Json doc = Learn(c.file, "--max-evals 300");
    ASSERT_TRUE(doc["optimal"].is_object());
    EXPECT_LT(doc["optimal"]["pi"].get<double>(),
              c.at_most * doc["initial"]["pi"].get<double>());
  }
}

TEST_F(Examples, ThePidTunesOnlyTheGainsItLists) {
  const Json doc = Learn("fopdt-pid.toml");
  EXPECT_TRUE(doc["optimal"]["params"].contains("kp"));
  EXPECT_TRUE(doc["optimal"]["params"].contains("ki"));
  EXPECT_FALSE(doc["optimal"]["params"].contains("kd"));  // not in `tuned`
}

TEST_F(Examples, TheWoodBerryColumnPrintsBothOutputsAndInputs) {
  const Result r = Run("simulate --region " + kExamples +
                       "/wood-berry-pi.toml --trace t.csv --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string csv = adaptune::test::Slurp(dir_ / "t.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "t,y_p_1,y_p_2,y_m_1,y_m_2,e_y_1,e_y_2,u_p_1,u_p_2");
  const Json doc = Json::parse(r.out);
  EXPECT_EQ(doc["params"].size(), 6u);
}

TEST_F(Examples, AScenarioOnAStateSpaceRegionIsLearnedAndSupervised) {
  const std::string scenario = kExamples + "/dc-motor-scenario.toml";
  Result r = Run("learn --scenario " + scenario + " --db k.sqlite --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Json::parse(r.out)["regions"].size(), 4u);
  r = Run("supervise --scenario " + scenario + " --db k.sqlite --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const Json doc = Json::parse(r.out);
  EXPECT_LT(doc["pi_supervised"].get<double>(), doc["pi_fixed"].get<double>());
  // The last segment's own plant (a heavier load) is in effect: with S fixed
  // its windows score worse than the nominal motor's, and the supervisor
  // does better there with its frame.
  ASSERT_EQ(doc["segments"].size(), 4u);
  const Json& nominal = doc["segments"][0];
  const Json& heavy = doc["segments"][3];
  EXPECT_EQ(heavy["region"], "motor-heavy");
  EXPECT_GT(heavy["pi_fixed"].get<double>(),
            1.2 * nominal["pi_fixed"].get<double>());
  EXPECT_LT(heavy["pi_supervised"].get<double>(),
            heavy["pi_fixed"].get<double>());
  r = Run("supervise --scenario " + scenario + " --db k.sqlite --plot s.svg");
  EXPECT_EQ(r.status, 0) << r.err;
}

}  // namespace
