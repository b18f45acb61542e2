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

#include "adaptive/antenna_loop.h"
#include "adaptive/region.h"
#include "adaptive/scenario.h"
#include "database/knowledge_base.h"
#include "engine/evaluator_region.h"
#include "engine/hooke_jeeves.h"

namespace adaptune::engine {

struct LearnOptions {
  HookeJeevesOptions search;
  std::optional<int64_t> resume_session;
  /// Called after every experiment (replayed ones too): its number, the
  /// experiment, the outcome.
  std::function<void(
      const Experiment&, const ExperimentOutcome&, bool replayed)>
      progress;
};

struct LearnResult {
  int64_t region_id = 0, session_id = 0, frame_id = 0;
  HookeJeevesSummary summary;
  int replayed = 0;  // trials answered from the journal (resume)
};

/// What a session tunes: the region as the database files it, and the
/// parameters (S) with their starting values, in the order of the rules'
/// coordinates.
struct LearningProblem {
  database::RegionRecord region;
  std::vector<ParameterSpec> parameters;
  adaptive::PerformanceWeights weights;  // for the generated tuning rules
};
LearningProblem AntennaProblem(const adaptive::Region& region);
LearningProblem EvaluatorProblem(const EvaluatorRegion& region);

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

/// The search options as a session stores them (JSON), and back (the budget
/// given apart).
std::string SearchOptionsJson(const HookeJeevesOptions& options);
HookeJeevesOptions SearchOptionsFromJson(const std::string& text,
                                         int max_evaluations);

/// A simulated run as the rules see it (metrics, or why it failed).
ExperimentOutcome OutcomeOf(const adaptive::RunResult& run);

/// How a region's experiments are run: the built-in antenna loop.
Experimenter AntennaExperimenter(const adaptive::Region& region);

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

}  // namespace adaptune::engine
