#include "engine/hooke_jeeves.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

namespace adaptune::engine {

std::string RulesDirectory() {
  namespace fs = std::filesystem;
  const char* dir = std::getenv("ADAPTUNE_KB");
  if (dir != nullptr && *dir != '\0') return dir;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path beside =
        exe.parent_path().parent_path() / "share" / "adaptune" / "kb";
    if (fs::is_regular_file(beside / "hooke_jeeves.clp", ec))
      return beside.string();
  }
  if (fs::is_regular_file(fs::path(ADAPTUNE_KB_INSTALLED) / "hooke_jeeves.clp",
                          ec))
    return ADAPTUNE_KB_INSTALLED;
  return ADAPTUNE_KB_DIR;
}

std::string DefaultRulesFile() {
  return RulesDirectory() + "/hooke_jeeves.clp";
}

std::string ParabolicRulesFile() {
  return RulesDirectory() + "/parabolic_line_search.clp";
}

std::string StrategyRulesFile(const std::string& strategy) {
  if (strategy == "parabolic") return ParabolicRulesFile();
  if (strategy == "model") return RulesDirectory() + "/model_search.clp";
  return "";
}

bool HookeJeevesOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& text) {
    if (why != nullptr) *why = text;
    return false;
  };
  if (max_evaluations < 1) return fail("max_evaluations must be at least 1");
  const auto& names = config::SearchStrategies();
  if (std::find(names.begin(), names.end(), strategy) == names.end())
    return fail("strategy must be " + config::SearchStrategyChoices() +
                ", got '" + strategy + "'");
  if (!(initial_step > 0.0)) return fail("initial_step must be positive");
  if (!(growth > 1.0)) return fail("growth must exceed 1");
  if (streak < 1) return fail("streak must be at least 1");
  if (!(shrink > 1.0)) return fail("shrink must exceed 1");
  if (!(pi_tolerance > 0.0) || !std::isfinite(pi_tolerance))
    return fail("pi_tolerance must be a positive number");
  if (!(step_tolerance > 0.0) || !std::isfinite(step_tolerance))
    return fail("step_tolerance must be a positive number");
  if (restarts < 0 || restarts > config::kMaxRestarts)
    return fail("restarts must be 0 to " +
                std::to_string(config::kMaxRestarts));
  if (restarts > 0 && strategy != "model")
    return fail("restarts apply to the model strategy only, not '" + strategy +
                "'");
  return true;
}

void HookeJeevesOptions::Apply(const config::SearchSettings& settings) {
  strategy = settings.strategy;
  max_evaluations = settings.max_evals;
  initial_step = settings.initial_step;
  pi_tolerance = settings.pi_tolerance;
  step_tolerance = settings.step_tolerance;
  restarts = settings.restarts;
}

std::string HookeJeevesOptions::SettingsFact() const {
  std::ostringstream f;
  f << "(settings (initial-step " << ClipsNumber(initial_step) << ") (growth "
    << ClipsNumber(growth) << ") (streak " << streak << ") (shrink "
    << ClipsNumber(shrink) << ") (pi-tolerance " << ClipsNumber(pi_tolerance)
    << ") (step-tolerance " << ClipsNumber(step_tolerance)
    << ") (max-evaluations " << max_evaluations << "))";
  return f.str();
}

std::string ToString(SearchTermination termination) {
  switch (termination) {
    case SearchTermination::kNotRun:
      return "not_run";
    case SearchTermination::kConverged:
      return "converged";
    case SearchTermination::kBudget:
      return "budget";
    case SearchTermination::kStartFailed:
      return "start_failed";
  }
  return "not_run";
}

std::string HookeJeevesSummary::BriefReport() const {
  std::ostringstream out;
  out << search << " " << ToString(termination) << " after " << evaluations
      << " experiments: " << message;
  return out.str();
}

namespace {
double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since)
      .count();
}
// A number CLIPS can read; a non-finite metric is reported as a failed
// experiment instead.
bool Finite(const ExperimentOutcome& o) {
  return std::isfinite(o.pi) && std::isfinite(o.rms) && std::isfinite(o.me) &&
         std::isfinite(o.st);
}
// Two requests are the same point when no coordinate differs by more than
// 1e-12 of its step unit (the rules' (bounds (scale ...))): far below any step
// the search takes, and above the round-off of origin + lambda x direction,
// which makes a point the rules return to differ in its last bits.
constexpr double kSamePoint = 1e-12;

std::vector<double> SamePointResolution(const ClipsEnvironment& env) {
  std::vector<double> out;
  const auto bounds = env.FactsOf("bounds");
  if (!bounds.empty()) {
    for (double scale : bounds.front()["scale"].numbers())
      out.push_back(kSamePoint * scale);
  }
  if (out.empty()) out.push_back(0.0);  // unknown scales: bitwise
  return out;
}

bool SamePoint(const std::vector<double>& a,
               const std::vector<double>& b,
               const std::vector<double>& resolution) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    const double r = i < resolution.size() ? resolution[i] : resolution.back();
    if (!(std::abs(a[i] - b[i]) <= r)) return false;
  }
  return true;
}

}  // namespace

std::vector<ClipsEnvironment::Slot> ResultSlots(
    int64_t id, const ExperimentOutcome& outcome) {
  using Slot = ClipsEnvironment::Slot;
  std::vector<Slot> slots = {Slot::Integer("id", id)};
  if (outcome.ok && Finite(outcome)) {
    slots.push_back(Slot::Symbol("status", "ok"));
    slots.push_back(Slot::Float("pi", outcome.pi));
    slots.push_back(Slot::Float("rms", outcome.rms));
    slots.push_back(Slot::Float("me", outcome.me));
    slots.push_back(Slot::Float("st", outcome.st));
  } else {
    std::string status = outcome.ok ? "non_finite" : outcome.status;
    for (char& c : status) {
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-')
        c = '_';
    }
    if (status.empty() || status == "ok") status = "failed";
    slots.push_back(Slot::Symbol("status", status));
  }
  if (outcome.cached) slots.push_back(Slot::Symbol("cached", "TRUE"));
  return slots;
}

void RunRequestLoop(
    ClipsEnvironment* env,
    const Experimenter& answer,
    const RequestLimits& limits,
    double* rules_seconds,
    double* answer_seconds,
    std::vector<std::pair<Experiment, ExperimentOutcome>>* history,
    const CachedAnswer& cached) {
  std::set<int64_t> answered;
  // Every point answered so far: a repeat is answered from the first.
  std::vector<std::pair<Experiment, ExperimentOutcome>> points;
  std::vector<double> resolution;  // per coordinate; read once the rules run
  int experiments = 0;
  long long last_request_fact =
      0;  // requests up to this fact index have been read
  for (;;) {
    const auto t0 = std::chrono::steady_clock::now();
    env->Run();
    std::vector<Experiment> pending;
    const bool done = !env->FactsOf("search-done").empty();
    if (!done) {
      for (const auto& f : env->FactsOf("request", last_request_fact)) {
        last_request_fact = std::max(last_request_fact, f.index);
        const auto id = static_cast<int64_t>(f["id"].number());
        if (answered.count(id) == 0)
          pending.push_back({id, f["values"].numbers(), f["purpose"].text()});
      }
    }
    *rules_seconds += Seconds(t0);
    if (done) return;
    if (pending.empty()) {
      throw RuleError(
          "the rules stopped without asking for an experiment or asserting "
          "(search-done)");
    }
    std::sort(pending.begin(), pending.end(),
              [](const auto& a, const auto& b) { return a.id < b.id; });
    for (const auto& e : pending) {
      if (static_cast<int>(answered.size()) >= limits.requests) {
        throw RuleError("the rules asked for more than " +
                        std::to_string(limits.requests) + " points");
      }
      if (resolution.empty()) resolution = SamePointResolution(*env);
      ExperimentOutcome outcome;
      const auto it =
          std::find_if(points.begin(), points.end(), [&](const auto& p) {
            return SamePoint(p.first.values, e.values, resolution);
          });
      if (it != points.end()) {
        outcome = it->second;
        outcome.cached = true;
        outcome.cached_from = it->first.id;
        if (cached) cached(e, outcome);
      } else {
        if (experiments >= limits.experiments) {
          throw RuleError("the rules asked for more than " +
                          std::to_string(limits.experiments) + " experiments");
        }
        const auto t1 = std::chrono::steady_clock::now();
        outcome = answer(e);
        *answer_seconds += Seconds(t1);
        outcome.cached = false;
        outcome.cached_from = 0;
        ++experiments;
        points.emplace_back(e, outcome);
      }
      answered.insert(e.id);
      if (history != nullptr) history->emplace_back(e, outcome);
      const auto t2 = std::chrono::steady_clock::now();
      env->Assert("result", ResultSlots(e.id, outcome));
      *rules_seconds += Seconds(t2);
    }
  }
}

namespace {

// The rule files a session loads, in order.
std::vector<std::string> SessionRuleFiles(const HookeJeevesOptions& options) {
  std::vector<std::string> files = {
      options.rules_file.empty() ? DefaultRulesFile() : options.rules_file};
  if (std::string more = StrategyRulesFile(options.strategy); !more.empty())
    files.push_back(std::move(more));
  return files;
}

// Environments whose rules are loaded, kept for the next session of the same
// rule texts in this process: making one, loading the rules and destroying
// it is about 30 M instructions, against the rules' 74 M run in a session
// (BENCHMARKS.md), which a process that runs many sessions (the Python
// module, `learn --scenario`, a campaign's worker) or checks its rules
// before its session (CheckRules) paid every time. Only an environment whose
// session ended cleanly comes back; (reset) at the next session's start
// clears its facts and globals.
class LoadedRules {
 public:
  // An environment with `files` loaded: one kept from before when their
  // texts are those it was loaded with, else a new one.
  static ClipsEnvironment Take(const std::vector<std::string>& files,
                               std::string* key) {
    std::vector<std::string> texts;
    key->clear();
    for (const std::string& path : files) {
      texts.push_back(ReadRuleFile(path));
      key->append(path).append(1, '\0').append(texts.back()).append(1, '\0');
    }
    {
      std::lock_guard<std::mutex> lock(Mutex());
      auto& kept = Kept();
      for (auto it = kept.begin(); it != kept.end(); ++it) {
        if (it->first == *key) {
          ClipsEnvironment env = std::move(it->second);
          kept.erase(it);
          return env;
        }
      }
    }
    ClipsEnvironment env;
    for (size_t i = 0; i < files.size(); ++i)
      env.LoadString(texts[i], files[i], /*keep_verdict_on_disk=*/true);
    return env;
  }

  static void Forget() {
    std::lock_guard<std::mutex> lock(Mutex());
    Kept().clear();
  }

  static void Keep(std::string key, ClipsEnvironment env) {
    std::lock_guard<std::mutex> lock(Mutex());
    auto& kept = Kept();
    kept.emplace_back(std::move(key), std::move(env));
    if (kept.size() > kKept) kept.erase(kept.begin());
  }

 private:
  static constexpr size_t kKept = 2;  // e.g. a strategy and the default
  static std::mutex& Mutex() {
    static std::mutex m;
    return m;
  }
  // Never destroyed: the process's exit returns the memory at no cost (a
  // destruction walks every fact), and the environments stay reachable.
  static std::vector<std::pair<std::string, ClipsEnvironment>>& Kept() {
    static auto* kept =
        new std::vector<std::pair<std::string, ClipsEnvironment>>();
    return *kept;
  }
};

}  // namespace

void ForgetLoadedRules() { LoadedRules::Forget(); }

void CheckRules(const HookeJeevesOptions& options) {
  std::string key;
  ClipsEnvironment env = LoadedRules::Take(SessionRuleFiles(options), &key);
  LoadedRules::Keep(std::move(key), std::move(env));
}

std::vector<std::pair<std::string, std::string>> AtBounds(
    const std::vector<ParameterSpec>& parameters,
    const std::vector<double>& values) {
  std::vector<std::pair<std::string, std::string>> out;
  for (size_t i = 0; i < parameters.size() && i < values.size(); ++i) {
    if (values[i] <= parameters[i].limits.lower)
      out.emplace_back(parameters[i].name, "lower");
    else if (values[i] >= parameters[i].limits.upper)
      out.emplace_back(parameters[i].name, "upper");
  }
  return out;
}

HookeJeevesSummary RunHookeJeeves(const std::vector<ParameterSpec>& parameters,
                                  const HookeJeevesOptions& options,
                                  const Experimenter& experimenter,
                                  const CachedAnswer& cached) {
  std::string why;
  if (!options.IsValid(&why))
    throw std::invalid_argument("Hooke-Jeeves options: " + why);
  if (parameters.empty())
    throw std::invalid_argument("Hooke-Jeeves needs at least one parameter");
  HookeJeevesSummary summary;
  if (options.strategy == "model") summary.search = "Model search";
  const auto t0 = std::chrono::steady_clock::now();
  std::string rules_key;
  ClipsEnvironment env =
      LoadedRules::Take(SessionRuleFiles(options), &rules_key);
  env.Reset();
  env.AssertString(options.SettingsFact());
  if (options.restarts > 0)
    env.AssertString("(model-settings (restarts " +
                     std::to_string(options.restarts) + "))");
  std::string start = "(start (values";
  for (size_t i = 0; i < parameters.size(); ++i) {
    const auto& p = parameters[i];
    std::ostringstream fact;
    fact << "(parameter (name " << p.name << ") (index " << i + 1
         << ") (initial " << ClipsNumber(p.initial) << ")";
    const std::string why = config::CheckParameter(p.initial, p.limits);
    if (!why.empty())
      throw std::invalid_argument("parameter " + p.name + ": " + why);
    if (std::isfinite(p.limits.lower))
      fact << " (lower " << ClipsNumber(p.limits.lower) << ")";
    if (std::isfinite(p.limits.upper))
      fact << " (upper " << ClipsNumber(p.limits.upper) << ")";
    if (p.limits.scale > 0.0)
      fact << " (scale " << ClipsNumber(p.limits.scale) << ")";
    fact << ")";
    env.AssertString(fact.str());
    start += ' ';
    start += ClipsNumber(p.initial);
  }
  env.AssertString(start + "))");
  summary.rules_seconds = Seconds(t0);

  // The budget is enforced by the rules; the loop's guard only catches rules
  // that run away.
  // A repeated point costs no experiment, and every accepted move lowers PI
  // below all earlier points, so a run of cached answers ends; 100 requests
  // per experiment is far beyond any the rules make.
  const RequestLimits limits{options.max_evaluations + 1,
                             100 * (options.max_evaluations + 1)};
  RunRequestLoop(&env, experimenter, limits, &summary.rules_seconds,
                 &summary.experiment_seconds, &summary.history, cached);

  const auto done = env.FactsOf("search-done").front();
  summary.best_id = static_cast<int64_t>(done["best"].number());
  summary.message = done["reason"].text();
  for (const auto& [e, o] : summary.history) {
    if (o.cached) {
      ++summary.cached;
    } else {
      ++summary.evaluations;
    }
  }
  const std::string outcome = done["outcome"].text();
  if (outcome == "converged") {
    summary.termination = SearchTermination::kConverged;
  } else if (outcome == "budget") {
    summary.termination = SearchTermination::kBudget;
  } else {
    summary.termination = SearchTermination::kStartFailed;
  }

  for (const auto& [e, o] : summary.history) {
    if (e.id == 1) summary.initial = o;
    if (e.id == summary.best_id) {
      summary.best = o;
      summary.best_values = e.values;
    }
  }
  for (const auto& p : parameters) {
    for (const char* metric : {"rms", "me", "st"}) {
      for (const auto& f : env.FactsOf("sensitivity")) {
        if (f["parameter"].text() == p.name && f["metric"].text() == metric) {
          summary.sensitivity.push_back(
              {p.name, metric, f["magnitude"].number(),
               f["signed-mean"].number(),
               static_cast<int64_t>(f["samples"].number())});
        }
      }
    }
  }
  // The session ended cleanly: its environment serves the next one.
  LoadedRules::Keep(std::move(rules_key), std::move(env));
  return summary;
}

}  // namespace adaptune::engine
