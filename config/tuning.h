#pragma once
// What a region file says about tuning, whatever it tunes: the declaration of
// each tuned parameter (its starting value, hard bounds and step unit) and the
// [search] table (strategy and stopping rules). Both are properties of a
// learning session, not of the operating condition, so a region's definition
// in the knowledge base leaves them out.
//
//   [parameters]
//   kp = {initial = 1.0, lower = 0.1, upper = 20.0, scale = 0.5}
//   ki = 0.5                        # the starting value; no bounds
//   [search]
//   strategy = "parabolic"
//   max_evals = 300
//   pi_tolerance = 1e-4             # relative to |PI at the start|
//   step_tolerance = 1e-3           # a fraction of each parameter's scale

#include <limits>
#include <string>
#include <vector>

namespace adaptune::config {
class Archive;
}

namespace adaptune::config {

/// Hard bounds and the step unit of one tuned parameter. No experiment outside
/// [lower, upper] is ever run; the parameter crosses zero unless a bound
/// forbids it.
struct ParameterLimits {
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
  /// The unit of the parameter's steps; 0: the default, |initial|, or (upper -
  /// lower) / 10 when initial is 0 and both bounds are finite, else 1.
  double scale = 0.0;
  bool Unlimited() const {
    return lower == -std::numeric_limits<double>::infinity() &&
           upper == std::numeric_limits<double>::infinity() && scale == 0.0;
  }
  bool operator==(const ParameterLimits&) const = default;
};

/// A parameter a region tunes: its name, its starting value and its limits.
struct TunedParameter {
  std::string name;
  double initial = 0.0;
  ParameterLimits limits;
};

/// The step unit the search uses for a parameter (the default of
/// ParameterLimits::scale resolved). kb/hooke_jeeves.clp (step-scale) applies
/// the same rule to a parameter fact without a scale.
double StepScale(double initial, const ParameterLimits& limits);

/// Why a declaration is unusable ("" when it is fine): bounds in the wrong
/// order, a start outside them, a scale that is not positive.
std::string CheckParameter(double initial, const ParameterLimits& limits);

/// Why `value` may not be run for the parameter `name` ("" when it may): below
/// its lower or above its upper declared bound. No experiment outside the
/// bounds is ever run; `simulate --set` and the Python module's params say so.
std::string OutOfBounds(const std::string& name,
                        double value,
                        const ParameterLimits& limits);

// The defaults of the [search] table, shared with the learner's options.
inline constexpr const char* kDefaultStrategy = "gao";
inline constexpr int kDefaultMaxEvaluations = 500;
inline constexpr double kDefaultInitialStep = 0.1;
inline constexpr double kDefaultPiTolerance = 1e-4;
inline constexpr double kDefaultStepTolerance = 1e-3;
inline constexpr int kMaxRestarts = 20;

/// The [search] table of a region file: how a learning session on it runs
/// unless the command line says otherwise.
struct SearchSettings {
  std::string strategy = kDefaultStrategy;    // gao | parabolic | model
  int max_evals = kDefaultMaxEvaluations;     // experiments, the start included
  double initial_step = kDefaultInitialStep;  // first step, x scale
  // A line search ends when PI improves by less than this x |PI at the start|
  // over a step smaller than step_tolerance x scale.
  double pi_tolerance = kDefaultPiTolerance;
  double step_tolerance = kDefaultStepTolerance;
  // The model strategy only: new designs around the best point after it
  // converges (radii 2, 6, 18, ... in model units; kb/model_search.clp).
  int restarts = 0;
  bool operator==(const SearchSettings&) const = default;
  void Serialize(Archive* a);
};

/// The strategies a [search] table or `learn --strategy` may name.
const std::vector<std::string>& SearchStrategies();
/// Their names for a message: `gao, parabolic or model`, each between `quote`s.
std::string SearchStrategyChoices(const std::string& quote = "");

}  // namespace adaptune::config
