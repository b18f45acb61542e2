// Campaigns (`adaptune campaign`, docs/campaign.md) through the program as a
// user runs them: the frames equal one `learn` per region, whatever the number
// of workers; a rerun skips what is learned; a worker killed with SIGKILL
// loses nothing; bad campaigns write nothing.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <string>

#include "test_utilities/cli_fixture.h"

namespace {

using adaptune::test::Cli;
using adaptune::test::Result;
using ::testing::HasSubstr;
using Json = nlohmann::json;

const std::string kExamples = EXAMPLES_DIR;

class Campaign : public Cli {
 protected:
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  Json RunJson(const std::string& args, int expect = 0) {
    const Result r = Run(args + " --json");
    EXPECT_EQ(r.status, expect) << r.err;
    return r.out.empty() ? Json() : Json::parse(r.out);
  }
  // region name -> (S_opt, PI at S_opt) of a campaign's JSON document.
  static std::map<std::string, std::pair<Json, double>> Frames(
      const Json& doc) {
    std::map<std::string, std::pair<Json, double>> out;
    for (const auto& r : doc["regions"])
      out[r["region"]] = {r["optimal"]["params"],
                          r["optimal"]["pi"].get<double>()};
    return out;
  }
};

const char* kFopdtGrid =
    "name = \"fam\"\n"
    "base = \"" EXAMPLES_DIR
    "/fopdt-pid.toml\"\n"
    "[grid]\n"
    "\"plant.delay\" = [1.0, 2.0]\n"
    "\"plant.den[0]\" = [8.0, 12.0]\n";

TEST_F(Campaign, TheFramesAreThoseOfOneLearnPerRegionWithOneOrTwoWorkers) {
  Write("c.toml", kFopdtGrid);
  const Json one = RunJson("campaign c.toml --db one.sqlite --plot s.svg");
  const Json two = RunJson("campaign c.toml --db two.sqlite --jobs 2");
  ASSERT_EQ(one["regions"].size(), 4u);
  const auto a = Frames(one), b = Frames(two);
  ASSERT_EQ(a.size(), 4u);
  EXPECT_EQ(a, b);
  // Region g1-0 is delay 2.0 (the second value of the first key) and den[0]
  // 8.0: the example file with those two numbers changed, learned alone.
  std::ifstream in(kExamples + "/fopdt-pid.toml");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  text = std::regex_replace(text, std::regex("den = \\[10\\.0"), "den = [8.0");
  text = std::regex_replace(text, std::regex("name = \"fopdt-pid\""),
                            "name = \"alone\"");
  Write("alone.toml", text);  // delay = 2.0 as in the example
  const Json alone = RunJson("learn --region alone.toml --db alone.sqlite");
  EXPECT_EQ(alone["optimal"]["params"], a.at("fam-g1-0").first);
  EXPECT_NEAR(alone["optimal"]["pi"].get<double>(), a.at("fam-g1-0").second,
              1e-12);
  for (const auto& r : one["regions"]) EXPECT_EQ(r["status"], "learned");
  // The gain schedule: a panel per tuned gain and one for the PI, against the
  // first varied key.
  std::ifstream svg(dir_ / "s.svg");
  const std::string plot((std::istreambuf_iterator<char>(svg)), {});
  EXPECT_THAT(plot, HasSubstr("<svg"));
  EXPECT_THAT(plot, HasSubstr(">kp<"));
  EXPECT_THAT(plot, HasSubstr(">ki<"));
  EXPECT_THAT(plot, HasSubstr(">plant.delay<"));
  EXPECT_EQ(one["regions"][2]["keys"]["plant.delay"], 2.0);
  EXPECT_EQ(one["regions"][2]["keys"]["plant.den[0]"], 8.0);
}

TEST_F(Campaign, ARerunSkipsWhatIsLearnedAndForceRelearns) {
  Write("c.toml", kFopdtGrid);
  const Json first = RunJson("campaign c.toml --db k.sqlite");
  const Json again = RunJson("campaign c.toml --db k.sqlite");
  for (const auto& r : again["regions"]) EXPECT_EQ(r["status"], "skipped");
  EXPECT_EQ(Frames(again), Frames(first));
  const Json forced = RunJson("campaign c.toml --db k.sqlite --force --jobs 2");
  for (const auto& r : forced["regions"]) EXPECT_EQ(r["status"], "learned");
  EXPECT_EQ(Frames(forced), Frames(first));
  const Json sessions =
      Json::parse(Run("query sessions --db k.sqlite --json").out);
  EXPECT_EQ(sessions.size(), 8u);
  const Json status = RunJson("campaign c.toml --db k.sqlite --status");
  for (const auto& r : status["regions"]) EXPECT_EQ(r["status"], "done");
}

TEST_F(Campaign, ListsAndSamplesAreNamedAndDrawnFromTheFileAlone) {
  Write("c.toml",
        "name = \"mc\"\n"
        "base = \"" EXAMPLES_DIR
        "/fopdt-pid.toml\"\n"
        "[search]\nmax_evals = 30\n"
        "[[variations]]\nname = \"slow\"\nset = {\"plant.den[0]\" = 20.0}\n"
        "[[variations]]\nset = {\"reference.omega\" = 1.5}\n"
        "[monte_carlo]\ncount = 3\nseed = 11\n"
        "[monte_carlo.keys]\n"
        "\"plant.den[0]\" = {distribution = \"log-uniform\", low = 8.0, high = "
        "12.0}\n"
        "\"plant.num[0]\" = {distribution = \"normal\", mean = 1.0, std = "
        "0.1}\n");
  const Json a = RunJson("campaign c.toml --db a.sqlite --status");
  const Json b = RunJson("campaign c.toml --db b.sqlite --status");
  std::vector<std::string> names;
  for (const auto& r : a["regions"]) names.push_back(r["region"]);
  EXPECT_THAT(names, ::testing::ElementsAre("mc-slow", "mc-l2", "mc-mc1",
                                            "mc-mc2", "mc-mc3"));
  EXPECT_EQ(a["regions"], b["regions"]);  // the same samples from the same seed
  for (int i = 2; i < 5; ++i) {
    const double den = a["regions"][i]["keys"]["plant.den[0]"];
    EXPECT_GE(den, 8.0);
    EXPECT_LT(den, 12.0);
  }
  EXPECT_NE(a["regions"][2]["keys"], a["regions"][3]["keys"]);
  // The campaign's [search] reaches each region: a budget of 30.
  const Json learned = RunJson("campaign c.toml --db a.sqlite", 0);
  for (const auto& r : learned["regions"])
    EXPECT_LE(r["evaluations"].get<int>(), 30);
}

TEST_F(Campaign, BadCampaignsAreExit2NamingTheKeyAndWriteNothing) {
  const std::string base = "base = \"" + kExamples + "/fopdt-pid.toml\"\n";
  const struct {
    std::string text, says;
  } cases[] = {
      {"name = \"x\"\n" + base + "[grid]\n\"plant.dely\" = [1.0]\n",
       "plant.dely"},
      {"name = \"x\"\n" + base + "[grid]\n\"plant.den[5]\" = [1.0]\n",
       "has 2 entries"},
      {"name = \"x\"\n" + base + "[grid]\n\"plant.kind\" = [1.0]\n",
       "not a number"},
      {"name = \"x\"\n" + base + "[grid]\n\"plant.delay\" = []\n",
       "non-empty array"},
      {"name = \"x\"\n" + base +
           "colour = 1\n[grid]\n\"plant.delay\" = [1.0]\n",
       "colour"},
      {"name = \"x\"\n" + base + "[grid]\n\"plant.delay\" = [1.05]\n",
       "whole number of controller samples"},
      {"name = \"x\"\n" + base +
           "[monte_carlo]\ncount = 2\nseed = 1\n[monte_carlo.keys]\n"
           "\"plant.delay\" = {distribution = \"cauchy\"}\n",
       "uniform, normal or log-uniform"},
      {"name = \"x\"\n" + base, "no regions"},
      {base + "[grid]\n\"plant.delay\" = [1.0]\n", "'name'"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    Write("bad.toml", c.text);
    const Result r = Run("campaign bad.toml --db never.sqlite");
    EXPECT_EQ(r.status, 2);
    EXPECT_THAT(r.err, HasSubstr(c.says));
    EXPECT_THAT(r.err, HasSubstr("bad.toml"));
    EXPECT_FALSE(std::filesystem::exists(dir_ / "never.sqlite"));
  }
  // A region of the same name with another definition: nothing is learned.
  Write("c.toml", kFopdtGrid);
  ASSERT_EQ(Run("campaign c.toml --db k.sqlite").status, 0);
  std::string moved = kFopdtGrid;
  moved.replace(moved.find("[1.0, 2.0]"), 10, "[1.0, 3.0]");  // g1-*: delay 3
  Write("c.toml", moved);
  const Result clash = Run("campaign c.toml --db k.sqlite");
  EXPECT_EQ(clash.status, 2);
  EXPECT_THAT(clash.err, HasSubstr("another definition"));
  EXPECT_EQ(Json::parse(Run("query sessions --db k.sqlite --json").out).size(),
            4u);
}

// A worker killed with SIGKILL mid-session (the built-in antenna, about a
// third of a second a region): the rerun resumes its region from the journal,
// every region ends learned, the resumed session's trials are each journaled
// once, and every frame equals an uninterrupted campaign's.
TEST_F(Campaign, AKilledWorkerLosesNothing) {
  Write("c.toml",
        "name = \"ant\"\nbase = \"builtin\"\n[grid]\n"
        "\"plant.modes[0].frequency\" = [1.1, 1.2, 1.3, 1.4]\n"
#ifdef ADAPTUNE_CHECKING_BUILD
        // The sanitizers make a session some twenty times slower: shorter
        // sessions, the same kill between journaled trials.
        "[search]\nmax_evals = 120\n"
#endif
  );
  const Json whole = RunJson("campaign c.toml --db whole.sqlite");
  // Both workers are killed once one region is learned and a session is
  // running (a kill between two sessions would interrupt nothing).
  const Result killed = Shell(
      "\"$ADAPTUNE\" campaign c.toml --db k.sqlite --jobs 2 >/dev/null 2>&1 &\n"
      "parent=$!\n"
      "for i in $(seq 200); do\n"
      "  s=$(\"$ADAPTUNE\" query sessions --db k.sqlite --json 2>/dev/null)\n"
      "  if echo \"$s\" | grep -q '\"finished\"' && echo \"$s\" | grep -q "
      "'\"running\"'; then break; fi\n"
      "  sleep 0.02\n"
      "done\n"
      "kill -9 $(cat /proc/$parent/task/$parent/children)\n"
      "wait $parent\n"
      "echo \"campaign exit $?\"\n");
  ASSERT_THAT(killed.out, HasSubstr("campaign exit 1")) << killed.err;
  const Json status = RunJson("campaign c.toml --db k.sqlite --status");
  std::map<std::string, int> interrupted;  // region -> its session
  for (const auto& r : status["regions"])
    if (r["status"] == "interrupted") interrupted[r["region"]] = r["session"];
  ASSERT_GE(interrupted.size(), 1u) << status.dump(1);
  const Json rerun = RunJson("campaign c.toml --db k.sqlite");
  for (const auto& r : rerun["regions"]) {
    EXPECT_TRUE(r["status"] == "skipped" || r["status"] == "learned" ||
                r["status"] == "resumed" || r["status"] == "partial")
        << r.dump();
    // An interrupted region goes on in its own session, from its journal.
    if (interrupted.count(r["region"])) {
      EXPECT_EQ(r["session"].get<int>(), interrupted[r["region"]]) << r.dump();
    }
    const Json trials = Json::parse(
        Run("query trials " + std::to_string(r["session"].get<int>()) +
            " --db k.sqlite --json")
            .out);
    std::set<int> seqs;
    for (const auto& t : trials) seqs.insert(t["seq"].get<int>());
    EXPECT_EQ(seqs.size(), trials.size());                       // none twice
    EXPECT_EQ(*seqs.rbegin(), static_cast<int>(trials.size()));  // none lost
  }
  EXPECT_EQ(Frames(rerun), Frames(whole));
}

}  // namespace
