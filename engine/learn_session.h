#pragma once
// An offline learning session (Gao et al. section 4): the Hooke-Jeeves rules
// tune S on a region's experiments, every trial is journaled as it finishes,
// and the session ends in a frame (S_opt, its metrics, the starting metrics,
// the sensitivity table). `--resume` replays the journal of an interrupted
// session to the rules, which ask for the same experiments in the same order,
// so finished trials are not run again and the session ends exactly where an
// uninterrupted one would.

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "adaptive/closed_loop.h"
#include "adaptive/region.h"
#include "adaptive/scenario.h"
#include "database/knowledge_base.h"
#include "engine/evaluator_region.h"
#include "engine/hooke_jeeves.h"

namespace adaptune::engine {

struct LearnOptions {
  HookeJeevesOptions search;
  /// Continue this session from its journal: an interrupted or failed one, or
  /// a finished one its budget stopped (with a larger `budget`). The search
  /// runs with the session's own options; only the budget may change.
  std::optional<int64_t> resume_session;
  /// On resume: the experiment budget to continue with; absent, the session's
  /// own.
  std::optional<int> budget;
  /// Called after every request (replayed and cached ones too).
  std::function<void(
      const Experiment&, const ExperimentOutcome&, bool replayed)>
      progress;
};

struct LearnResult {
  int64_t region_id = 0, session_id = 0, frame_id = 0;
  HookeJeevesSummary summary;
  int replayed = 0;  // trials answered from the journal (resume)
  /// Parameters whose S_opt value sits on a declared bound: name -> "lower"
  /// or "upper".
  std::vector<std::pair<std::string, std::string>> at_bound;
};

/// What a session tunes: the region as the database files it, and the
/// parameters (S) with their starting values, bounds and scales, in the order
/// of the rules' coordinates.
struct LearningProblem {
  database::RegionRecord region;
  std::vector<ParameterSpec> parameters;
  adaptive::PerformanceWeights weights;  // for the generated tuning rules
  /// Where an external evaluator's command runs (absolute); empty for the
  /// built-in plant. Kept with the session, so `--resume N` needs no region
  /// file.
  std::string directory;
};
LearningProblem RegionProblem(const adaptive::Region& region);
LearningProblem EvaluatorProblem(const EvaluatorRegion& region,
                                 const std::string& directory = "");

/// A session as `learn --resume N` finds it in the knowledge base: its
/// problem, the options it ran with, and the region to run experiments on
/// (the antenna region, or the external evaluator's).
struct StoredSession {
  database::SessionRecord session;
  LearningProblem problem;
  HookeJeevesOptions search;  // as stored (its budget included)
  std::optional<adaptive::Region> antenna;
  std::optional<EvaluatorRegion> evaluator;
  bool budget_stopped = false;  // finished with a partial frame
};
/// Throws DatabaseError (bad input) when the session is unknown, is not a
/// Hooke-Jeeves session, or predates the stored parameters (then --region is
/// needed).
StoredSession LoadStoredSession(const database::KnowledgeBase& kb,
                                int64_t session_id);

/// The regions `learn --scenario` learns: those of the segments marked
/// learned, once each, in order of appearance.
std::vector<adaptive::Region> ScenarioLearningRegions(
    const adaptive::Scenario& scenario);
/// A scenario region's problem: the antenna problem with each parameter kept
/// within the scenario's envelope around the starting S.
LearningProblem ScenarioProblem(const adaptive::Scenario& scenario,
                                const adaptive::Region& region);
/// Throws DatabaseError (bad input) naming the first region of the scenario
/// that `kb` already holds under the same name with other conditions, so that
/// nothing is learned (or written) for a conflicting scenario.
void CheckScenarioRegions(const database::KnowledgeBase& kb,
                          const adaptive::Scenario& scenario);

/// The session's options as it stores them (JSON): the search options, the
/// parameters with their bounds and scales, and the evaluator's folder; and
/// back.
std::string SessionOptionsJson(const HookeJeevesOptions& options,
                               const LearningProblem& problem);
HookeJeevesOptions SearchOptionsFromJson(const std::string& text);
/// The stored parameters; false when the session predates them.
bool ParametersFromJson(const std::string& text,
                        std::vector<ParameterSpec>* parameters,
                        std::string* directory);
/// One line for people: "gao, budget 500, step 0.1, tolerances 1e-4 / 1e-3".
std::string SearchOptionsBrief(const std::string& options_json);

/// A simulated run as the rules see it (metrics, or why it failed).
ExperimentOutcome OutcomeOf(const adaptive::RunResult& run);

/// How a region's experiments are run: the built-in antenna loop.
Experimenter RegionExperimenter(const adaptive::Region& region);

/// Runs a session on `problem` with `experimenter`, journaling into `kb`.
LearnResult RunLearningSession(database::KnowledgeBase* kb,
                               const LearningProblem& problem,
                               const Experimenter& experimenter,
                               const LearnOptions& options);
/// The same on the built-in antenna problem of `region`.
LearnResult RunLearningSession(database::KnowledgeBase* kb,
                               const adaptive::Region& region,
                               const Experimenter& experimenter,
                               const LearnOptions& options);

/// The kind of a failed experiment: its status and its reason with the
/// numbers left out, so that "diverged at t = 0.74" and "at t = 3.92" are one
/// kind and distinct texts of a rig's are not.
std::string FailureKind(const ExperimentOutcome& outcome);

/// The failed experiments of a search grouped by kind (the first one's reason
/// stands for them), most frequent first.
std::vector<std::pair<std::string, int>> FailureReasons(
    const HookeJeevesSummary& summary);

/// The `learn --json` document of a session (INTERFACE.md): session, region,
/// frame, evaluations, initial, optimal, sensitivity, at_bound, failures,
/// termination, ... (the open loop is the caller's to add). `adaptune learn`
/// prints it; the Python module returns it as a dict.
std::string LearnResultJson(const LearningProblem& problem,
                            const LearnResult& result);

}  // namespace adaptune::engine
