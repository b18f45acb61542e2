#include "engine/learn_session.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "adaptive/closed_loop.h"
#include "engine/interrupt.h"
#include "engine/journal.h"
#include "engine/rule_generation.h"

namespace adaptune::engine {

Experimenter RegionExperimenter(const adaptive::Region& region) {
  auto loop = std::make_shared<adaptive::ClosedLoop>(region);
  const auto names = region.TunedNames();
  // The parameters not tuned keep the region's values.
  return [loop, names](const Experiment& e) {
    adaptive::ControllerParameters S = loop->region().parameters;
    for (size_t i = 0; i < names.size() && i < e.values.size(); ++i)
      S.Set(names[i], e.values[i]);
    return OutcomeOf(loop->Run(S));
  };
}

ExperimentOutcome OutcomeOf(const adaptive::RunResult& run) {
  ExperimentOutcome o;
  o.ok = run.ok();
  o.status = run.ok() ? "ok" : plants::ToString(run.summary.termination);
  o.message = run.ok() ? "" : run.summary.message;
  if (run.metrics) {
    o.pi = run.metrics->pi;
    o.rms = run.metrics->rms;
    o.me = run.metrics->me;
    o.st = run.metrics->st;
  }
  return o;
}

LearningProblem RegionProblem(const adaptive::Region& region) {
  LearningProblem p;
  p.region = RegionRecordOf(region);
  p.weights = region.performance.weights;
  for (const auto& name : region.TunedNames()) {
    p.parameters.push_back(
        {name, region.parameters.Get(name), region.parameters.Limits(name)});
  }
  return p;
}

std::vector<adaptive::Region> ScenarioLearningRegions(
    const adaptive::Scenario& scenario) {
  std::vector<adaptive::Region> regions;
  for (int s = 0; s < static_cast<int>(scenario.segments.size()); ++s) {
    if (!scenario.segments[s].learned) continue;
    bool seen = false;
    for (const auto& r : regions)
      seen = seen || r.name == scenario.segments[s].region;
    if (!seen) regions.push_back(adaptive::ScenarioRegion(scenario, s));
  }
  return regions;
}

LearningProblem ScenarioProblem(const adaptive::Scenario& scenario,
                                const adaptive::Region& region) {
  LearningProblem problem = RegionProblem(region);
  // The envelope narrows the declared bounds, never widens them.
  for (auto& p : problem.parameters) {
    const double a = p.initial / scenario.envelope,
                 b = p.initial * scenario.envelope;
    p.limits.lower = std::max(p.limits.lower, std::min(a, b));
    p.limits.upper = std::min(p.limits.upper, std::max(a, b));
  }
  return problem;
}

void CheckScenarioRegions(const database::KnowledgeBase& kb,
                          const adaptive::Scenario& scenario) {
  for (const auto& region : ScenarioLearningRegions(scenario)) {
    const auto record = StoredOrNew(kb, RegionRecordOf(region));
    const auto existing = kb.FindRegion(region.name);
    if (existing &&
        !database::SameDefinition(existing->definition, record.definition)) {
      throw database::DatabaseError(
          database::ErrorKind::kBadInput,
          "scenario " + scenario.name + ": region '" + region.name +
              "' is already in " + kb.path() +
              " with other conditions; rename it in the scenario");
    }
  }
}

LearningProblem EvaluatorProblem(const EvaluatorRegion& region,
                                 const std::string& directory) {
  LearningProblem p;
  p.region.name = region.name;
  p.region.plant = "external";
  p.region.disturbance = region.disturbance;
  p.region.reference_json =
      nlohmann::ordered_json{{"evaluator", region.command}}.dump();
  p.region.description = region.description;
  p.region.definition =
      EvaluatorRegionToToml(region, /*with_parameters=*/false);
  p.parameters = region.parameters;
  p.weights = region.weights;
  p.directory = directory;
  return p;
}

namespace {

// A bound as JSON: null for none (JSON has no infinity).
nlohmann::ordered_json Bound(double x) {
  return std::isfinite(x) ? nlohmann::ordered_json(x)
                          : nlohmann::ordered_json(nullptr);
}

}  // namespace

std::string SessionOptionsJson(const HookeJeevesOptions& s,
                               const LearningProblem& problem) {
  nlohmann::ordered_json parameters = nlohmann::ordered_json::array();
  for (const auto& p : problem.parameters) {
    parameters.push_back(
        {{"name", p.name},
         {"initial", p.initial},
         {"lower", Bound(p.limits.lower)},
         {"upper", Bound(p.limits.upper)},
         {"scale", p.limits.scale > 0.0 ? nlohmann::ordered_json(p.limits.scale)
                                        : nlohmann::ordered_json(nullptr)}});
  }
  nlohmann::ordered_json j = {
      {"rules", s.rules_file.empty() ? DefaultRulesFile() : s.rules_file},
      {"strategy", s.strategy},
      {"max_evaluations", s.max_evaluations},
      {"initial_step", s.initial_step},
      {"growth", s.growth},
      {"streak", s.streak},
      {"shrink", s.shrink},
      {"pi_tolerance", s.pi_tolerance},
      {"pi_tolerance_is", "relative"},
      {"step_tolerance", s.step_tolerance},
      {"restarts", s.restarts},
      {"parameters", parameters}};
  if (!problem.directory.empty()) j["directory"] = problem.directory;
  return j.dump();
}

HookeJeevesOptions SearchOptionsFromJson(const std::string& text) {
  HookeJeevesOptions s;
  try {
    const auto j = nlohmann::json::parse(text);
    s.rules_file = j.at("rules").get<std::string>();
    s.strategy = j.value("strategy", std::string("gao"));
    s.max_evaluations = j.value("max_evaluations", s.max_evaluations);
    s.initial_step = j.at("initial_step").get<double>();
    s.growth = j.at("growth").get<double>();
    s.streak = j.at("streak").get<int>();
    s.shrink = j.at("shrink").get<double>();
    s.pi_tolerance = j.at("pi_tolerance").get<double>();
    s.step_tolerance = j.at("step_tolerance").get<double>();
    s.restarts = j.value("restarts", 0);  // absent before restarts existed
  } catch (const std::exception& e) {
    throw database::DatabaseError(
        database::ErrorKind::kBadInput,
        std::string("--resume: the session's stored options are unreadable: ") +
            e.what());
  }
  return s;
}

bool ParametersFromJson(const std::string& text,
                        std::vector<ParameterSpec>* parameters,
                        std::string* directory) {
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_object() || !j.contains("parameters")) return false;
  auto bound = [](const nlohmann::json& v, double none) {
    return v.is_number() ? v.get<double>() : none;
  };
  constexpr double kInf = std::numeric_limits<double>::infinity();
  parameters->clear();
  try {
    for (const auto& p : j.at("parameters")) {
      ParameterSpec spec;
      spec.name = p.at("name").get<std::string>();
      spec.initial = p.at("initial").get<double>();
      spec.limits.lower = bound(p.at("lower"), -kInf);
      spec.limits.upper = bound(p.at("upper"), kInf);
      spec.limits.scale = bound(p.at("scale"), 0.0);
      parameters->push_back(spec);
    }
  } catch (const std::exception& e) {
    throw database::DatabaseError(
        database::ErrorKind::kBadInput,
        std::string("--resume: the session's stored parameters are "
                    "unreadable: ") +
            e.what());
  }
  *directory = j.value("directory", std::string());
  return true;
}

std::string SearchOptionsBrief(const std::string& options_json) {
  const auto j = nlohmann::json::parse(options_json, nullptr, false);
  if (!j.is_object() || !j.contains("initial_step")) return "";
  auto number = [&j](const char* key) {
    std::ostringstream out;
    out << j.value(key, 0.0);
    return out.str();
  };
  std::string text = j.value("strategy", std::string("gao"));
  if (j.contains("max_evaluations"))
    text += ", budget " + std::to_string(j.value("max_evaluations", 0));
  text += ", step " + number("initial_step") + ", tol " +
          number("pi_tolerance") +
          (j.contains("pi_tolerance_is") ? " x PI0" : "") + " / " +
          number("step_tolerance");
  if (const int restarts = j.value("restarts", 0); restarts > 0)
    text += ", " + std::to_string(restarts) +
            (restarts == 1 ? " restart" : " restarts");
  return text;
}

StoredSession LoadStoredSession(const database::KnowledgeBase& kb,
                                int64_t session_id) {
  auto bad = [](const std::string& m) {
    return database::DatabaseError(database::ErrorKind::kBadInput,
                                   "--resume: " + m);
  };
  StoredSession out;
  const auto session = kb.GetSession(session_id);
  if (!session)
    throw bad("no session " + std::to_string(session_id) + " in " + kb.path());
  out.session = *session;
  if (session->learner != "hooke-jeeves") {
    throw bad("session " + std::to_string(session_id) + " is a " +
              session->learner +
              " session; `learn --resume` continues hooke-jeeves sessions");
  }
  const auto region = kb.FindRegion(session->region);
  if (!region)
    throw bad("the region of session " + std::to_string(session_id) +
              " is missing");
  std::string directory;
  std::vector<ParameterSpec> parameters;
  if (!ParametersFromJson(session->options_json, &parameters, &directory)) {
    throw bad("session " + std::to_string(session_id) +
              " was stored before sessions kept their parameters; give its "
              "region file again with --region");
  }
  out.search = SearchOptionsFromJson(session->options_json);
  const std::string source =
      "the region of session " + std::to_string(session_id);
  if (region->plant == "external") {
    out.evaluator =
        ParseEvaluatorDefinition(region->definition, source, parameters);
    out.problem = EvaluatorProblem(*out.evaluator, directory);
  } else {
    out.antenna = adaptive::ParseRegion(region->definition, source);
    for (const auto& p : parameters) {
      out.antenna->parameters.Set(p.name, p.initial);
      out.antenna->parameters.Limits(p.name) = p.limits;
    }
    out.problem = RegionProblem(*out.antenna);
  }
  // The stored record, not one rebuilt from it, is what the session belongs
  // to; and the parameters are exactly the stored ones (a scenario's envelope
  // included).
  out.problem.region = *region;
  out.problem.parameters = parameters;
  if (session->status == database::SessionStatus::kFinished) {
    for (const auto& f : kb.ListFrames(session->region)) {
      if (f.session_id == session_id)
        out.budget_stopped = f.status == database::FrameStatus::kPartial;
    }
  }
  return out;
}

namespace {

database::NamedValues Named(const std::vector<std::string>& names,
                            const std::vector<double>& values) {
  database::NamedValues out;
  for (size_t i = 0; i < names.size() && i < values.size(); ++i)
    out.emplace_back(names[i], values[i]);
  return out;
}

database::NamedOptionals MetricsOf(const ExperimentOutcome& o) {
  auto v = [&o](double x) {
    return o.ok ? std::optional<double>(x) : std::nullopt;
  };
  return {{"rms", v(o.rms)}, {"me", v(o.me)}, {"st", v(o.st)}, {"pi", v(o.pi)}};
}

// The outcome a journaled trial recorded.
ExperimentOutcome FromTrial(const database::TrialRecord& t) {
  ExperimentOutcome o;
  o.ok = t.status == "ok" && t.objective.has_value();
  o.status = t.status;
  o.message = t.message;
  for (const auto& [name, value] : t.metrics) {
    if (!value) continue;
    if (name == "rms") o.rms = *value;
    if (name == "me") o.me = *value;
    if (name == "st") o.st = *value;
    if (name == "pi") o.pi = *value;
  }
  return o;
}

bool SameValues(const database::NamedValues& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < b.size(); ++i) {
    if (std::abs(a[i].second - b[i]) > 1e-12 * std::max(1.0, std::abs(b[i])))
      return false;
  }
  return true;
}

// Ends a session on the way out of a failure; a database that fails again
// leaves it for the next writer to find (its process is gone: interrupted).
void EndQuietly(database::KnowledgeBase* kb,
                int64_t session_id,
                database::SessionStatus status,
                const std::string& message) {
  try {
    kb->EndSession(session_id, status, message);
  } catch (const std::exception&) {
  }
}

}  // namespace

LearnResult RunLearningSession(database::KnowledgeBase* kb,
                               const adaptive::Region& region,
                               const Experimenter& experimenter,
                               const LearnOptions& options) {
  return RunLearningSession(kb, RegionProblem(region), experimenter, options);
}

LearnResult RunLearningSession(database::KnowledgeBase* kb,
                               const LearningProblem& problem,
                               const Experimenter& experimenter,
                               const LearnOptions& options) {
  LearnResult result;
  std::vector<std::string> names;
  for (const auto& p : problem.parameters) names.push_back(p.name);
  const auto& region = problem.region;
  HookeJeevesOptions search = options.search;
  std::map<int64_t, database::TrialRecord> journal;
  if (options.resume_session) {
    const auto session = kb->GetSession(*options.resume_session);
    if (!session) {
      throw database::DatabaseError(
          database::ErrorKind::kBadInput,
          "--resume: no session " + std::to_string(*options.resume_session));
    }
    if (session->region != region.name || session->learner != "hooke-jeeves") {
      throw database::DatabaseError(
          database::ErrorKind::kBadInput,
          "--resume: session " + std::to_string(session->id) + " is a " +
              session->learner + " session of region '" + session->region +
              "', not hooke-jeeves on '" + region.name + "'");
    }
    // The search continues with the options it ran with (the replay depends on
    // them); only the budget may change, as it decides where the search stops,
    // not which experiments it asks for.
    search = SearchOptionsFromJson(session->options_json);
    // Other rules may be given (a fixed copy of a rule file that failed); the
    // journal check below refuses them if they ask for other experiments.
    if (!options.search.rules_file.empty())
      search.rules_file = options.search.rules_file;
    const int stored_budget = search.max_evaluations;
    if (options.budget) search.max_evaluations = *options.budget;
    if (session->status == database::SessionStatus::kFinished) {
      bool partial = false;
      for (const auto& f : kb->ListFrames(session->region)) {
        if (f.session_id == session->id)
          partial = f.status == database::FrameStatus::kPartial;
      }
      if (!partial) {
        throw database::DatabaseError(
            database::ErrorKind::kBadInput,
            "--resume: session " + std::to_string(session->id) +
                " has converged; there is nothing to resume");
      }
      if (search.max_evaluations <= stored_budget) {
        throw database::DatabaseError(
            database::ErrorKind::kBadInput,
            "--resume: session " + std::to_string(session->id) +
                " stopped at its budget of " + std::to_string(stored_budget) +
                " experiments; continue it with a larger --max-evals");
      }
    }
    kb->ResumeSession(session->id, SessionOptionsJson(search, problem),
                      /*reopen_finished=*/true);
    result.session_id = session->id;
    result.region_id = session->region_id;
    for (auto& t : kb->ListTrials(session->id))
      journal.emplace(t.seq, std::move(t));
  } else {
    result.region_id = kb->EnsureRegion(StoredOrNew(*kb, region));
    result.session_id = kb->BeginSession(result.region_id, "hooke-jeeves",
                                         SessionOptionsJson(search, problem));
  }

  auto replay = [&](const Experiment& e) -> const database::TrialRecord* {
    auto it = journal.find(e.id);
    if (it == journal.end()) return nullptr;
    if (!SameValues(it->second.params, e.values)) {
      throw database::DatabaseError(
          database::ErrorKind::kBadInput,
          "--resume: the rules asked for other parameters at trial " +
              std::to_string(e.id) +
              " than the journal holds (were the rules edited?)");
    }
    return &it->second;
  };
  auto journal_trial = [&](const Experiment& e, const ExperimentOutcome& o,
                           double wall_seconds) {
    database::TrialRecord t;
    t.session_id = result.session_id;
    t.seq = e.id;
    t.params = Named(names, e.values);
    t.metrics = MetricsOf(o);
    if (o.ok) t.objective = o.pi;
    t.status = o.ok ? "ok" : o.status;
    t.message = o.message;
    t.wall_seconds = wall_seconds;
    nlohmann::ordered_json detail = {{"purpose", e.purpose}};
    if (o.cached) detail["cached_from"] = o.cached_from;
    t.detail_json = detail.dump();
    kb->AddTrial(t);
  };

  // Answers the rules: from the journal when the trial already ran, else by a
  // new experiment, journaled.
  Experimenter journaled = [&](const Experiment& e) {
    if (const auto* t = replay(e)) {
      const ExperimentOutcome o = FromTrial(*t);
      ++result.replayed;
      if (options.progress) options.progress(e, o, true);
      return o;
    }
    ThrowIfInterrupted();
    const auto start = std::chrono::steady_clock::now();
    ExperimentOutcome o = experimenter(e);
    if (o.ok && !(std::isfinite(o.pi) && std::isfinite(o.rms) &&
                  std::isfinite(o.me) && std::isfinite(o.st))) {
      // Finite metrics whose PI overflows: a failed trial, not a crash.
      o.ok = false;
      o.status = "overflow";
      o.message = "PI or a metric is not a finite number";
    }
    // An experiment cut short by a signal is not a result: it runs again on
    // resume.
    if (o.status == "interrupted") ThrowIfInterrupted();
    journal_trial(
        e, o,
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count());
    if (options.progress) options.progress(e, o, false);
    return o;
  };
  // A repeated point: journaled as answered from the earlier trial.
  CachedAnswer cached = [&](const Experiment& e, const ExperimentOutcome& o) {
    const bool replayed = replay(e) != nullptr;
    if (replayed) {
      ++result.replayed;
    } else {
      journal_trial(e, o, 0.0);
    }
    if (options.progress) options.progress(e, o, replayed);
  };

  try {
    result.summary =
        RunHookeJeeves(problem.parameters, search, journaled, cached);
    const auto& sum = result.summary;
    if (sum.termination == SearchTermination::kStartFailed) {
      const auto& first = sum.history.front().second;
      kb->EndSession(
          result.session_id, database::SessionStatus::kFailed,
          sum.message + (first.message.empty() ? std::string()
                                               : " (" + first.message + ")"));
      return result;
    }
    result.at_bound = AtBounds(problem.parameters, sum.best_values);
    database::FrameRecord frame;
    frame.region_id = result.region_id;
    frame.session_id = result.session_id;
    frame.learner = "hooke-jeeves";
    // A search the budget stopped has not converged: its frame is partial and
    // does not become current.
    frame.status = sum.termination == SearchTermination::kConverged
                       ? database::FrameStatus::kFinished
                       : database::FrameStatus::kPartial;
    frame.evaluations = sum.evaluations;
    frame.initial_params = Named(names, sum.history.front().first.values);
    frame.initial_metrics = MetricsOf(sum.initial);
    frame.optimal_params = Named(names, sum.best_values);
    frame.optimal_metrics = MetricsOf(sum.best);
    for (const auto& c : sum.sensitivity) {
      frame.sensitivity.push_back(
          {c.parameter, c.metric, c.magnitude, c.signed_mean, c.samples});
    }
    frame.region = problem.region.name;
    frame.rules = GenerateTuningRules(frame, problem.weights);
    // The frame and the session's end in one transaction: a kill leaves
    // either both or neither, and a continued session's frame replaces its
    // earlier one. A frame the database refuses is a failure of the session
    // (exit 1), not bad input of the user's.
    try {
      result.frame_id =
          kb->FinishSession(result.session_id, frame, sum.message);
    } catch (const database::DatabaseError& e) {
      throw database::DatabaseError(
          e.kind() == database::ErrorKind::kBusy
              ? e.kind()
              : database::ErrorKind::kFailure,
          std::string("storing the frame of session ") +
              std::to_string(result.session_id) + ": " + e.what());
    }
  } catch (Interrupted& e) {
    EndQuietly(kb, result.session_id, database::SessionStatus::kInterrupted,
               e.what());
    throw Interrupted(e.signal(), result.session_id);
  } catch (const std::exception& e) {
    // Whatever failed after the session began, it ends failed with the
    // reason, and stays resumable.
    EndQuietly(kb, result.session_id, database::SessionStatus::kFailed,
               e.what());
    throw;
  }
  return result;
}

namespace {

using OrderedJson = nlohmann::ordered_json;

OrderedJson MetricsJson(const ExperimentOutcome& o,
                        const std::vector<double>& values,
                        const std::vector<std::string>& names) {
  OrderedJson params = OrderedJson::object();
  for (size_t i = 0; i < names.size() && i < values.size(); ++i)
    params[names[i]] = values[i];
  auto v = [&o](double x) {
    return o.ok ? OrderedJson(x) : OrderedJson(nullptr);
  };
  return {{"params", params},
          {"rms", v(o.rms)},
          {"me", v(o.me)},
          {"st", v(o.st)},
          {"pi", v(o.pi)}};
}

}  // namespace

std::string FailureKind(const ExperimentOutcome& o) {
  std::string kind = o.status + ":";
  bool digits = false;
  for (char c : o.message) {
    const bool digit =
        std::isdigit(static_cast<unsigned char>(c)) != 0 ||
        (digits && (c == '.' || c == 'e' || c == '-' || c == '+'));
    if (digit && !digits) kind += '#';
    if (!digit) kind += c;
    digits = digit;
  }
  return kind;
}

std::vector<std::pair<std::string, int>> FailureReasons(
    const HookeJeevesSummary& s) {
  std::vector<std::pair<std::string, int>> reasons;
  std::vector<std::string> kinds;
  for (const auto& [e, o] : s.history) {
    if (o.ok || o.cached) continue;
    const std::string why = o.message.empty() ? o.status : o.message;
    const std::string kind = FailureKind(o);
    auto it = std::find(kinds.begin(), kinds.end(), kind);
    if (it == kinds.end()) {
      kinds.push_back(kind);
      reasons.emplace_back(why, 1);
    } else {
      ++reasons[static_cast<size_t>(it - kinds.begin())].second;
    }
  }
  std::stable_sort(
      reasons.begin(), reasons.end(),
      [](const auto& a, const auto& b) { return a.second > b.second; });
  return reasons;
}

std::string LearnResultJson(const LearningProblem& problem,
                            const LearnResult& r) {
  const auto& s = r.summary;
  std::vector<std::string> names;
  for (const auto& p : problem.parameters) names.push_back(p.name);
  OrderedJson sensitivity = OrderedJson::object(),
              signed_mean = OrderedJson::object();
  for (const auto& name : names) {
    for (const char* metric : {"rms", "me", "st"}) {
      sensitivity[name][metric] = nullptr;
      signed_mean[name][metric] = nullptr;
    }
  }
  for (const auto& c : s.sensitivity) {
    if (c.samples == 0) continue;  // no step sampled this cell
    sensitivity[c.parameter][c.metric] = c.magnitude;
    signed_mean[c.parameter][c.metric] = c.signed_mean;
  }
  OrderedJson at_bound = OrderedJson::object();
  for (const auto& [name, side] : r.at_bound) at_bound[name] = side;
  OrderedJson failures = OrderedJson::array();
  int failed = 0;
  for (const auto& [why, n] : FailureReasons(s)) {
    failures.push_back({{"reason", why}, {"count", n}});
    failed += n;
  }
  const bool start_failed = s.termination == SearchTermination::kStartFailed;
  const std::vector<double> start = s.history.empty()
                                        ? std::vector<double>{}
                                        : s.history.front().first.values;
  const OrderedJson doc = {
      {"session", r.session_id},
      {"region", problem.region.name},
      {"frame",
       r.frame_id != 0 ? OrderedJson(r.frame_id) : OrderedJson(nullptr)},
      {"evaluations", s.evaluations},
      {"cached", s.cached},
      {"initial", MetricsJson(s.initial, start, names)},
      {"optimal", start_failed ? OrderedJson(nullptr)
                               : MetricsJson(s.best, s.best_values, names)},
      {"sensitivity", sensitivity},
      {"signed_mean", signed_mean},
      {"at_bound", at_bound},
      {"failed", failed},
      {"failures", failures},
      {"termination", ToString(s.termination)},
      {"message", s.message},
      {"replayed", r.replayed},
      {"rules_seconds", s.rules_seconds},
      {"experiment_seconds", s.experiment_seconds}};
  return doc.dump();
}

}  // namespace adaptune::engine
