#include "engine/live_supervision.h"

#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "engine/journal.h"
#include "engine/process_evaluator.h"

namespace adaptune::engine {
namespace {

using Json = nlohmann::ordered_json;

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

// A report line of the loop as a window, or why it is not one.
bool ParseReport(const std::string& line, WindowInput* w, std::string* why) {
  const Json j = Json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    *why = "the report is not a JSON object: " +
           (line.size() > 200 ? line.substr(0, 200) + "..." : line);
    return false;
  }
  if (!Finite(j, "t", &w->t, why) || !Finite(j, "rms", &w->rms, why) ||
      !Finite(j, "me", &w->me, why) || !Finite(j, "st", &w->st, why))
    return false;
  if (const auto it = j.find("region"); it != j.end()) {
    if (!it->is_string() || it->get<std::string>().empty()) {
      *why = "\"region\" must be a region's name";
      return false;
    }
    w->region = it->get<std::string>();
  }
  if (const auto it = j.find("signature"); it != j.end()) {
    if (!it->is_object()) {
      *why = "\"signature\" must be an object";
      return false;
    }
    adaptive::Signature s;
    if (!Finite(*it, "reference_omega", &s.reference_omega, why) ||
        !Finite(*it, "reference_zeta", &s.reference_zeta, why) ||
        !Finite(*it, "effort_rms", &s.effort_rms, why) ||
        !Finite(*it, "effort_frequency", &s.effort_frequency, why) ||
        !Finite(*it, "effort_line_share", &s.effort_line_share, why)) {
      *why = "signature: " + *why;
      return false;
    }
    w->signature = s;
  }
  return true;
}

Json ChangesJson(const Decision& d) {
  Json list = Json::array();
  for (const auto& c : d.changes)
    list.push_back({{"rule", c.rule},
                    {"param", c.parameter},
                    {"from", c.from},
                    {"to", c.to},
                    {"reason", c.reason}});
  return list;
}

Json Answer(const Decision& d, bool with_changes) {
  Json params = Json::object();
  for (const auto& name : d.params.names()) params[name] = d.params.Get(name);
  Json out = {{"params", params}, {"region", d.region}, {"how", d.how}};
  if (with_changes) out["changes"] = ChangesJson(d);
  return out;
}

}  // namespace

struct OnlineSupervisor::Impl {
  database::KnowledgeBase* kb = nullptr;
  LiveSupervisionOptions options;
  std::unique_ptr<Supervisor> supervisor;
  adaptive::ControllerParameters S;
  Decision first;
  int64_t session = 0;
  int windows = 0;
  bool ended = false;
  double last_t = -std::numeric_limits<double>::infinity();
  // The regions the loop may announce: those given, then those the
  // knowledge base defines (reserved: pointers handed out stay valid).
  std::vector<adaptive::Region> regions;
  const adaptive::Region* in_force = nullptr;  // the announcement in force
  size_t decisions_seen = 0;
  std::vector<std::string> notes;

  const adaptive::Region* Find(const std::string& name) {
    for (const auto& r : regions)
      if (r.name == name) return &r;
    const auto record = kb->FindRegion(name);
    if (!record || regions.size() == regions.capacity()) return nullptr;
    try {
      regions.push_back(adaptive::ParseRegion(
          record->definition, "region '" + name + "' in " + kb->path()));
    } catch (const std::exception&) {
      return nullptr;
    }
    return &regions.back();
  }

  // The decision now: S, the frame in use, how it was chosen at this step,
  // and the changes of the firings since the last call, which are then
  // dropped (they are this step's, read into its decision and journaled), so
  // the supervisor's memory stays flat however long the loop runs.
  Decision Now() {
    Decision d;
    d.params = S;
    d.region = supervisor->active_region();
    const auto& decisions = supervisor->decisions();
    d.how = decisions.size() > decisions_seen ? decisions.back().how : "kept";
    decisions_seen = decisions.size();
    for (const auto& f : supervisor->firings()) {
      for (const auto& c : f.changes)
        d.changes.push_back(
            {f.rule, c.parameter, c.reason, c.old_value, c.new_value});
    }
    supervisor->ForgetFirings();
    return d;
  }

  void Apply(const std::vector<ParameterChange>& changes) {
    for (const auto& c : changes) S.Set(c.parameter, c.new_value);
  }
};

OnlineSupervisor::OnlineSupervisor(database::KnowledgeBase* kb,
                                   const LiveSupervisionOptions& options,
                                   const std::string& session_options_json)
    : impl_(std::make_unique<Impl>()) {
  auto& m = *impl_;
  m.kb = kb;
  m.options = options;
  const adaptive::Region& start = m.options.start;
  std::vector<std::string> load_notes;
  m.supervisor = std::make_unique<Supervisor>(
      LoadKnownRegions(*kb, &load_notes), start.parameters,
      start.performance.weights, m.options.supervisor);
  m.notes = load_notes;
  m.S = start.parameters;
  m.regions.reserve(1024 + m.options.regions.size());
  m.regions.insert(m.regions.end(), m.options.regions.begin(),
                   m.options.regions.end());
  const auto region = StoredOrNew(*kb, RegionRecordOf(start));
  m.session = kb->BeginSession(kb->EnsureRegion(region), "supervisor",
                               session_options_json);
  m.in_force = &m.options.start;
  m.Apply(m.supervisor->Start(&m.options.start));
  m.first = m.Now();
  if (m.first.region.empty()) m.first.region = start.name;
}

OnlineSupervisor::~OnlineSupervisor() {
  if (impl_->ended) return;
  // Not ended by the program: finished after its windows, or failed when an
  // exception is taking it down.
  const bool unwinding = std::uncaught_exceptions() > 0;
  try {
    End(!unwinding,
        unwinding
            ? "ended by an exception after " + std::to_string(impl_->windows) +
                  " windows"
            : "ended after " + std::to_string(impl_->windows) + " windows");
  } catch (...) {
    // A destructor does not throw; the session then reads as interrupted.
  }
}

const Decision& OnlineSupervisor::start() const { return impl_->first; }

Decision OnlineSupervisor::Step(const WindowInput& in) {
  auto& m = *impl_;
  const std::string at = "window " + std::to_string(m.windows + 1) + ": ";
  for (double v : {in.t, in.rms, in.me, in.st}) {
    if (!std::isfinite(v))
      throw std::invalid_argument(at + "t, rms, me and st must be finite");
  }
  if (in.rms < 0 || in.me < 0 || in.st < 0)
    throw std::invalid_argument(at + "rms, me and st must not be negative");
  if (!(in.t > m.last_t)) {
    throw std::invalid_argument(at + "t = " + Json(in.t).dump() +
                                " is not after the last window's " +
                                Json(m.last_t).dump());
  }
  const auto t0 = std::chrono::steady_clock::now();
  const auto& weights = m.options.start.performance.weights;
  adaptive::WindowReport w;
  w.index = m.windows;
  w.t0 = std::isfinite(m.last_t) ? m.last_t : 0.0;
  w.t1 = in.t;
  w.params = m.S;
  adaptive::Metrics metrics;
  metrics.rms = in.rms;
  metrics.me = in.me;
  metrics.st = in.st;
  metrics.pi = adaptive::PerformanceIndex(in.rms, in.me, in.st, weights);
  metrics.settled = true;
  w.metrics = metrics;
  if (in.signature) w.observed = *in.signature;
  m.last_t = in.t;
  if (!in.region.empty()) {
    const adaptive::Region* named = m.Find(in.region);
    if (named == nullptr) {
      m.notes.push_back(at + "region '" + in.region +
                        "' is defined neither by the knowledge base nor the "
                        "scenario; not taken as announced");
    } else {
      m.in_force = named;
    }
  } else if (in.signature) {
    m.in_force = nullptr;  // identify from the signature
  }
  m.Apply(m.supervisor->Cycle(w, m.in_force));
  Decision d = m.Now();
  if (d.region.empty()) d.region = m.first.region;
  database::TrialRecord trial;
  trial.session_id = m.session;
  trial.seq = m.windows + 1;
  trial.params = ParamsOf(w.params);
  trial.metrics = {{"rms", metrics.rms},
                   {"me", metrics.me},
                   {"st", metrics.st},
                   {"pi", metrics.pi}};
  trial.objective = metrics.pi;
  trial.started = database::NowUtc();
  trial.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  trial.detail_json =
      Json{{"t", in.t}, {"announced", in.region}, {"answer", Answer(d, true)}}
          .dump();
  m.kb->AddTrial(trial);
  ++m.windows;
  return d;
}

void OnlineSupervisor::End(bool ok, const std::string& message) {
  if (impl_->ended) return;
  impl_->ended = true;
  impl_->kb->EndSession(impl_->session,
                        ok ? database::SessionStatus::kFinished
                           : database::SessionStatus::kFailed,
                        message);
}

int64_t OnlineSupervisor::session() const { return impl_->session; }
int OnlineSupervisor::windows() const { return impl_->windows; }
const Supervisor& OnlineSupervisor::supervisor() const {
  return *impl_->supervisor;
}
const std::vector<std::string>& OnlineSupervisor::notes() const {
  return impl_->notes;
}

LiveSupervision SuperviseProcess(database::KnowledgeBase* kb,
                                 const LiveSupervisionOptions& options) {
  LiveSupervision out;
  const Json session_options = {{"command", options.command},
                                {"timeout_s", options.timeout_s}};
  OnlineSupervisor online(kb, options, session_options.dump());
  out.session = online.session();
  Decision decision = online.start();
  out.last_sent = decision.params;
  std::string message = Answer(decision, false).dump();
  LineProcess process(options.command, options.timeout_s, options.directory,
                      "loop");
  for (int k = 0;; ++k) {
    std::string line, status, why;
    if (!process.Exchange(message, &line, &status, &why)) {
      // Closing its output after a whole answer, with exit status 0, is how
      // the loop ends the supervision.
      const bool clean = status == "exited" && process.closed_cleanly();
      out.ok = clean;
      out.message = clean ? "the loop closed its output after " +
                                std::to_string(k) + " windows"
                          : why;
      break;
    }
    WindowInput w;
    if (!ParseReport(line, &w, &why)) {
      out.ok = false;
      out.message = "window " + std::to_string(k + 1) + ": " + why;
      break;
    }
    try {
      decision = online.Step(w);
    } catch (const std::invalid_argument& e) {
      out.ok = false;
      out.message = e.what();
      break;
    }
    for (const auto& c : decision.changes)
      out.changes.push_back({c.parameter, c.from, c.to, c.reason});
    out.windows = k + 1;
    out.last_sent = decision.params;
    message = Answer(decision, true).dump();
  }
  online.End(out.ok, out.message);
  out.decisions = online.supervisor().decisions();
  out.notes = online.supervisor().notes();
  out.notes.insert(out.notes.end(), online.notes().begin(),
                   online.notes().end());
  return out;
}

}  // namespace adaptune::engine
