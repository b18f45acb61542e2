#include "config/tuning.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "config/archive.h"

namespace adaptune::config {

double StepScale(double initial, const ParameterLimits& limits) {
  if (limits.scale > 0.0) return limits.scale;
  if (initial != 0.0) return std::abs(initial);
  if (std::isfinite(limits.lower) && std::isfinite(limits.upper))
    return (limits.upper - limits.lower) / 10.0;
  return 1.0;
}

std::string OutOfBounds(const std::string& name,
                        double value,
                        const ParameterLimits& limits) {
  const bool below = value < limits.lower;
  if (!below && !(value > limits.upper)) return "";
  char text[200];
  std::snprintf(text, sizeof(text),
                "%s = %.6g is %s bound %.6g (declared in the region's "
                "[parameters])",
                name.c_str(), value,
                below ? "below its lower" : "above its upper",
                below ? limits.lower : limits.upper);
  return text;
}

std::string CheckParameter(double initial, const ParameterLimits& limits) {
  if (!std::isfinite(initial)) return "the starting value must be finite";
  if (std::isnan(limits.lower) || std::isnan(limits.upper))
    return "bounds must be numbers";
  if (limits.lower == std::numeric_limits<double>::infinity())
    return "lower must not be +inf";
  if (limits.upper == -std::numeric_limits<double>::infinity())
    return "upper must not be -inf";
  if (!(limits.lower < limits.upper)) return "lower must be below upper";
  if (initial < limits.lower || initial > limits.upper)
    return "the starting value must lie within [lower, upper]";
  if (!(limits.scale >= 0.0) || !std::isfinite(limits.scale))
    return "scale must be a positive number";
  return "";
}

const std::vector<std::string>& SearchStrategies() {
  static const std::vector<std::string> names = {"gao", "parabolic", "model"};
  return names;
}

std::string SearchStrategyChoices(const std::string& quote) {
  const auto& names = SearchStrategies();
  std::string choices;
  for (size_t i = 0; i < names.size(); ++i) {
    choices += i == 0 ? "" : i + 1 == names.size() ? " or " : ", ";
    choices += quote + names[i] + quote;
  }
  return choices;
}

void SearchSettings::Serialize(Archive* a) {
  a->Visit(
      "strategy", &strategy,
      "gao (10 % / x10 line search) | parabolic (bracket + parabola) | model "
      "(quadratic model in a trust region)");
  a->Visit("max_evals", &max_evals,
           "experiment budget, the starting point included");
  a->Visit("initial_step", &initial_step,
           "first step of every line search, x the parameter's scale");
  a->Visit(
      "pi_tolerance", &pi_tolerance,
      "a line ends when PI improves by less than this x |PI at the start|");
  a->Visit("step_tolerance", &step_tolerance,
           "... over a step below this x the parameter's scale");
  a->Visit("restarts", &restarts,
           "model strategy: new designs around the best point after "
           "converging, at radii 2, 6, 18, ... (0: none)");
  const auto& names = SearchStrategies();
  if (std::find(names.begin(), names.end(), strategy) == names.end())
    a->Fail("strategy", "must be " + SearchStrategyChoices("\"") + ", got \"" +
                            strategy + "\"");
  if (max_evals < 1) a->Fail("max_evals", "must be at least 1");
  if (restarts < 0 || restarts > kMaxRestarts)
    a->Fail("restarts", "must be 0 to " + std::to_string(kMaxRestarts));
  else if (restarts > 0 && strategy != "model")
    a->Fail("restarts",
            "applies to the \"model\" strategy only, not \"" + strategy + "\"");
  for (const auto& [key, value] :
       {std::pair<const char*, double>{"initial_step", initial_step},
        {"pi_tolerance", pi_tolerance},
        {"step_tolerance", step_tolerance}}) {
    if (!(value > 0.0) || !std::isfinite(value))
      a->Fail(key, "must be a positive number");
  }
}

}  // namespace adaptune::config
