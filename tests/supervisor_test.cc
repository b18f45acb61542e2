// The online supervisor: rules generated from a frame, region identification,
// and the supervised scenario against the fixed one.

#include "engine/supervisor.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>

#include "engine/clips.h"
#include "engine/learn_session.h"
#include "engine/live_supervision.h"
#include "test_utilities/supervisor_windows.h"

namespace adaptune::engine {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

// A frame with a made-up sensitivity table: rms moves most with L (raising L
// lowers it) and less with Ltilde (raising Ltilde raises it); sigma1 moves it
// too little to count; me moves only with Ltilde; st with nothing.
database::FrameRecord FixtureFrame() {
  database::FrameRecord f;
  f.id = 7;
  f.region = "fixture region";
  f.session_id = 3;
  f.learner = "hooke-jeeves";
  f.optimal_params = {
      {"sigma1", 1.0}, {"sigma2", 10.0}, {"L", 100.0}, {"Ltilde", 100.0}};
  f.optimal_metrics = {
      {"rms", 0.001}, {"me", 0.004}, {"st", 3.0}, {"pi", 0.44}};
  f.sensitivity = {{"sigma1", "rms", 0.05, 0.05, 10},
                   {"L", "rms", 0.8, -0.6, 10},
                   {"Ltilde", "rms", 0.4, 0.3, 10},
                   {"Ltilde", "me", 0.5, -0.5, 10},
                   {"L", "st", 0.0, 0.0, 10}};
  return f;
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The rules the generator writes for the fixture are the ones the project's
// rule tests (kb/tests/supervisor_*.toml) run; regenerate the file with
// ADAPTUNE_UPDATE_GOLDEN=1 after a deliberate change.
TEST(RuleGeneration, TheFixtureFramesRulesAreTheOnesTheRuleTestsLoad) {
  const std::string text =
      GenerateTuningRules(FixtureFrame(), adaptive::PerformanceWeights{});
  const std::string golden =
      std::string(ADAPTUNE_KB_DIR) + "/tests/generated/fixture-region.clp";
  if (std::getenv("ADAPTUNE_UPDATE_GOLDEN") != nullptr) {
    std::ofstream(golden) << text;
  }
  EXPECT_EQ(text, Slurp(golden));
}

TEST(RuleGeneration, ThresholdsDirectionsAndWhoGetsRules) {
  const std::string text =
      GenerateTuningRules(FixtureFrame(), adaptive::PerformanceWeights{});
  // rms: L raised (signed mean < 0), Ltilde lowered, sigma1 below the share.
  EXPECT_THAT(text,
              HasSubstr("(defrule fixture-region/rms-above-1.25x-raise-L"));
  EXPECT_THAT(text,
              HasSubstr("(defrule fixture-region/rms-above-2x-lower-Ltilde"));
  EXPECT_THAT(text, Not(HasSubstr("raise-sigma1")));
  EXPECT_THAT(text, Not(HasSubstr("lower-sigma1")));
  EXPECT_THAT(text,
              HasSubstr("(defrule fixture-region/me-above-2x-raise-Ltilde"));
  EXPECT_THAT(text, Not(HasSubstr("(defrule fixture-region/st-")));
  // Each level's band: 1.25 x 0.001 up to the next level, 2 x 0.001; the
  // highest level has no upper end. Only windows after the region's entry.
  EXPECT_THAT(text, HasSubstr("(active-region (name \"fixture region\") "
                              "(since ?s))\n  (window (index ?k) (rms "
                              "?v&:(> ?v 0.00125)))\n  (test (and (> ?k ?s) "
                              "(<= ?v 0.002)))\n"));
  EXPECT_THAT(text, HasSubstr("(me ?v&:(> ?v 0.008)))\n  (test (> ?k ?s))\n"));
  // No proposal in a direction that is tabu: raising L, lowering Ltilde.
  EXPECT_THAT(text,
              HasSubstr("rms-above-2x-raise-L\n  (active-region (name "
                        "\"fixture region\") (since ?s))\n  (window (index "
                        "?k) (rms ?v&:(> ?v 0.002)))\n  (test (> ?k ?s))\n"
                        "  (not (tabu (parameter L) (direction up) (until "
                        "?u&:(<= ?k ?u))))\n"));
  EXPECT_THAT(text, HasSubstr("(not (tabu (parameter Ltilde) (direction down) "
                              "(until ?u&:(<= ?k ?u))))"));
  // Ltilde's claim on rms is scaled by its share of L's sensitivity (0.5).
  EXPECT_THAT(text, HasSubstr("(excess (* 50.0 (- ?v 0.001)))"));
  // The text loads into CLIPS beside the supervisor's rules.
  ClipsEnvironment env;
  env.LoadFile(DefaultSupervisorRulesFile());
  EXPECT_NO_THROW(env.LoadString(text, "generated"));
}

TEST(RuleGeneration, AFrameWithoutMetricsGetsNoRules) {
  auto f = FixtureFrame();
  f.optimal_metrics = {{"rms", std::nullopt}, {"me", 0.0}, {"st", 3.0}};
  f.sensitivity.clear();
  const std::string text = GenerateTuningRules(f, {});
  EXPECT_THAT(text, Not(HasSubstr("(defrule")));
  EXPECT_THAT(text, HasSubstr("rms: no positive value at S_opt"));
  EXPECT_THAT(text, HasSubstr("st: the sensitivity table shows no parameter"));
}

TEST(Distances, DefinitionDistanceFollowsItsFormula) {
  adaptive::Scenario s = adaptive::BuiltinScenario();
  const auto nominal = adaptive::ScenarioRegion(s, 0);
  const auto fast = adaptive::ScenarioRegion(s, 1);
  const auto vibration = adaptive::ScenarioRegion(s, 2);
  const auto soft = adaptive::ScenarioRegion(s, 3);
  EXPECT_DOUBLE_EQ(DefinitionDistance(nominal, nominal), 0.0);
  EXPECT_NEAR(DefinitionDistance(nominal, fast), std::log(1.5), 1e-9);
  EXPECT_NEAR(DefinitionDistance(nominal, vibration), 2.0, 1e-9);
  // Damping ratios compare with 1e-6 added, so that an undamped mode is finite.
  EXPECT_NEAR(
      DefinitionDistance(nominal, soft),
      std::log(1 / 0.75) + 0.5 * std::log((0.005 + 1e-6) / (0.002 + 1e-6)),
      1e-9);
}

// A SISO region of a linear plant (its [plant] table's lines), under PI.
adaptive::Region LinearRegion(const std::string& plant) {
  return adaptive::ParseRegion(
      "name = \"r\"\n[plant]\n" + plant +
          "[controller]\nkind = \"pid\"\nsample_period = 0.01\n"
          "[parameters]\nkp = 1.0\nki = 0.1\nkd = 0.0\n",
      "test");
}

// Linear plants compare pole by pole and by their high-frequency gain; the
// poles and Markov parameters worked out by hand.
TEST(Distances, LinearPlantsComparePoleByPoleAndByTheirGain) {
  // The DC motor (poles 0 and -10.01, C B = 0.1) and the motor with half as
  // much inertia again (poles 0 and -6.6733, C B = 0.06667).
  const auto motor = LinearRegion(
      "kind = \"state-space\"\nA = [[0.0, 1.0], [0.0, -10.01]]\n"
      "B = [[0.0], [1.0]]\nC = [[1.0, 0.1]]\n");
  const auto heavy = LinearRegion(
      "kind = \"state-space\"\nA = [[0.0, 1.0], [0.0, -6.6733]]\n"
      "B = [[0.0], [0.6667]]\nC = [[1.0, 0.1]]\n");
  EXPECT_DOUBLE_EQ(DefinitionDistance(motor, motor), 0.0);
  EXPECT_NEAR(DefinitionDistance(motor, heavy),
              0.5 * std::log((10.01 + 1e-6) / (6.6733 + 1e-6)) +
                  std::log(0.1 / 0.06667),
              1e-9);
  EXPECT_NEAR(DefinitionDistance(heavy, motor),
              DefinitionDistance(motor, heavy), 1e-15);
  // A complex pair counts as a mode: omega 2 -> 3 at zeta 0.1, the same
  // first Markov parameter C A B = 1 (C B = 0).
  const auto slow = LinearRegion(
      "kind = \"state-space\"\nA = [[0.0, 1.0], [-4.0, -0.4]]\n"
      "B = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\n");
  const auto quick = LinearRegion(
      "kind = \"state-space\"\nA = [[0.0, 1.0], [-9.0, -0.6]]\n"
      "B = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\n");
  EXPECT_NEAR(DefinitionDistance(slow, quick),
              std::log((3.0 + 1e-6) / (2.0 + 1e-6)), 1e-9);
  // The gain another Markov parameter (C B = 0.1 against 0): 1 more.
  const auto blended = LinearRegion(
      "kind = \"state-space\"\nA = [[0.0, 1.0], [-4.0, -0.4]]\n"
      "B = [[0.0], [1.0]]\nC = [[1.0, 0.1]]\n");
  EXPECT_NEAR(DefinitionDistance(slow, blended), 1.0, 1e-12);
  // Transfer functions by their realisation: 1 / ((s + 1)(s + 2)) against
  // 1 / ((s + 2)(s + 3)), both C A B = 1.
  const auto tf12 = LinearRegion(
      "kind = \"transfer-function\"\nnum = [1.0]\nden = [1.0, 3.0, 2.0]\n");
  const auto tf23 = LinearRegion(
      "kind = \"transfer-function\"\nnum = [1.0]\nden = [1.0, 5.0, 6.0]\n");
  EXPECT_NEAR(DefinitionDistance(tf12, tf23),
              0.5 * std::log((2.0 + 1e-6) / (1.0 + 1e-6)) +
                  0.5 * std::log((3.0 + 1e-6) / (2.0 + 1e-6)),
              1e-9);
  // Another kind is far.
  EXPECT_NEAR(DefinitionDistance(tf12, slow), 10.0, 1e-12);
}

TEST(Supervisor, WithoutFramesItSaysSoAndKeepsTheStartingS) {
  const adaptive::Scenario s = adaptive::BuiltinScenario();
  const auto r = RunSupervisedScenario(s, {}, {});
  ASSERT_EQ(r.supervised.size(), r.fixed.size());
  for (size_t i = 0; i < r.supervised.size(); ++i) {
    ASSERT_TRUE(r.supervised[i].metrics);
    EXPECT_EQ(r.supervised[i].metrics->pi, r.fixed[i].metrics->pi);
  }
  for (const auto& e : r.trace) EXPECT_TRUE(e.changes.empty()) << e.rule;
  ASSERT_EQ(r.notes.size(), 1u);
  EXPECT_THAT(r.notes[0], HasSubstr("no frame"));
}

class SupervisedScenario : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    path_ = std::filesystem::temp_directory_path() /
            ("adaptune_supervisor_" + std::to_string(::getpid()) + ".sqlite");
    std::filesystem::remove(path_);
    auto kb = database::KnowledgeBase::Open(path_.string());
    scenario_ = new adaptive::Scenario(adaptive::BuiltinScenario());
    for (const auto& region : ScenarioLearningRegions(*scenario_)) {
      RunLearningSession(&kb, ScenarioProblem(*scenario_, region),
                         RegionExperimenter(region), LearnOptions{});
    }
    std::vector<std::string> notes;
    known_ = new std::vector<KnownRegion>(LoadKnownRegions(kb, &notes));
    result_ = new engine::SupervisedScenario(
        RunSupervisedScenario(*scenario_, *known_, SupervisorOptions{}));
  }
  static void TearDownTestSuite() {
    delete result_;
    delete known_;
    delete scenario_;
    std::filesystem::remove(path_);
    std::filesystem::remove(path_.string() + "-wal");
    std::filesystem::remove(path_.string() + "-shm");
  }
  static std::filesystem::path path_;
  static adaptive::Scenario* scenario_;
  static std::vector<KnownRegion>* known_;
  static engine::SupervisedScenario* result_;
};
std::filesystem::path SupervisedScenario::path_;
adaptive::Scenario* SupervisedScenario::scenario_ = nullptr;
std::vector<KnownRegion>* SupervisedScenario::known_ = nullptr;
engine::SupervisedScenario* SupervisedScenario::result_ = nullptr;

TEST_F(SupervisedScenario, EveryLearnedRegionHasAFrameWithRules) {
  ASSERT_EQ(known_->size(), 4u);
  for (const auto& k : *known_) {
    EXPECT_THAT(k.frame.rules, HasSubstr("(defrule")) << k.region.name;
    // S_opt stays in the scenario's envelope around the starting S.
    for (const auto& name : adaptive::ControllerParameters::MracNames()) {
      const double v = k.optimum.Get(name),
                   s0 = scenario_->parameters.Get(name);
      EXPECT_GE(v, s0 / scenario_->envelope * (1 - 1e-12)) << name;
      EXPECT_LE(v, s0 * scenario_->envelope * (1 + 1e-12)) << name;
    }
  }
}

TEST_F(SupervisedScenario, TheSupervisedRunBeatsTheFixedOneOverall) {
  const int n = scenario_->num_windows();
  const auto supervised = adaptive::MeanPi(result_->supervised, 0, n);
  const auto fixed = adaptive::MeanPi(result_->fixed, 0, n);
  ASSERT_TRUE(supervised && fixed);
  EXPECT_LT(*supervised, *fixed);
}

TEST_F(SupervisedScenario, EveryChangeHasTheRuleAndTheFactsThatCausedIt) {
  int changes = 0;
  for (const auto& e : result_->trace) {
    EXPECT_FALSE(e.rule.empty());
    for (const auto& c : e.changes) {
      ++changes;
      EXPECT_NE(c.old_value, c.new_value);
      // The parameter's own fact is among the facts the rule matched.
      bool parameter_fact = false;
      for (const auto& f : e.facts)
        parameter_fact = parameter_fact ||
                         f.find("(parameter (name " + c.parameter + ")") == 0;
      EXPECT_TRUE(parameter_fact) << e.rule << " changed " << c.parameter;
      EXPECT_FALSE(c.reason.empty());
    }
  }
  EXPECT_GE(changes, 4);  // at least the first S_opt
}

TEST_F(SupervisedScenario, RegionsAreAnnouncedIdentifiedOrTakenFromTheNearest) {
  const auto& d = result_->decisions;
  auto find = [&](const std::string& how, const std::string& region) {
    for (const auto& x : d)
      if (x.how == how && x.region == region) return &x;
    return static_cast<const RegionDecision*>(nullptr);
  };
  // The unannounced vibration (96 s) is identified after its first window.
  const auto* vibration = find("identified", "slew-mode2-vibration");
  ASSERT_NE(vibration, nullptr);
  EXPECT_DOUBLE_EQ(vibration->t, 102.0);
  // The noisy sensor has no frame: the nearest one is used, and said so.
  const auto* noisy = find("nearest", "slew-nominal");
  ASSERT_NE(noisy, nullptr);
  EXPECT_DOUBLE_EQ(noisy->t, 192.0);
  EXPECT_THAT(noisy->note, HasSubstr("slew-noisy-sensor"));
  // No other identification happened: announced regions stay as told.
  for (const auto& x : d) {
    if (x.how == "identified") {
      EXPECT_EQ(&x, vibration);
    }
  }
}

TEST(Distances, SameTaskSeparatesTheTaskFromTheOperatingCondition) {
  adaptive::Scenario s = adaptive::BuiltinScenario();
  const auto nominal = adaptive::ScenarioRegion(s, 0);
  // A faster reference model, a changed structure, a noisy sensor: the same
  // task (slews), another operating condition.
  for (int segment : {1, 2, 3, 4}) {
    std::string why;
    EXPECT_TRUE(SameTask(nominal, adaptive::ScenarioRegion(s, segment), &why))
        << segment << ": " << why;
  }
  // Regulation from an initial deflection is another task.
  std::string why;
  EXPECT_FALSE(SameTask(nominal, adaptive::DefaultAntennaRegion(), &why));
  EXPECT_EQ(why, "reference.command 0, not 0.1");
  // Another controller is another task.
  adaptive::Region pid = nominal;
  pid.controller.kind = "pid";
  pid.parameters = adaptive::ControllerParameters::Pid(1);
  EXPECT_FALSE(SameTask(nominal, pid, &why));
  EXPECT_THAT(why, HasSubstr("controller.kind"));
}

// The frame of the antenna's initial-deflection region, learned for real.
std::vector<KnownRegion> AntennaRegulationFrame() {
  const auto path =
      std::filesystem::temp_directory_path() /
      ("adaptune_regulation_" + std::to_string(::getpid()) + ".sqlite");
  std::filesystem::remove(path);
  std::vector<KnownRegion> known;
  {
    auto kb = database::KnowledgeBase::Open(path.string());
    const auto region = adaptive::DefaultAntennaRegion();
    RunLearningSession(&kb, RegionProblem(region), RegionExperimenter(region),
                       LearnOptions{});
    known = LoadKnownRegions(kb, nullptr);
  }
  for (const char* end : {"", "-wal", "-shm"})
    std::filesystem::remove(path.string() + end);
  return known;
}

TEST_F(SupervisedScenario, AFrameOfAnotherTaskIsNeverTakenForTheNearest) {
  // `learn` then `learn --scenario builtin`: the regulation frame is stored
  // first. The noisy-sensor segment must still take slew-nominal's frame,
  // and the mission must go exactly as without the regulation frame.
  std::vector<KnownRegion> known = AntennaRegulationFrame();
  ASSERT_EQ(known.size(), 1u);
  known.insert(known.end(), known_->begin(), known_->end());
  const auto r = RunSupervisedScenario(*scenario_, known, SupervisorOptions{});
  bool noisy = false;
  for (const auto& d : r.decisions) {
    EXPECT_NE(d.region, "antenna-initial-deflection") << d.t;
    if (d.t == 192.0) {
      noisy = true;
      EXPECT_EQ(d.how, "nearest");
      EXPECT_EQ(d.region, "slew-nominal");
    }
  }
  EXPECT_TRUE(noisy);
  ASSERT_EQ(r.supervised.size(), result_->supervised.size());
  for (size_t i = 0; i < r.supervised.size(); ++i)
    EXPECT_EQ(r.supervised[i].metrics->pi, result_->supervised[i].metrics->pi)
        << "window " << i;
}

TEST(Supervisor, WithOnlyAnotherTasksFrameItKeepsTheStartingSAndSaysWhy) {
  const adaptive::Scenario s = adaptive::BuiltinScenario();
  const auto r = RunSupervisedScenario(s, AntennaRegulationFrame(), {});
  for (size_t i = 0; i < r.supervised.size(); ++i)
    EXPECT_EQ(r.supervised[i].metrics->pi, r.fixed[i].metrics->pi);
  ASSERT_FALSE(r.decisions.empty());
  for (const auto& d : r.decisions) {
    EXPECT_EQ(d.how, "kept");
    EXPECT_EQ(d.frame, 0);
  }
  ASSERT_FALSE(r.notes.empty());
  EXPECT_THAT(
      r.notes[0],
      HasSubstr("region 'slew-nominal' has no frame and no known region "
                "poses its task ('antenna-initial-deflection': "
                "reference.command 0, not 0.1)"));
}

TEST_F(SupervisedScenario, OfTwoRegionsAsNearTheOneStoredFirstIsTaken) {
  // A copy of slew-nominal's known region under another name, placed first
  // (made in the test: the same frame, renamed): the noisy sensor is at
  // distance 2 from both, and the first stored wins.
  std::vector<KnownRegion> known = *known_;
  auto it = std::find_if(known.begin(), known.end(), [](const KnownRegion& k) {
    return k.region.name == "slew-nominal";
  });
  ASSERT_NE(it, known.end());
  KnownRegion copy = *it;
  copy.region.name = "slew-nominal-copy";
  known.insert(known.begin(), copy);
  const auto r = RunSupervisedScenario(*scenario_, known, SupervisorOptions{});
  bool seen = false;
  for (const auto& d : r.decisions) {
    if (d.t != 192.0) continue;
    seen = true;
    EXPECT_EQ(d.region, "slew-nominal-copy");
    EXPECT_DOUBLE_EQ(d.distance, 2.0);
  }
  EXPECT_TRUE(seen);
}

// The built-in mission flown window by window through OnlineSupervisor::Step,
// as a program's own loop does (examples/embed).
TEST_F(SupervisedScenario, StepInAProgramsOwnLoopDecidesAsTheScenarioRun) {
  auto kb = database::KnowledgeBase::Open(path_.string());
  LiveSupervisionOptions options;
  options.start = adaptive::ScenarioRegion(*scenario_, 0);
  for (int s = 0; s < static_cast<int>(scenario_->segments.size()); ++s)
    options.regions.push_back(adaptive::ScenarioRegion(*scenario_, s));
  options.supervisor.envelope = scenario_->envelope;
  int64_t session = 0;
  {
    OnlineSupervisor online(&kb, options);
    session = online.session();
    adaptive::ScenarioRun loop(*scenario_, scenario_->parameters);
    auto use = [&loop](const adaptive::ControllerParameters& S) {
      for (const auto& name : S.names()) loop.SetParameter(name, S.Get(name));
    };
    use(online.start().params);
    EXPECT_EQ(online.start().region, "slew-nominal");
    EXPECT_EQ(online.start().how, "announced");
    while (!loop.done()) {
      const auto w = loop.NextWindow();
      ASSERT_TRUE(w.metrics);
      // Exactly the in-process run's window, so the same decisions came.
      EXPECT_EQ(w.metrics->pi, result_->supervised[w.index].metrics->pi)
          << "window " << w.index;
      WindowInput in{w.t1, w.metrics->rms, w.metrics->me, w.metrics->st,
                     "",   w.observed};
      const int next = w.index + 1;
      if (next < scenario_->num_windows()) {
        const auto& seg = scenario_->segments[scenario_->SegmentOfWindow(next)];
        if (seg.announced) in.region = seg.region;
      }
      const Decision d = online.Step(in);
      for (const auto& c : d.changes) EXPECT_FALSE(c.rule.empty());
      use(d.params);
    }
    // A window that is not after the last is refused, and changes nothing.
    WindowInput late{1.0, 0.001, 0.001, 1.0, "", std::nullopt};
    EXPECT_THROW(online.Step(late), std::invalid_argument);
    WindowInput nan{1e6, std::nan(""), 0.001, 1.0, "", std::nullopt};
    EXPECT_THROW(online.Step(nan), std::invalid_argument);
    EXPECT_EQ(online.windows(), scenario_->num_windows());
  }
  EXPECT_EQ(kb.GetSession(session)->status, database::SessionStatus::kFinished);
  EXPECT_EQ(kb.ListTrials(session).size(),
            static_cast<size_t>(scenario_->num_windows()));
}

// A supervisor that forgets its firings after every window (as the live loop
// does, so that its memory stays flat) decides as one that keeps them all, and
// its trace of a window is the other's trace of that window, facts included.
TEST_F(SupervisedScenario, ForgettingTheFiringsChangesNoDecision) {
  const adaptive::Region start = adaptive::ScenarioRegion(*scenario_, 0);
  Supervisor keeps(*known_, scenario_->parameters, start.performance.weights);
  Supervisor forgets(*known_, scenario_->parameters, start.performance.weights);
  keeps.Start(&start);
  forgets.Start(&start);
  forgets.ForgetFirings();
  EXPECT_TRUE(forgets.firings().empty());
  int changes = 0;
  for (int k = 0; k < 40; ++k) {
    // Every other window intolerable in RMS: proposals, vetoes and undos.
    const adaptive::WindowReport w = adaptune::testing::AlternatingWindow(k);
    const size_t before = keeps.firings().size();
    const auto a = keeps.Cycle(w, &start);
    const auto b = forgets.Cycle(w, &start);
    ASSERT_EQ(a.size(), b.size()) << "window " << k;
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].parameter, b[i].parameter);
      EXPECT_EQ(a[i].new_value, b[i].new_value);
    }
    changes += static_cast<int>(a.size());
    const auto& all = keeps.trace();
    const auto& window = forgets.trace();
    ASSERT_EQ(window.size(), all.size() - before) << "window " << k;
    for (size_t i = 0; i < window.size(); ++i) {
      EXPECT_EQ(window[i].rule, all[before + i].rule);
      EXPECT_EQ(window[i].facts, all[before + i].facts);
    }
    forgets.ForgetFirings();
  }
  EXPECT_GT(changes, 0);
  EXPECT_GT(keeps.firings().size(), 40u);
}

// A frame's rules in the form adaptune generated before they checked the
// region's entry and the tabus themselves: the supervisor loads its vetoes
// beside them (kb/supervisor_vetoes.clp), says so, and decides as with the
// rules of today; beside today's rules the vetoes are not loaded.
std::string EarlierForm(std::string text) {
  auto erase_all = [&](const std::string& what, const std::string& with) {
    for (size_t at = text.find(what); at != std::string::npos;
         at = text.find(what, at + with.size()))
      text.replace(at, what.size(), with);
  };
  erase_all(" (since ?s))", ")");
  erase_all("\n  (test (> ?k ?s))", "");
  erase_all("(test (and (> ?k ?s) ", "(test (and TRUE ");
  for (size_t at = text.find("\n  (not (tabu "); at != std::string::npos;
       at = text.find("\n  (not (tabu ", at))
    text.erase(at, text.find('\n', at + 1) - at);
  return text;
}

TEST_F(SupervisedScenario, RulesOfAnEarlierFormGetTheVetoesAndDecideTheSame) {
  std::vector<KnownRegion> earlier = *known_;
  for (auto& k : earlier) {
    k.frame.rules = EarlierForm(k.frame.rules);
    ASSERT_THAT(k.frame.rules, Not(HasSubstr("(not (tabu")));
    ASSERT_THAT(k.frame.rules, Not(HasSubstr("?s")));
  }
  const auto r = RunSupervisedScenario(*scenario_, earlier, {});
  auto vetoes = [](const engine::SupervisedScenario& x) {
    int n = 0;
    for (const auto& e : x.trace)
      n += e.rule == "no-tuning-on-windows-before-the-region" ||
           e.rule == "drop-a-tabu-proposal";
    return n;
  };
  auto said = [](const engine::SupervisedScenario& x) {
    return std::count_if(x.notes.begin(), x.notes.end(), [](const auto& n) {
      return n.find("kb/supervisor_vetoes.clp") != std::string::npos;
    });
  };
  EXPECT_GT(vetoes(r), 0);
  EXPECT_EQ(said(r), 1);
  EXPECT_EQ(vetoes(*result_), 0);
  EXPECT_EQ(said(*result_), 0);
  ASSERT_EQ(r.supervised.size(), result_->supervised.size());
  for (size_t i = 0; i < r.supervised.size(); ++i) {
    ASSERT_TRUE(r.supervised[i].metrics && result_->supervised[i].metrics);
    EXPECT_EQ(r.supervised[i].metrics->pi, result_->supervised[i].metrics->pi)
        << "window " << i;
  }
  auto changes = [](const engine::SupervisedScenario& x) {
    std::vector<std::tuple<int, std::string, std::string, double>> v;
    for (const auto& e : x.trace)
      for (const auto& c : e.changes)
        v.emplace_back(e.window, e.rule, c.parameter, c.new_value);
    return v;
  };
  EXPECT_EQ(changes(r), changes(*result_));
  EXPECT_FALSE(changes(r).empty());

  // Supervisor rules of a user's own that define the vetoes (as
  // kb/supervisor.clp did before they moved) keep theirs, and say so.
  const auto path =
      std::filesystem::temp_directory_path() /
      ("adaptune_own_vetoes_" + std::to_string(::getpid()) + ".clp");
  std::ofstream(path) << Slurp(DefaultSupervisorRulesFile())
                      << Slurp(SupervisorVetoesFile());
  SupervisorOptions own;
  own.rules_file = path.string();
  const auto o = RunSupervisedScenario(*scenario_, earlier, own);
  std::filesystem::remove(path);
  EXPECT_EQ(said(o), 0);
  EXPECT_EQ(std::count_if(o.notes.begin(), o.notes.end(),
                          [](const auto& n) {
                            return n.find("own vetoes") != std::string::npos;
                          }),
            1);
  EXPECT_EQ(vetoes(o), vetoes(r));
  EXPECT_EQ(changes(o), changes(*result_));
}

// A reason whose format does not fit its values stops the cycle with an
// error naming the rule, not with a half-filled text.
TEST_F(SupervisedScenario, AReasonThatDoesNotFitItsValuesNamesTheRule) {
  std::string rules = Slurp(DefaultSupervisorRulesFile());
  const std::string reason =
      "(reason \"%s costs %.3g of PI above its optimum\")";
  const size_t at = rules.find(reason);
  ASSERT_NE(at, std::string::npos);
  rules.replace(at, reason.size(), "(reason \"%s costs %.3g of PI, %s\")");
  const auto path = std::filesystem::temp_directory_path() /
                    ("adaptune_reason_" + std::to_string(::getpid()) + ".clp");
  std::ofstream(path) << rules;
  SupervisorOptions options;
  options.rules_file = path.string();
  const adaptive::Region start = adaptive::ScenarioRegion(*scenario_, 0);
  Supervisor supervisor(*known_, scenario_->parameters,
                        start.performance.weights, options);
  supervisor.Start(&start);
  std::string error;
  for (int k = 0; k < 10 && error.empty(); ++k) {
    try {
      supervisor.Cycle(adaptune::testing::AlternatingWindow(k), &start);
    } catch (const RuleError& e) {
      error = e.what();
    }
  }
  std::filesystem::remove(path);
  EXPECT_THAT(error, HasSubstr("apply-the-most-intolerable-proposal")) << error;
  EXPECT_THAT(error, HasSubstr("%s has no value left")) << error;
}

TEST_F(SupervisedScenario, ASupervisionAnExceptionEndsIsFailedNotFinished) {
  auto kb = database::KnowledgeBase::Open(path_.string());
  LiveSupervisionOptions options;
  options.start = adaptive::ScenarioRegion(*scenario_, 0);
  int64_t session = 0;
  try {
    OnlineSupervisor online(&kb, options);
    session = online.session();
    online.Step({6.0, 0.001, 0.002, 2.9, "", std::nullopt});
    throw std::runtime_error("the rig tripped");
  } catch (const std::runtime_error&) {
  }
  const auto s = kb.GetSession(session);
  EXPECT_EQ(s->status, database::SessionStatus::kFailed);
  EXPECT_THAT(s->message, HasSubstr("ended by an exception after 1 windows"));
}

}  // namespace
}  // namespace adaptune::engine
