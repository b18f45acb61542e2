// The Hooke-Jeeves learning session on the built-in antenna region: Gao et al.
// Table 1 in form, the sensitivity table, the journal, and resuming after a
// SIGKILL.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>

#include "adaptive/closed_loop.h"
#include "database/knowledge_base.h"
#include "engine/learn_session.h"
#include "engine/process_evaluator.h"
#include "test_utilities/temp_dir.h"

namespace adaptune::engine {
namespace {

class Learn : public testing::TempDirTest {
 protected:
  static void SetUpTestSuite() {
    // One uninterrupted session, shared by the tests that only read it.
    const std::string path =
        (std::filesystem::temp_directory_path() /
         ("adaptune_learn_reference_" + std::to_string(getpid()) + ".sqlite"))
            .string();
    auto kb = database::KnowledgeBase::Open(path);
    const auto region = adaptive::DefaultAntennaRegion();
    reference_ = new LearnResult(RunLearningSession(
        &kb, region, RegionExperimenter(region), LearnOptions{}));
    trials_ = new std::vector<database::TrialRecord>(
        kb.ListTrials(reference_->session_id));
    frame_ = new database::FrameRecord(*kb.GetFrame(reference_->frame_id));
    for (const char* suffix : {"", "-wal", "-shm"})
      std::filesystem::remove(path + suffix);
  }
  static void TearDownTestSuite() {
    delete reference_;
    delete trials_;
    delete frame_;
  }
  static LearnResult* reference_;
  static std::vector<database::TrialRecord>* trials_;
  static database::FrameRecord* frame_;
};
LearnResult* Learn::reference_ = nullptr;
std::vector<database::TrialRecord>* Learn::trials_ = nullptr;
database::FrameRecord* Learn::frame_ = nullptr;

TEST_F(Learn, ImprovesPiByAtLeastTwentyPercentFromGaosStartingPoint) {
  const auto& s = reference_->summary;
  EXPECT_EQ(s.termination, SearchTermination::kConverged) << s.message;
  ASSERT_TRUE(s.initial.ok && s.best.ok);
  EXPECT_EQ(s.history.front().first.values,
            (std::vector<double>{0.5, 6.0, 50.0, 50.0}));
  EXPECT_LE(s.best.pi, 0.8 * s.initial.pi);  // Gao et al.: 24 %
}

TEST_F(Learn, KeepsTheOrderingOfTable1) {
  const auto region = adaptive::DefaultAntennaRegion();
  const auto open = adaptive::ClosedLoop(region, true).Run(region.parameters);
  ASSERT_TRUE(open.ok());
  EXPECT_GT(open.metrics->pi, reference_->summary.initial.pi);
  EXPECT_GT(reference_->summary.initial.pi, reference_->summary.best.pi);
}

TEST_F(Learn, FindsLAndLtildeTheMostSensitiveParametersAsInTable2) {
  std::map<std::string, double> row_sum;
  for (const auto& c : reference_->summary.sensitivity) {
    EXPECT_GE(c.magnitude, 0.0);
    row_sum[c.parameter] += c.magnitude;
  }
  ASSERT_EQ(reference_->summary.sensitivity.size(), 12u);
  std::vector<std::pair<double, std::string>> order;
  for (const auto& [p, v] : row_sum) order.emplace_back(v, p);
  std::sort(order.rbegin(), order.rend());
  std::vector<std::string> top = {order[0].second, order[1].second};
  EXPECT_THAT(top, ::testing::UnorderedElementsAre("L", "Ltilde"));
}

TEST_F(Learn, JournalsEveryTrialAndStoresTheFrame) {
  const auto& s = reference_->summary;
  // Every request is journaled; those repeating an earlier point say which.
  ASSERT_EQ(static_cast<int>(trials_->size()), s.evaluations + s.cached);
  EXPECT_GT(s.cached, 0);  // the paper's strategy revisits points
  int cached = 0;
  for (size_t i = 0; i < trials_->size(); ++i) {
    const auto& t = (*trials_)[i];
    EXPECT_EQ(t.seq, static_cast<int64_t>(i + 1));
    const auto detail = nlohmann::json::parse(t.detail_json);
    if (!detail.contains("cached_from")) continue;
    ++cached;
    const auto from = detail["cached_from"].get<int64_t>();
    ASSERT_LT(from, t.seq);
    const auto& original = (*trials_)[from - 1];
    // The same point: no coordinate apart by more than 1e-12 of its scale
    // (|initial| here), whatever round-off the rules' arithmetic left.
    ASSERT_EQ(original.params.size(), t.params.size());
    for (size_t k = 0; k < t.params.size(); ++k) {
      EXPECT_EQ(original.params[k].first, t.params[k].first);
      EXPECT_LE(std::abs(original.params[k].second - t.params[k].second),
                1e-12 * std::abs((*trials_)[0].params[k].second));
    }
    EXPECT_EQ(original.objective, t.objective);
    EXPECT_FALSE(
        nlohmann::json::parse(original.detail_json).contains("cached_from"));
  }
  EXPECT_EQ(cached, s.cached);
  EXPECT_DOUBLE_EQ(*(*trials_)[s.best_id - 1].objective, s.best.pi);
  EXPECT_EQ(frame_->learner, "hooke-jeeves");
  EXPECT_EQ(frame_->evaluations, s.evaluations);
  ASSERT_EQ(frame_->optimal_params.size(), 4u);
  EXPECT_EQ(frame_->optimal_params[3].first, "Ltilde");
  EXPECT_DOUBLE_EQ(frame_->optimal_params[3].second, s.best_values[3]);
  EXPECT_DOUBLE_EQ(*frame_->optimal_metrics[3].second, s.best.pi);
  EXPECT_EQ(frame_->sensitivity.size(), 12u);
}

TEST_F(Learn, AFailedExperimentIsJournaledAndTheSearchGoesOn) {
  auto kb = database::KnowledgeBase::Open(Path("k.sqlite"));
  const auto region = adaptive::DefaultAntennaRegion();
  const Experimenter real = RegionExperimenter(region);
  LearnOptions options;
  options.search.max_evaluations = 30;
  const auto r = RunLearningSession(
      &kb, region,
      [&](const Experiment& e) {
        if (e.id == 3) {
          ExperimentOutcome failed;
          failed.status = "diverged";
          failed.message = "scripted divergence";
          return failed;
        }
        return real(e);
      },
      options);
  const auto trials = kb.ListTrials(r.session_id);
  ASSERT_GE(trials.size(), 4u);
  EXPECT_EQ(trials[2].status, "diverged");
  EXPECT_FALSE(trials[2].objective.has_value());
  EXPECT_EQ(r.summary.termination, SearchTermination::kBudget);
  EXPECT_EQ(kb.GetSession(r.session_id)->status,
            database::SessionStatus::kFinished);
  // The budget stopped the search before it converged: its frame is partial,
  // not current.
  EXPECT_EQ(kb.GetFrame(r.frame_id)->status, database::FrameStatus::kPartial);
  EXPECT_FALSE(kb.CurrentFrame(region.name).has_value());
}

// Runs a session in a child process that SIGKILLs itself right after trial
// `kill_after` is committed (no cleanup, no EndSession: a real kill), then
// resumes it here and compares with the reference.
void KillAndResume(const std::string& db,
                   int kill_after,
                   const LearnResult& reference,
                   const database::FrameRecord& reference_frame) {
  SCOPED_TRACE("killed after trial " + std::to_string(kill_after));
  const pid_t pid = fork();
  if (pid == 0) {
    auto kb = database::KnowledgeBase::Open(db);
    const auto region = adaptive::DefaultAntennaRegion();
    LearnOptions options;
    int seen = 0;
    options.progress = [&](const Experiment&, const ExperimentOutcome&, bool) {
      if (++seen == kill_after) raise(SIGKILL);
    };
    RunLearningSession(&kb, region, RegionExperimenter(region), options);
    _exit(0);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);

  auto kb = database::KnowledgeBase::Open(db);
  ASSERT_EQ(kb.IntegrityCheck(), "ok");
  const auto session = kb.ListSessions().back();
  EXPECT_EQ(session.status, database::SessionStatus::kInterrupted);
  EXPECT_EQ(session.trials,
            kill_after);  // the callback runs after the trial is committed
  EXPECT_FALSE(
      kb.CurrentFrame(adaptive::DefaultAntennaRegion().name).has_value());

  const auto region = adaptive::DefaultAntennaRegion();
  const Experimenter real = RegionExperimenter(region);
  int run_again = 0;
  LearnOptions options;
  options.resume_session = session.id;
  const auto resumed = RunLearningSession(
      &kb, region,
      [&](const Experiment& e) {
        ++run_again;
        return real(e);
      },
      options);
  EXPECT_EQ(resumed.replayed, kill_after);
  // Only the experiments after the kill run again (a repeated point never
  // runs).
  int experiments_before_kill = 0;
  for (int i = 0; i < kill_after; ++i)
    experiments_before_kill +=
        reference.summary.history[i].second.cached ? 0 : 1;
  EXPECT_EQ(run_again, reference.summary.evaluations - experiments_before_kill);
  EXPECT_EQ(resumed.summary.best_values, reference.summary.best_values);
  EXPECT_DOUBLE_EQ(resumed.summary.best.pi, reference.summary.best.pi);
  EXPECT_EQ(kb.GetSession(session.id)->status,
            database::SessionStatus::kFinished);
  EXPECT_EQ(static_cast<int>(kb.ListTrials(session.id).size()),
            reference.summary.evaluations + reference.summary.cached);
  EXPECT_EQ(resumed.summary.evaluations, reference.summary.evaluations);
  EXPECT_EQ(resumed.summary.cached, reference.summary.cached);
  // One frame per session, however it was interrupted.
  int frames = 0;
  for (const auto& f : kb.ListFrames(region.name))
    frames += f.session_id == session.id ? 1 : 0;
  EXPECT_EQ(frames, 1);
  const auto frame = kb.CurrentFrame(region.name);
  ASSERT_TRUE(frame.has_value());
  EXPECT_EQ(frame->optimal_params, reference_frame.optimal_params);
  ASSERT_EQ(frame->sensitivity.size(), reference_frame.sensitivity.size());
  for (size_t i = 0; i < frame->sensitivity.size(); ++i) {
    EXPECT_DOUBLE_EQ(frame->sensitivity[i].magnitude,
                     reference_frame.sensitivity[i].magnitude);
    EXPECT_DOUBLE_EQ(frame->sensitivity[i].signed_mean,
                     reference_frame.sensitivity[i].signed_mean);
  }
  // A finished session cannot be resumed again.
  EXPECT_THROW(RunLearningSession(&kb, region, real, options),
               database::DatabaseError);
}

TEST_F(Learn,
       ResumedAfterASigkillItEndsWithTheSameFrameWithoutRerunningTrials) {
  // 20 kills: the edges (after the first trial; after the last one, before the
  // frame is written) and points between, drawn from a seeded generator. The
  // checking build (sanitizers: each session some twenty times slower) kills
  // at the edges and the first four of those points: the same code paths.
#ifdef ADAPTUNE_CHECKING_BUILD
  constexpr int kBetween = 4;
#else
  constexpr int kBetween = 18;
#endif
  const int last = static_cast<int>(reference_->summary.history.size());
  std::vector<int> points = {1, last};
  std::mt19937 random(20261212);
  std::uniform_int_distribution<int> pick(2, last - 1);
  for (int i = 0; i < kBetween; ++i) points.push_back(pick(random));
  for (size_t i = 0; i < points.size(); ++i) {
    KillAndResume(Path("killed" + std::to_string(i) + ".sqlite"), points[i],
                  *reference_, *frame_);
  }
}

TEST_F(Learn, AResumedSessionWhoseEndWasLostKeepsOneFrame) {
  // A frame stored and the session not ended: what a kill between the two
  // used to leave. Resuming must not add a second frame.
  const std::string db = Path("lost.sqlite");
  const auto region = adaptive::DefaultAntennaRegion();
  LearnOptions options;
  options.search.max_evaluations = 30;
  int64_t session = 0;
  {
    auto kb = database::KnowledgeBase::Open(db);
    session =
        RunLearningSession(&kb, region, RegionExperimenter(region), options)
            .session_id;
  }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(raw,
                         "UPDATE sessions SET status = 'interrupted', "
                         "finished = NULL",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(raw);
  auto kb = database::KnowledgeBase::Open(db);
  options.resume_session = session;
  const auto resumed =
      RunLearningSession(&kb, region, RegionExperimenter(region), options);
  int frames = 0;
  for (const auto& f : kb.ListFrames(region.name))
    frames += f.session_id == session ? 1 : 0;
  EXPECT_EQ(frames, 1);
  EXPECT_EQ(kb.GetSession(session)->status, database::SessionStatus::kFinished);
  EXPECT_EQ(resumed.replayed, 30 + resumed.summary.cached);
}

// Two valleys in x: f = g(x) + (y - 1)^2, g(x) = min((x - 1)^2 + 1/4,
// (x - 7)^2 / 10): a local minimum 1/4 at (1, 1) and the global minimum 0 at
// (7, 1). From (1.2, 0.9), unit scales, the model search ends in the near
// valley. With two restarts, the first's design (radius 2: x = 3 or -1, y = 3
// or -1) finds nothing better; the second's (radius 6) steps x to 7, the far
// A session on the environment an earlier session of the same rules left
// (kept, not loaded again) asks for exactly what a session on a new one asks
// for, strategies taking turns; a rule file whose text changed between two
// sessions is loaded again (the new text's reason is the one reported).
class LoadedRules : public testing::TempDirTest {};
TEST_F(LoadedRules, AKeptEnvironmentRunsAsANewOneAndAnEditedFileIsReloaded) {
  const auto region = adaptive::DefaultAntennaRegion();
  const auto parameters = RegionProblem(region).parameters;
  const auto f = RegionExperimenter(region);
  auto requests = [](const HookeJeevesSummary& s) {
    std::vector<std::vector<double>> out;
    for (const auto& [e, o] : s.history) out.push_back(e.values);
    return out;
  };
  for (const char* strategy : {"gao", "model", "gao", "parabolic", "model"}) {
    HookeJeevesOptions options;
    options.strategy = strategy;
    options.max_evaluations = 60;
    ForgetLoadedRules();
    const auto fresh = RunHookeJeeves(parameters, options, f);
    const auto kept = RunHookeJeeves(parameters, options, f);
    const auto again = RunHookeJeeves(parameters, options, f);
    EXPECT_EQ(requests(kept), requests(fresh)) << strategy;
    EXPECT_EQ(requests(again), requests(fresh)) << strategy;
    EXPECT_EQ(kept.best.pi, fresh.best.pi) << strategy;
    EXPECT_EQ(kept.sensitivity.size(), fresh.sensitivity.size());
    for (size_t i = 0; i < fresh.sensitivity.size(); ++i) {
      EXPECT_EQ(kept.sensitivity[i].magnitude, fresh.sensitivity[i].magnitude);
      EXPECT_EQ(kept.sensitivity[i].samples, fresh.sensitivity[i].samples);
    }
  }

  const std::string file = Path("hj.clp");
  const std::string original = Slurp(DefaultRulesFile());
  const std::string said =
      "converged: no coordinate or pattern move improves PI";
  ASSERT_NE(original.find(said), std::string::npos);
  HookeJeevesOptions options;
  options.rules_file = file;
  Write(file, original);
  const auto before = RunHookeJeeves(parameters, options, f);
  EXPECT_EQ(before.message, said);
  std::string edited = original;
  for (size_t at = edited.find(said); at != std::string::npos;
       at = edited.find(said, at))
    edited.replace(at, said.size(), "converged (edited rules)");
  Write(file, edited);
  const auto after = RunHookeJeeves(parameters, options, f);
  EXPECT_EQ(after.message, "converged (edited rules)");
  EXPECT_EQ(requests(after), requests(before));
}

// minimum itself, and the search converges there.
TEST(ModelSearch, RestartsFindTheFarValleyAtTheirRadii) {
  auto g = [](double t) {
    return std::min((t - 1.0) * (t - 1.0) + 0.25, 0.1 * (t - 7.0) * (t - 7.0));
  };
  std::vector<ParameterSpec> parameters(2);
  parameters[0].name = "x";
  parameters[0].initial = 1.2;
  parameters[0].limits.scale = 1.0;
  parameters[1].name = "y";
  parameters[1].initial = 0.9;
  parameters[1].limits.scale = 1.0;
  const adaptive::PerformanceWeights weights{1.0, 0.0, 0.0};
  std::vector<std::vector<double>> requests;
  const Experimenter f = [&](const Experiment& e) {
    requests.push_back(e.values);
    const double y = e.values[1] - 1.0;
    return MetricsOutcome(g(e.values[0]) + y * y, 0.0, 0.0, weights);
  };
  HookeJeevesOptions options;
  options.strategy = "model";
  options.max_evaluations = 400;
  options.pi_tolerance = 1e-12;
  options.step_tolerance = 1e-8;

  const auto local = RunHookeJeeves(parameters, options, f);
  EXPECT_EQ(local.termination, SearchTermination::kConverged);
  EXPECT_NEAR(local.best.pi, 0.25, 1e-9);
  EXPECT_NEAR(local.best_values[0], 1.0, 1e-4);
  EXPECT_NEAR(local.best_values[1], 1.0, 1e-4);
  const size_t first = requests.size();

  options.restarts = 2;
  const auto global = RunHookeJeeves(parameters, options, f);
  EXPECT_EQ(global.termination, SearchTermination::kConverged);
  EXPECT_THAT(global.message, ::testing::HasSubstr("after 2 restarts"));
  EXPECT_NEAR(global.best.pi, 0.0, 1e-9);
  EXPECT_NEAR(global.best_values[0], 7.0, 1e-4);
  EXPECT_NEAR(global.best_values[1], 1.0, 1e-4);
  // Without restarts the same requests, in the same order, until it
  // converged; then the first restart's design: x stepped from the best
  // point by 2 model units (the larger of the scale, 1, and |x|).
  ASSERT_GT(requests.size(), 2 * first);
  for (size_t i = 0; i < first; ++i)
    EXPECT_EQ(requests[first + i], requests[i]) << "request " << i + 1;
  const double x = local.best_values[0];
  EXPECT_NEAR(requests[2 * first][0], x + 2.0 * std::max(1.0, std::abs(x)),
              1e-12);
  EXPECT_EQ(requests[2 * first][1], local.best_values[1]);
  // The sensitivity table still comes out of the session.
  EXPECT_EQ(global.sensitivity.size(), 6u);
}

class ModelSearchOnTheAntenna : public testing::TempDirTest {};

// A geometry point the session had already run (the cache answers it) gives
// the model nothing new: the radius halves. Before that guard, the antenna
// with restarts at radii 1, 3, 9, 27 (restart-radius 1 in a copy of the rules)
// asked for the same model and geometry points in turn, answered from the
// cache, until the request guard stopped the session with a rule error.
TEST_F(ModelSearchOnTheAntenna, AKnownGeometryPointShrinksTheRadius) {
  namespace fs = std::filesystem;
  const fs::path shipped = fs::path(DefaultRulesFile()).parent_path();
  const fs::path kb = dir_ / "kb";
  fs::create_directories(kb);
  fs::copy_file(shipped / "hooke_jeeves.clp", kb / "hooke_jeeves.clp");
  std::ifstream in(shipped / "model_search.clp");
  std::string text((std::istreambuf_iterator<char>(in)),
                   std::istreambuf_iterator<char>());
  const std::string from = "(slot restart-radius (type NUMBER) (default 2.0))";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(),
               "(slot restart-radius (type NUMBER) (default 1.0))");
  std::ofstream(kb / "model_search.clp") << text;
  ASSERT_EQ(setenv("ADAPTUNE_KB", kb.c_str(), 1), 0);

  const auto region = adaptive::DefaultAntennaRegion();
  HookeJeevesOptions options;
  options.rules_file = (kb / "hooke_jeeves.clp").string();
  options.strategy = "model";
  options.max_evaluations = 600;  // the first known geometry point: at 552
  options.pi_tolerance = 1e-14;
  options.step_tolerance = 1e-10;
  options.restarts = 4;
  HookeJeevesSummary s;
  EXPECT_NO_THROW(s = RunHookeJeeves(RegionProblem(region).parameters, options,
                                     RegionExperimenter(region)));
  unsetenv("ADAPTUNE_KB");
  EXPECT_EQ(s.evaluations, 600);
  EXPECT_LT(s.cached, 20);
  int known_geometry = 0;
  for (size_t i = 0; i + 1 < s.history.size(); ++i) {
    const auto& [e, o] = s.history[i];
    // A known geometry point is followed by a fit at half the radius, never
    // by the same geometry point again.
    if (o.cached && e.purpose == "geometry") {
      ++known_geometry;
      EXPECT_NE(s.history[i + 1].first.values, e.values) << "request " << e.id;
    }
  }
  EXPECT_GT(known_geometry, 0);
}

}  // namespace
}  // namespace adaptune::engine
