#include "engine/mnmv_session.h"

#include <chrono>
#include <nlohmann/json.hpp>

namespace adaptune::engine {
namespace {

using Json = nlohmann::ordered_json;

Json BoundJson(const uncertainty::Bound& b) {
  return {{"delta", b.delta}, {"blocks", b.blocks}, {"residual", b.residual}};
}

}  // namespace

MnmvRun RunMnmv(const uncertainty::FrequencyData& data,
                const uncertainty::MnmvOptions& options,
                const std::string& source,
                int overbound_order) {
  MnmvRun run;
  run.source = source;
  run.options = options;
  run.blocks = data.blocks;
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& point : data.points) {
    try {
      run.results.push_back(
          uncertainty::SolveMnmv(point, data.blocks, options));
    } catch (const uncertainty::AssumptionError& e) {
      run.failures.push_back({point.omega, e.assumption(), e.what()});
    }
  }
  run.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  std::vector<double> omega, delta;
  for (const auto& r : run.results) {
    omega.push_back(r.omega);
    delta.push_back(r.best().delta);
  }
  bool positive = false;
  for (double d : delta) positive = positive || d > 0.0;
  if (positive && overbound_order >= 0)
    run.overbound = uncertainty::FitOverbound(omega, delta, overbound_order);
  return run;
}

std::string MnmvJson(const MnmvRun& run) {
  Json bounds = Json::array();
  for (const auto& r : run.results) {
    const auto& best = r.best();
    Json b = {{"omega", r.omega},
              {"delta", best.delta},
              {"blocks", best.blocks},
              {"residual", best.residual},
              {"phi_zero", BoundJson(r.at_zero)}};
    if (r.optimised) b["phi_optimised"] = BoundJson(*r.optimised);
    if (run.overbound) b["overbound"] = run.overbound->Magnitude(r.omega);
    bounds.push_back(b);
  }
  Json failures = Json::array();
  for (const auto& f : run.failures) {
    failures.push_back({{"omega", f.omega},
                        {"assumption", f.assumption},
                        {"message", f.message}});
  }
  Json blocks = Json::array();
  for (const auto& b : run.blocks) blocks.push_back({b.m, b.n});
  Json doc = {{"source", run.source},
              {"blocks", blocks},
              {"optimise_phi", run.options.optimise_phi},
              {"bounds", bounds},
              {"failures", failures}};
  if (run.overbound) {
    const auto& o = *run.overbound;
    doc["overbound"] = {{"order", o.order},
                        {"gain", o.gain},
                        {"zeros", o.zeros},
                        {"poles", o.poles},
                        {"transfer_function", o.Text()},
                        {"mean_excess_db", o.mean_excess_db}};
  } else {
    doc["overbound"] = nullptr;
  }
  return doc.dump(2);
}

StoredMnmv StoreMnmv(database::KnowledgeBase* kb,
                     const std::string& region,
                     const MnmvRun& run) {
  const auto record = kb->FindRegion(region);
  if (!record) {
    throw database::DatabaseError(
        database::ErrorKind::kBadInput,
        "region '" + region + "' is not in " + kb->path() +
            " (learn it, or store a run with `simulate --record`, first)");
  }
  StoredMnmv out;
  Json options = {{"source", run.source},
                  {"optimise_phi", run.options.optimise_phi}};
  // The session, its trials and its frame go in as one transaction: a kill
  // leaves all of it or none.
  auto batch = kb->BeginBatch();
  out.session_id = kb->BeginSession(record->id, "mnmv", options.dump());
  int64_t seq = 0;
  for (const auto& r : run.results) {
    database::TrialRecord t;
    t.session_id = out.session_id;
    t.seq = ++seq;
    t.params = {{"omega", r.omega}};
    t.metrics = {{"delta", r.best().delta}, {"residual", r.best().residual}};
    t.objective = r.best().delta;
    kb->AddTrial(t);
  }
  for (const auto& f : run.failures) {
    database::TrialRecord t;
    t.session_id = out.session_id;
    t.seq = ++seq;
    t.params = {{"omega", f.omega}};
    t.status = "failed";
    t.message = f.message;
    kb->AddTrial(t);
  }
  database::FrameRecord frame;
  frame.region_id = record->id;
  frame.session_id = out.session_id;
  frame.learner = "mnmv";
  frame.evaluations = static_cast<int64_t>(run.results.size());
  frame.bounds_json = MnmvJson(run);
  out.frame_id = kb->AddFrame(frame);
  kb->EndSession(out.session_id, database::SessionStatus::kFinished,
                 std::to_string(run.results.size()) + " frequencies bounded, " +
                     std::to_string(run.failures.size()) + " failed");
  batch.Commit();
  return out;
}

}  // namespace adaptune::engine
