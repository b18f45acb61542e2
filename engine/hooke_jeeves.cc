#include "engine/hooke_jeeves.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>

namespace adaptune::engine {

std::string DefaultRulesFile() {
  const char* dir = std::getenv("ADAPTUNE_KB");
  return std::string(dir != nullptr && *dir != '\0' ? dir : ADAPTUNE_KB_DIR) +
         "/hooke_jeeves.clp";
}

std::string ParabolicRulesFile() {
  const char* dir = std::getenv("ADAPTUNE_KB");
  return std::string(dir != nullptr && *dir != '\0' ? dir : ADAPTUNE_KB_DIR) +
         "/parabolic_line_search.clp";
}

bool HookeJeevesOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& text) {
    if (why != nullptr) *why = text;
    return false;
  };
  if (max_evaluations < 1) return fail("max_evaluations must be at least 1");
  if (strategy != "gao" && strategy != "parabolic")
    return fail("strategy must be gao or parabolic");
  if (!(initial_step > 0.0)) return fail("initial_step must be positive");
  if (!(growth > 1.0)) return fail("growth must exceed 1");
  if (streak < 1) return fail("streak must be at least 1");
  if (!(shrink > 1.0)) return fail("shrink must exceed 1");
  if (!(pi_tolerance > 0.0) || !(step_tolerance > 0.0))
    return fail("tolerances must be positive");
  return true;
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
  out << "Hooke-Jeeves " << ToString(termination) << " after " << evaluations
      << " evaluations: " << message;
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
}  // namespace

std::string ResultFact(int64_t id, const ExperimentOutcome& outcome) {
  std::ostringstream f;
  if (outcome.ok && Finite(outcome)) {
    f << "(result (id " << id << ") (status ok) (pi " << ClipsNumber(outcome.pi)
      << ") (rms " << ClipsNumber(outcome.rms) << ") (me "
      << ClipsNumber(outcome.me) << ") (st " << ClipsNumber(outcome.st) << "))";
  } else {
    std::string status = outcome.ok ? "non_finite" : outcome.status;
    for (char& c : status) {
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-')
        c = '_';
    }
    if (status.empty() || status == "ok") status = "failed";
    f << "(result (id " << id << ") (status " << status << "))";
  }
  return f.str();
}

void RunRequestLoop(
    ClipsEnvironment* env,
    const Experimenter& answer,
    int max_requests,
    double* rules_seconds,
    double* answer_seconds,
    std::vector<std::pair<Experiment, ExperimentOutcome>>* history) {
  std::set<int64_t> answered;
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
      if (static_cast<int>(answered.size()) >= max_requests) {
        throw RuleError("the rules asked for more than " +
                        std::to_string(max_requests) + " experiments");
      }
      const auto t1 = std::chrono::steady_clock::now();
      const ExperimentOutcome outcome = answer(e);
      *answer_seconds += Seconds(t1);
      answered.insert(e.id);
      if (history != nullptr) history->emplace_back(e, outcome);
      const auto t2 = std::chrono::steady_clock::now();
      env->AssertString(ResultFact(e.id, outcome));
      *rules_seconds += Seconds(t2);
    }
  }
}

HookeJeevesSummary RunHookeJeeves(const std::vector<ParameterSpec>& parameters,
                                  const HookeJeevesOptions& options,
                                  const Experimenter& experimenter) {
  std::string why;
  if (!options.IsValid(&why))
    throw std::invalid_argument("Hooke-Jeeves options: " + why);
  if (parameters.empty())
    throw std::invalid_argument("Hooke-Jeeves needs at least one parameter");
  HookeJeevesSummary summary;
  const auto t0 = std::chrono::steady_clock::now();
  ClipsEnvironment env;
  const std::string rules =
      options.rules_file.empty() ? DefaultRulesFile() : options.rules_file;
  env.LoadFile(rules);
  if (options.strategy == "parabolic") env.LoadFile(ParabolicRulesFile());
  env.Reset();
  env.AssertString(options.SettingsFact());
  std::string start = "(start (values";
  for (size_t i = 0; i < parameters.size(); ++i) {
    const auto& p = parameters[i];
    std::ostringstream fact;
    fact << "(parameter (name " << p.name << ") (index " << i + 1
         << ") (initial " << ClipsNumber(p.initial) << ")";
    if (std::isfinite(p.lower))
      fact << " (lower " << ClipsNumber(p.lower) << ")";
    if (std::isfinite(p.upper))
      fact << " (upper " << ClipsNumber(p.upper) << ")";
    fact << ")";
    env.AssertString(fact.str());
    start += ' ';
    start += ClipsNumber(p.initial);
  }
  env.AssertString(start + "))");
  summary.rules_seconds = Seconds(t0);

  // The budget is enforced by the rules; the loop's guard only catches rules
  // that run away.
  RunRequestLoop(&env, experimenter, options.max_evaluations + 1,
                 &summary.rules_seconds, &summary.experiment_seconds,
                 &summary.history);

  const auto done = env.FactsOf("search-done").front();
  summary.best_id = static_cast<int64_t>(done["best"].number());
  summary.message = done["reason"].text();
  summary.evaluations = static_cast<int>(summary.history.size());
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
  return summary;
}

}  // namespace adaptune::engine
