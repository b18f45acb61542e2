#include "engine/journal.h"

#include <nlohmann/json.hpp>

namespace adaptune::engine {

database::RegionRecord RegionRecordOf(const adaptive::Region& region) {
  database::RegionRecord r;
  r.name = region.name;
  r.plant = region.plant.kind;
  r.disturbance = region.disturbance;
  const auto& ref = region.reference;
  // One number per setting for a single output (as before), else arrays.
  auto value = [](const std::vector<double>& v) {
    return v.size() == 1 ? nlohmann::ordered_json(v[0])
                         : nlohmann::ordered_json(v);
  };
  r.reference_json = nlohmann::ordered_json{{"order", 2},
                                            {"omega", value(ref.omega)},
                                            {"zeta", value(ref.zeta)},
                                            {"y0", value(ref.y0)},
                                            {"ydot0", value(ref.ydot0)},
                                            {"command", value(ref.command)}}
                         .dump();
  r.description = region.description;
  // The operating condition without the starting S: runs and sessions from any
  // S0 share the region.
  r.definition = adaptive::RegionToToml(region, /*with_parameters=*/false);
  return r;
}

database::RegionRecord StoredOrNew(const database::KnowledgeBase& kb,
                                   const database::RegionRecord& record) {
  const auto stored = kb.FindRegion(record.name);
  if (!stored ||
      database::SameDefinition(stored->definition, record.definition))
    return record;
  // A definition stored in an earlier form of the region file: the same
  // region when it reads back to the same text.
  try {
    const adaptive::Region earlier =
        adaptive::ParseRegion(stored->definition, "the stored region");
    if (database::SameDefinition(
            adaptive::RegionToToml(earlier, /*with_parameters=*/false),
            record.definition))
      return *stored;
  } catch (const std::exception&) {
    // Not a region file of this program's (an evaluator's, say): as given.
  }
  return record;
}

database::NamedValues ParamsOf(const adaptive::ControllerParameters& S) {
  database::NamedValues out;
  for (const auto& name : S.names()) out.emplace_back(name, S.Get(name));
  return out;
}

database::NamedOptionals MetricsOf(const adaptive::RunResult& run) {
  const auto& m = run.metrics;
  auto value = [&m](double adaptive::Metrics::*field) {
    return m ? std::optional<double>((*m).*field) : std::nullopt;
  };
  return {{"rms", value(&adaptive::Metrics::rms)},
          {"me", value(&adaptive::Metrics::me)},
          {"st", value(&adaptive::Metrics::st)},
          {"pi", value(&adaptive::Metrics::pi)}};
}

database::TrialRecord TrialRecordOf(const adaptive::RunResult& run,
                                    int64_t session_id,
                                    int64_t seq,
                                    double wall_seconds) {
  database::TrialRecord t;
  t.session_id = session_id;
  t.seq = seq;
  t.params = ParamsOf(run.params);
  t.metrics = MetricsOf(run);
  if (run.metrics) t.objective = run.metrics->pi;
  t.status = run.ok() ? "ok" : plants::ToString(run.summary.termination);
  t.message = run.ok() ? "" : run.summary.message;
  t.wall_seconds = wall_seconds;
  t.detail_json =
      nlohmann::ordered_json{
          {"method", plants::ToString(run.summary.method)},
          {"settled", run.metrics ? run.metrics->settled : false},
          {"t_end", run.summary.t_end},
          {"steps", run.summary.steps},
          {"rhs_evaluations", run.summary.rhs_evaluations}}
          .dump();
  return t;
}

RecordedRun RecordSimulation(database::KnowledgeBase* kb,
                             const adaptive::Region& region,
                             const adaptive::RunResult& run,
                             bool open_loop,
                             double wall_seconds) {
  RecordedRun out;
  out.region_id = kb->EnsureRegion(StoredOrNew(*kb, RegionRecordOf(region)));
  const std::string options = nlohmann::ordered_json{
      {"open_loop", open_loop},
      {"method", region.simulation.method},
      {"horizon",
       region.simulation.horizon}}.dump();
  out.session_id = kb->BeginSession(out.region_id, "simulate", options);
  try {
    out.trial_id =
        kb->AddTrial(TrialRecordOf(run, out.session_id, 1, wall_seconds));
  } catch (...) {
    kb->EndSession(out.session_id, database::SessionStatus::kFailed,
                   "the trial could not be written");
    throw;
  }
  kb->EndSession(out.session_id, database::SessionStatus::kFinished,
                 run.ok() ? "one run" : "one run: " + run.summary.message);
  return out;
}

}  // namespace adaptune::engine
