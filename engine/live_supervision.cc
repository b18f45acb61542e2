#include "engine/live_supervision.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "engine/journal.h"
#include "engine/process_evaluator.h"

namespace adaptune::engine {
namespace {

using Json = nlohmann::ordered_json;

// A report the loop sent, or why it is not one.
struct Report {
  double t = 0.0;
  adaptive::Metrics metrics;
  std::string region;  // "" = none announced
  bool has_signature = false;
  adaptive::Signature signature;
};

bool Finite(const Json& j, const char* key, double* out, std::string* why) {
  const auto it = j.find(key);
  if (it == j.end()) {
    *why = std::string("the report has no \"") + key + "\"";
    return false;
  }
  if (!it->is_number() || !std::isfinite(it->get<double>())) {
    *why = std::string("\"") + key + "\" is not a finite number: " + it->dump();
    return false;
  }
  *out = it->get<double>();
  return true;
}

bool ParseReport(const std::string& line,
                 const adaptive::PerformanceWeights& weights,
                 Report* r,
                 std::string* why) {
  const Json j = Json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    *why = "the report is not a JSON object: " +
           (line.size() > 200 ? line.substr(0, 200) + "..." : line);
    return false;
  }
  auto& m = r->metrics;
  if (!Finite(j, "t", &r->t, why) || !Finite(j, "rms", &m.rms, why) ||
      !Finite(j, "me", &m.me, why) || !Finite(j, "st", &m.st, why))
    return false;
  if (m.rms < 0 || m.me < 0 || m.st < 0) {
    *why = "rms, me and st must not be negative";
    return false;
  }
  m.pi = adaptive::PerformanceIndex(m.rms, m.me, m.st, weights);
  m.settled = true;
  if (const auto it = j.find("region"); it != j.end()) {
    if (!it->is_string() || it->get<std::string>().empty()) {
      *why = "\"region\" must be a region's name";
      return false;
    }
    r->region = it->get<std::string>();
  }
  if (const auto it = j.find("signature"); it != j.end()) {
    if (!it->is_object()) {
      *why = "\"signature\" must be an object";
      return false;
    }
    auto& s = r->signature;
    if (!Finite(*it, "reference_omega", &s.reference_omega, why) ||
        !Finite(*it, "reference_zeta", &s.reference_zeta, why) ||
        !Finite(*it, "effort_rms", &s.effort_rms, why) ||
        !Finite(*it, "effort_frequency", &s.effort_frequency, why) ||
        !Finite(*it, "effort_line_share", &s.effort_line_share, why)) {
      *why = "signature: " + *why;
      return false;
    }
    r->has_signature = true;
  }
  return true;
}

// The changes of the firings from `first` on, with the rule that made each.
Json ChangesSince(const std::vector<TraceEntry>& firings, size_t first) {
  Json list = Json::array();
  for (size_t i = first; i < firings.size(); ++i) {
    for (const auto& c : firings[i].changes)
      list.push_back({{"rule", firings[i].rule},
                      {"param", c.parameter},
                      {"from", c.old_value},
                      {"to", c.new_value},
                      {"reason", c.reason}});
  }
  return list;
}

Json Answer(const adaptive::ControllerParameters& S,
            const std::string& region,
            const std::string& how,
            const Json* changes) {
  Json params = Json::object();
  for (const auto& name : S.names()) params[name] = S.Get(name);
  Json out = {{"params", params}, {"region", region}, {"how", how}};
  if (changes != nullptr) out["changes"] = *changes;
  return out;
}

}  // namespace

LiveSupervision SuperviseProcess(database::KnowledgeBase* kb,
                                 const LiveSupervisionOptions& options) {
  LiveSupervision out;
  const adaptive::Region& start = options.start;
  const auto weights = start.performance.weights;
  std::vector<std::string> load_notes;
  Supervisor supervisor(LoadKnownRegions(*kb, &load_notes), start.parameters,
                        weights, options.supervisor);
  adaptive::ControllerParameters S = start.parameters;
  auto apply = [&S](const std::vector<ParameterChange>& changes) {
    for (const auto& c : changes) S.Set(c.parameter, c.new_value);
  };

  const auto region = StoredOrNew(*kb, RegionRecordOf(start));
  const int64_t region_id = kb->EnsureRegion(region);
  const Json session_options = {{"command", options.command},
                                {"timeout_s", options.timeout_s}};
  out.session = kb->BeginSession(region_id, "supervisor", session_options.dump());

  // The regions the loop may announce: those given, then those the
  // knowledge base defines.
  std::vector<adaptive::Region> announced_regions;
  announced_regions.reserve(1024 + options.regions.size());  // stable
  announced_regions.insert(announced_regions.end(), options.regions.begin(),
                           options.regions.end());
  auto find_region = [&](const std::string& name) -> const adaptive::Region* {
    for (const auto& r : announced_regions)
      if (r.name == name) return &r;
    const auto record = kb->FindRegion(name);
    if (!record || announced_regions.size() == announced_regions.capacity())
      return nullptr;
    try {
      announced_regions.push_back(adaptive::ParseRegion(
          record->definition, "region '" + name + "' in " + kb->path()));
    } catch (const std::exception&) {
      return nullptr;
    }
    return &announced_regions.back();
  };

  size_t decisions_seen = 0;
  auto how_now = [&]() -> std::string {
    const auto& d = supervisor.decisions();
    std::string how = "kept";
    if (d.size() > decisions_seen) how = d.back().how;
    decisions_seen = d.size();
    return how;
  };
  apply(supervisor.Start(&start));
  out.last_sent = S;
  std::string active = supervisor.active_region().empty()
                           ? start.name
                           : supervisor.active_region();
  std::string message = Answer(S, active, how_now(), nullptr).dump();

  LineProcess process(options.command, options.timeout_s, options.directory,
                      "loop");
  const adaptive::Region* in_force = &start;  // the announcement in force
  double last_t = -std::numeric_limits<double>::infinity();
  for (int k = 0;; ++k) {
    std::string line, status, why;
    const auto t0 = std::chrono::steady_clock::now();
    if (!process.Exchange(message, &line, &status, &why)) {
      // Closing its output after a whole answer, with exit status 0, is how
      // the loop ends the supervision.
      const bool clean =
          status == "exited" &&
          (why.find("(exit status 0) before answering") != std::string::npos ||
           why.find("closed its output and kept running") != std::string::npos);
      out.ok = clean;
      out.message = clean ? "the loop closed its output after " +
                                std::to_string(k) + " windows"
                          : why;
      break;
    }
    Report r;
    if (!ParseReport(line, weights, &r, &why)) {
      out.ok = false;
      out.message = "window " + std::to_string(k + 1) + ": " + why;
      break;
    }
    if (!(r.t > last_t)) {
      out.ok = false;
      out.message = "window " + std::to_string(k + 1) + ": t = " +
                    Json(r.t).dump() + " is not after the last window's " +
                    Json(last_t).dump();
      break;
    }
    adaptive::WindowReport w;
    w.index = k;
    w.t0 = std::isfinite(last_t) ? last_t : 0.0;
    w.t1 = r.t;
    w.params = S;
    w.metrics = r.metrics;
    w.observed = r.signature;
    last_t = r.t;
    if (!r.region.empty()) {
      const adaptive::Region* named = find_region(r.region);
      if (named == nullptr) {
        out.notes.push_back("window " + std::to_string(k + 1) + ": region '" +
                            r.region +
                            "' is not in the knowledge base; not taken as "
                            "announced");
      } else {
        in_force = named;
      }
    } else if (r.has_signature) {
      in_force = nullptr;  // identify from the signature
    }
    const size_t fired = supervisor.firings().size();
    const auto changes = supervisor.Cycle(w, in_force);
    apply(changes);
    const Json made = ChangesSince(supervisor.firings(), fired);
    const std::string how = how_now();
    active = supervisor.active_region().empty() ? active
                                                : supervisor.active_region();
    database::TrialRecord trial;
    trial.session_id = out.session;
    trial.seq = k + 1;
    trial.params = ParamsOf(w.params);
    trial.metrics = {{"rms", r.metrics.rms},
                     {"me", r.metrics.me},
                     {"st", r.metrics.st},
                     {"pi", r.metrics.pi}};
    trial.objective = r.metrics.pi;
    trial.started = database::NowUtc();
    trial.wall_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
    const Json answer = Answer(S, active, how, &made);
    trial.detail_json =
        Json{{"t", r.t}, {"announced", r.region}, {"answer", answer}}.dump();
    kb->AddTrial(trial);
    out.changes.insert(out.changes.end(), changes.begin(), changes.end());
    out.windows = k + 1;
    out.last_sent = S;
    message = answer.dump();
  }
  out.decisions = supervisor.decisions();
  out.notes.insert(out.notes.begin(), supervisor.notes().begin(),
                   supervisor.notes().end());
  kb->EndSession(out.session,
                 out.ok ? database::SessionStatus::kFinished
                        : database::SessionStatus::kFailed,
                 out.message);
  return out;
}

}  // namespace adaptune::engine
