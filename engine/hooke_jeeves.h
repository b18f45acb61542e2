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

#include "config/tuning.h"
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
  /// Answered from an earlier request of the same session for the same point
  /// (request `cached_from`), without an experiment.
  bool cached = false;
  int64_t cached_from = 0;
};

using Experimenter = std::function<ExperimentOutcome(const Experiment&)>;
/// Told of every request answered from an earlier one (the outcome is marked
/// cached): the session journals it, a rule test counts it.
using CachedAnswer =
    std::function<void(const Experiment&, const ExperimentOutcome&)>;

/// A tuned parameter: name, starting value, hard bounds, step unit
/// (config/tuning.h).
using ParameterSpec = config::TunedParameter;

/// The folder of the rule files shipped with adaptune: $ADAPTUNE_KB when set;
/// else share/adaptune/kb beside the running program's bin/ (an installed
/// adaptune, wherever its prefix was moved); else the folder it was installed
/// to; else this source tree's kb/ (a build tree).
std::string RulesDirectory();
/// The rule file shipped with adaptune ($ADAPTUNE_KB/hooke_jeeves.clp when
/// ADAPTUNE_KB is set).
std::string DefaultRulesFile();
/// The file a strategy loads after the Hooke-Jeeves rules ("" for gao):
/// kb/parabolic_line_search.clp or kb/model_search.clp.
std::string StrategyRulesFile(const std::string& strategy);

struct HookeJeevesOptions {
  std::string rules_file;  // empty: DefaultRulesFile()
  // gao: the 10 % / x10 line search; parabolic: bracket + parabola; model:
  // a quadratic model in a trust region (kb/model_search.clp)
  std::string strategy = config::kDefaultStrategy;
  // Experiments run, the starting point included; requests answered from
  // earlier trials do not count.
  int max_evaluations = config::kDefaultMaxEvaluations;
  // First step of a line, x the parameter's scale (Gao et al. section 4.2:
  // 10 % of the initial value).
  double initial_step = config::kDefaultInitialStep;
  double growth = 10.0;  // x10 ...
  int streak = 3;        // ... after three consecutive decreases
  double shrink = 10.0;  // /10 on reversal and when both directions fail
  // A line stops when PI improves by less than this x |PI at the start| ...
  double pi_tolerance = config::kDefaultPiTolerance;
  // ... over a step smaller than this x the parameter's scale.
  double step_tolerance = config::kDefaultStepTolerance;
  // The model strategy only: new designs around the best point after it
  // converges, at radii 2, 6, 18, ... model units (kb/model_search.clp).
  int restarts = 0;
  bool IsValid(std::string* why) const;
  /// The (settings ...) fact these options assert.
  std::string SettingsFact() const;
  /// The [search] table's settings applied over these options.
  void Apply(const config::SearchSettings& settings);
};

enum class SearchTermination { kNotRun, kConverged, kBudget, kStartFailed };
std::string ToString(SearchTermination termination);

struct SensitivityCell {
  std::string parameter, metric;
  double magnitude = 0.0, signed_mean = 0.0;
  int64_t samples = 0;
};

struct HookeJeevesSummary {
  // "Hooke-Jeeves" (gao, parabolic) or "Model search" (model), for reports.
  std::string search = "Hooke-Jeeves";
  SearchTermination termination = SearchTermination::kNotRun;
  std::string message = "not run";
  int evaluations = 0;  // experiments run
  int cached = 0;       // requests answered from earlier ones
  int64_t best_id = 0;
  std::vector<double> best_values;
  ExperimentOutcome initial, best;
  std::vector<SensitivityCell> sensitivity;  // parameters x {rms, me, st}
  // Every request in order, cached ones included (marked in the outcome).
  std::vector<std::pair<Experiment, ExperimentOutcome>> history;
  double rules_seconds = 0.0;       // in CLIPS
  double experiment_seconds = 0.0;  // answering requests
  std::string BriefReport() const;
};

/// How many answers a request loop may give before it decides the rules ran
/// away: experiments, and requests in all (cached ones included).
struct RequestLimits {
  int experiments = 0;
  int requests = 0;
};

/// Runs the rules in `env` until they assert (search-done), answering every
/// (request) and asserting its (result): a point asked for before is answered
/// from that request's outcome (marked cached, `cached` told), any other by
/// `answer`. Throws RuleError when the rules stop without either, or exceed
/// `limits`.
void RunRequestLoop(
    ClipsEnvironment* env,
    const Experimenter& answer,
    const RequestLimits& limits,
    double* rules_seconds,
    double* answer_seconds,
    std::vector<std::pair<Experiment, ExperimentOutcome>>* history,
    const CachedAnswer& cached = {});

/// The result fact's slots for an outcome (ClipsEnvironment::Assert).
std::vector<ClipsEnvironment::Slot> ResultSlots(
    int64_t id, const ExperimentOutcome& outcome);

/// Loads the rules, asserts the settings, parameters and start, and runs the
/// search.
HookeJeevesSummary RunHookeJeeves(const std::vector<ParameterSpec>& parameters,
                                  const HookeJeevesOptions& options,
                                  const Experimenter& experimenter,
                                  const CachedAnswer& cached = {});

/// Loads the rule files of `options` (the strategy's included) into a scratch
/// environment: throws RuleError naming the file and line of the first error,
/// before anything is opened or written.
void CheckRules(const HookeJeevesOptions& options);

/// RunHookeJeeves and CheckRules keep the environment of their last rule
/// texts (two at most) for the next session of the same texts in this process,
/// which then loads nothing; a file whose text changed is loaded afresh. This
/// forgets them, so that the next session makes its own (tests, benchmarks).
void ForgetLoadedRules();

/// Which parameters of `values` sit on a declared bound: name -> "lower" or
/// "upper".
std::vector<std::pair<std::string, std::string>> AtBounds(
    const std::vector<ParameterSpec>& parameters,
    const std::vector<double>& values);

}  // namespace adaptune::engine
