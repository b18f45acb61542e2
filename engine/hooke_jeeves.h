#pragma once
// The Hooke-Jeeves learner: the search lives in kb/hooke_jeeves.clp and CLIPS
// runs it; this code only answers the rules' requests for experiments
// (RunRequestLoop) and reads back what they concluded. One Options, one
// Summary, one free function (RunHookeJeeves).

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "engine/clips.h"

namespace adaptune::engine {

/// One experiment the rules asked for: request `id` (1, 2, ...), the parameter
/// values in order.
struct Experiment {
  int64_t id = 0;
  std::vector<double> values;
  std::string purpose;  // initial, coordinate or pattern
};

/// What an experiment gave. A failed one (ok false) counts as PI = +infinity in
/// the rules.
struct ExperimentOutcome {
  bool ok = false;
  double pi = 0.0, rms = 0.0, me = 0.0, st = 0.0;
  std::string status =
      "failed";  // "ok", "diverged", "solver_failed", "timeout", ...
  std::string message;
};

using Experimenter = std::function<ExperimentOutcome(const Experiment&)>;

struct ParameterSpec {
  std::string name;
  double initial = 0.0;
  double lower = -std::numeric_limits<double>::infinity();  // declared bounds;
                                                            // zero bounds too
  double upper =
      std::numeric_limits<double>::infinity();  // (kb/hooke_jeeves.clp,
                                                // make-bounds)
};

/// The rule file shipped with adaptune ($ADAPTUNE_KB/hooke_jeeves.clp when
/// ADAPTUNE_KB is set).
std::string DefaultRulesFile();

struct HookeJeevesOptions {
  std::string rules_file;  // empty: DefaultRulesFile()
  std::string strategy =
      "gao";  // gao: the 10 % / x10 line search; parabolic: bracket + parabola
  int max_evaluations = 500;  // experiments, the starting point included
  double initial_step =
      0.1;               // 10 % of the initial value (Gao et al. section 4.2)
  double growth = 10.0;  // x10 ...
  int streak = 3;        // ... after three consecutive decreases
  double shrink = 10.0;  // /10 on reversal and when both directions fail
  double pi_tolerance =
      1e-4;  // a line stops when PI changes less than this ...
  double step_tolerance =
      1e-3;  // ... and the parameter less than this times |initial|
  bool IsValid(std::string* why) const;
  /// The (settings ...) fact these options assert.
  std::string SettingsFact() const;
};

enum class SearchTermination { kNotRun, kConverged, kBudget, kStartFailed };
std::string ToString(SearchTermination termination);

struct SensitivityCell {
  std::string parameter, metric;
  double magnitude = 0.0, signed_mean = 0.0;
  int64_t samples = 0;
};

struct HookeJeevesSummary {
  SearchTermination termination = SearchTermination::kNotRun;
  std::string message = "not run";
  int evaluations = 0;
  int64_t best_id = 0;
  std::vector<double> best_values;
  ExperimentOutcome initial, best;
  std::vector<SensitivityCell> sensitivity;  // parameters x {rms, me, st}
  std::vector<std::pair<Experiment, ExperimentOutcome>> history;
  double rules_seconds = 0.0;       // in CLIPS
  double experiment_seconds = 0.0;  // answering requests
  std::string BriefReport() const;
};

/// Runs the rules in `env` until they assert (search-done), answering every
/// (request) with `answer` and asserting its (result). Throws RuleError when
/// the rules stop without either, or ask for more than `max_requests`.
void RunRequestLoop(
    ClipsEnvironment* env,
    const Experimenter& answer,
    int max_requests,
    double* rules_seconds,
    double* answer_seconds,
    std::vector<std::pair<Experiment, ExperimentOutcome>>* history);

/// The result fact for an outcome.
std::string ResultFact(int64_t id, const ExperimentOutcome& outcome);

/// Loads the rules, asserts the settings, parameters and start, and runs the
/// search.
HookeJeevesSummary RunHookeJeeves(const std::vector<ParameterSpec>& parameters,
                                  const HookeJeevesOptions& options,
                                  const Experimenter& experimenter);

}  // namespace adaptune::engine
