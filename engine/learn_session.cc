#include "engine/learn_session.h"

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "adaptive/antenna_loop.h"
#include "engine/journal.h"
#include "engine/rule_generation.h"

namespace adaptune::engine {

Experimenter AntennaExperimenter(const adaptive::Region& region) {
  auto loop = std::make_shared<adaptive::AntennaLoop>(region);
  return [loop](const Experiment& e) {
    adaptive::ControllerParameters S;
    const auto& names = adaptive::ControllerParameters::Names();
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

LearningProblem AntennaProblem(const adaptive::Region& region) {
  LearningProblem p;
  p.region = RegionRecordOf(region);
  p.weights = region.performance.weights;
  for (const auto& name : adaptive::ControllerParameters::Names()) {
    p.parameters.push_back({name, region.parameters.Get(name)});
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
  LearningProblem problem = AntennaProblem(region);
  for (auto& p : problem.parameters) {
    p.lower = p.initial / scenario.envelope;
    p.upper = p.initial * scenario.envelope;
  }
  return problem;
}

void CheckScenarioRegions(const database::KnowledgeBase& kb,
                          const adaptive::Scenario& scenario) {
  for (const auto& region : ScenarioLearningRegions(scenario)) {
    const auto record = RegionRecordOf(region);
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

LearningProblem EvaluatorProblem(const EvaluatorRegion& region) {
  LearningProblem p;
  p.region.name = region.name;
  p.region.plant = "external";
  p.region.disturbance = region.disturbance;
  p.region.reference_json =
      nlohmann::ordered_json{{"evaluator", region.command}}.dump();
  p.region.description = region.description;
  p.region.definition =
      EvaluatorRegionToToml(region, /*with_parameters=*/false);
  for (const auto& [name, value] : region.parameters)
    p.parameters.push_back({name, value});
  p.weights = region.weights;
  return p;
}

std::string SearchOptionsJson(const HookeJeevesOptions& s) {
  return nlohmann::ordered_json{
      {"rules", s.rules_file.empty() ? DefaultRulesFile() : s.rules_file},
      {"strategy", s.strategy},
      {"max_evaluations", s.max_evaluations},
      {"initial_step", s.initial_step},
      {"growth", s.growth},
      {"streak", s.streak},
      {"shrink", s.shrink},
      {"pi_tolerance", s.pi_tolerance},
      {"step_tolerance", s.step_tolerance}}
      .dump();
}

HookeJeevesOptions SearchOptionsFromJson(const std::string& text,
                                         int max_evaluations) {
  HookeJeevesOptions s;
  try {
    const auto j = nlohmann::json::parse(text);
    s.rules_file = j.at("rules").get<std::string>();
    s.strategy = j.value("strategy", std::string("gao"));
    s.initial_step = j.at("initial_step").get<double>();
    s.growth = j.at("growth").get<double>();
    s.streak = j.at("streak").get<int>();
    s.shrink = j.at("shrink").get<double>();
    s.pi_tolerance = j.at("pi_tolerance").get<double>();
    s.step_tolerance = j.at("step_tolerance").get<double>();
  } catch (const std::exception& e) {
    throw database::DatabaseError(
        database::ErrorKind::kBadInput,
        std::string("--resume: the session's stored options are unreadable: ") +
            e.what());
  }
  s.max_evaluations = max_evaluations;
  return s;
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

}  // namespace

LearnResult RunLearningSession(database::KnowledgeBase* kb,
                               const adaptive::Region& region,
                               const Experimenter& experimenter,
                               const LearnOptions& options) {
  return RunLearningSession(kb, AntennaProblem(region), experimenter, options);
}

LearnResult RunLearningSession(database::KnowledgeBase* kb,
                               const LearningProblem& problem,
                               const Experimenter& experimenter,
                               const LearnOptions& options) {
  LearnResult result;
  std::vector<std::string> names;
  for (const auto& p : problem.parameters) names.push_back(p.name);
  const auto& region = problem.region;
  result.region_id = kb->EnsureRegion(region);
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
    if (session->status == database::SessionStatus::kFinished) {
      throw database::DatabaseError(
          database::ErrorKind::kBadInput,
          "--resume: session " + std::to_string(session->id) +
              " has finished; there is nothing to resume");
    }
    // The search continues with the options it ran with (the replay depends on
    // them); only the budget may change, as it decides where the search stops,
    // not which experiments it asks for.
    search =
        SearchOptionsFromJson(session->options_json, search.max_evaluations);
    kb->ResumeSession(session->id);
    result.session_id = session->id;
    for (auto& t : kb->ListTrials(session->id))
      journal.emplace(t.seq, std::move(t));
  } else {
    result.session_id = kb->BeginSession(result.region_id, "hooke-jeeves",
                                         SearchOptionsJson(search));
  }

  // Answers the rules: from the journal when the trial already ran, else by a
  // new experiment, journaled.
  Experimenter journaled = [&](const Experiment& e) {
    if (auto it = journal.find(e.id); it != journal.end()) {
      if (!SameValues(it->second.params, e.values)) {
        throw database::DatabaseError(
            database::ErrorKind::kBadInput,
            "--resume: the rules asked for other parameters at trial " +
                std::to_string(e.id) +
                " than the journal holds (were the rules edited?)");
      }
      const ExperimentOutcome o = FromTrial(it->second);
      ++result.replayed;
      if (options.progress) options.progress(e, o, true);
      return o;
    }
    const auto start = std::chrono::steady_clock::now();
    const ExperimentOutcome o = experimenter(e);
    database::TrialRecord t;
    t.session_id = result.session_id;
    t.seq = e.id;
    t.params = Named(names, e.values);
    t.metrics = MetricsOf(o);
    if (o.ok) t.objective = o.pi;
    t.status = o.ok ? "ok" : o.status;
    t.message = o.message;
    t.wall_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
    t.detail_json = nlohmann::ordered_json{{"purpose", e.purpose}}.dump();
    kb->AddTrial(t);
    if (options.progress) options.progress(e, o, false);
    return o;
  };

  try {
    result.summary = RunHookeJeeves(problem.parameters, search, journaled);
  } catch (const std::exception& e) {
    kb->EndSession(result.session_id, database::SessionStatus::kFailed,
                   e.what());
    throw;
  }
  const auto& sum = result.summary;
  if (sum.termination == SearchTermination::kStartFailed) {
    kb->EndSession(result.session_id, database::SessionStatus::kFailed,
                   sum.message);
    return result;
  }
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
  result.frame_id = kb->AddFrame(frame);
  kb->EndSession(result.session_id, database::SessionStatus::kFinished,
                 sum.message);
  return result;
}

}  // namespace adaptune::engine
