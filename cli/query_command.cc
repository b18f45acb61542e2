// adaptune query: read the knowledge base (read-only, safe beside a running
// session); export and import.

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli/commands.h"
#include "database/knowledge_base.h"
#include "engine/learn_session.h"
#include "report/files.h"
#include "report/table.h"

namespace adaptune::cli {
namespace {

using database::KnowledgeBase;
using Json = nlohmann::ordered_json;
using report::FormatNumber;
using report::Table;
using Align = report::Table::Align;

struct QueryOptions {
  std::string what;
  std::string region;
  int64_t id = 0;
  std::string file;
  std::string output;
  int64_t frame = 0;
};

Json ParsedOrNull(const std::string& text) {
  return text.empty() ? Json(nullptr) : Json::parse(text);
}

Json Values(const database::NamedValues& v) {
  Json j = Json::object();
  for (const auto& [k, x] : v) j[k] = x;
  return j;
}
Json Values(const database::NamedOptionals& v) {
  Json j = Json::object();
  for (const auto& [k, x] : v) j[k] = x ? Json(*x) : Json(nullptr);
  return j;
}

std::string ParamsText(const database::NamedValues& v) {
  std::string out;
  for (const auto& [k, x] : v)
    out += (out.empty() ? "" : ", ") + k + "=" + FormatNumber(x);
  return out;
}

KnowledgeBase OpenForReading(const GlobalOptions& g) {
  database::OpenOptions o;
  o.read_only = true;
  return KnowledgeBase::Open(g.db, o);
}

void Print(const GlobalOptions& g,
           const Json& records,
           const std::string& human) {
  if (g.json) {
    std::cout << records.dump(2) << "\n";
  } else {
    std::cout << human;
  }
}

int Regions(const GlobalOptions& g) {
  auto kb = OpenForReading(g);
  Json out = Json::array();
  Table t({{"id", Align::kRight},
           {"name", Align::kLeft},
           {"plant", Align::kLeft},
           {"disturbance", Align::kLeft},
           {"frames", Align::kRight},
           {"current frames", Align::kLeft},
           {"description", Align::kLeft}});
  for (const auto& r : kb.ListRegions()) {
    const auto frames = kb.ListFrames(r.name);
    // The current frame per learner: each kind of knowledge (S_opt and its
    // sensitivities, uncertainty bounds, a learned input) has its own, and
    // "current_frame" is the S_opt one, which the supervisor uses.
    std::map<std::string, int64_t> per_learner;
    for (const auto& f : frames) {
      if (f.status == database::FrameStatus::kFinished)
        per_learner[f.learner] = std::max(per_learner[f.learner], f.id);
    }
    const auto current = kb.CurrentFrame(r.name, std::string("hooke-jeeves"));
    Json current_frames = Json::object();
    std::string current_text;
    for (const auto& [learner, id] : per_learner) {
      current_frames[learner] = id;
      current_text += (current_text.empty() ? "" : " ") + learner + ":" +
                      std::to_string(id);
    }
    out.push_back(
        {{"id", r.id},
         {"name", r.name},
         {"plant", r.plant},
         {"disturbance", r.disturbance},
         {"reference", Json::parse(r.reference_json)},
         {"description", r.description},
         {"created", r.created},
         {"frames", frames.size()},
         {"current_frame", current ? Json(current->id) : Json(nullptr)},
         {"current_frames", current_frames}});
    std::string description = r.description.size() > 60
                                  ? r.description.substr(0, 57) + "..."
                                  : r.description;
    t.AddRow({std::to_string(r.id), r.name, r.plant, r.disturbance,
              std::to_string(frames.size()),
              current_text.empty() ? "-" : current_text, description});
  }
  Print(g, out, t.Render());
  return 0;
}

Json FrameSummary(const database::FrameRecord& f) {
  auto OrNull = [](std::optional<double> v) {
    return v ? Json(*v) : Json(nullptr);
  };
  return {{"id", f.id},
          {"region", f.region},
          {"learner", f.learner},
          {"status", database::ToString(f.status)},
          {"created", f.created},
          {"session", f.session_id ? Json(*f.session_id) : Json(nullptr)},
          {"evaluations", f.evaluations},
          {"initial_pi", OrNull(database::ValueOf(f.initial_metrics, "pi"))},
          {"optimal_pi", OrNull(database::ValueOf(f.optimal_metrics, "pi"))},
          {"optimal", Values(f.optimal_params)}};
}

int Frames(const GlobalOptions& g, const QueryOptions& o) {
  auto kb = OpenForReading(g);
  if (!o.region.empty() && !kb.FindRegion(o.region)) {
    throw UsageError("--region: no region named '" + o.region + "' in " + g.db);
  }
  Json out = Json::array();
  Table t({{"id", Align::kRight},
           {"region", Align::kLeft},
           {"learner", Align::kLeft},
           {"status", Align::kLeft},
           {"evals", Align::kRight},
           {"PI start", Align::kRight},
           {"PI opt", Align::kRight},
           {"S_opt", Align::kLeft},
           {"created", Align::kLeft}});
  for (const auto& f :
       kb.ListFrames(o.region.empty() ? std::nullopt
                                      : std::optional<std::string>(o.region))) {
    out.push_back(FrameSummary(f));
    t.AddRow({std::to_string(f.id), f.region, f.learner,
              database::ToString(f.status), std::to_string(f.evaluations),
              FormatNumber(database::ValueOf(f.initial_metrics, "pi")),
              FormatNumber(database::ValueOf(f.optimal_metrics, "pi")),
              ParamsText(f.optimal_params), f.created});
  }
  Print(g, out, t.Render());
  return 0;
}

database::FrameRecord RequireFrame(const KnowledgeBase& kb,
                                   int64_t id,
                                   const GlobalOptions& g) {
  auto f = kb.GetFrame(id);
  if (!f) throw UsageError("no frame " + std::to_string(id) + " in " + g.db);
  return *f;
}

std::string SensitivityText(const database::FrameRecord& f) {
  std::vector<std::string> params, metrics;
  for (const auto& e : f.sensitivity) {
    if (std::find(params.begin(), params.end(), e.parameter) == params.end())
      params.push_back(e.parameter);
    if (std::find(metrics.begin(), metrics.end(), e.metric) == metrics.end())
      metrics.push_back(e.metric);
  }
  if (params.empty()) return "(no sensitivity table)\n";
  std::vector<std::pair<std::string, Align>> columns = {
      {"parameter", Align::kLeft}};
  for (const auto& m : metrics) columns.emplace_back(m, Align::kRight);
  for (const auto& m : metrics)
    columns.emplace_back("mean d" + m, Align::kRight);
  Table t(columns);
  for (const auto& p : params) {
    std::vector<std::string> row = {p};
    std::vector<std::string> signed_cells;
    for (const auto& m : metrics) {
      std::optional<double> magnitude,
          mean;  // absent: no step sampled this cell
      for (const auto& e : f.sensitivity) {
        if (e.parameter == p && e.metric == m &&
            (e.samples > 0 || e.magnitude != 0.0)) {
          magnitude = e.magnitude;
          mean = e.signed_mean;
        }
      }
      row.push_back(FormatNumber(magnitude, 3));
      signed_cells.push_back(FormatNumber(mean, 3));
    }
    row.insert(row.end(), signed_cells.begin(), signed_cells.end());
    t.AddRow(row);
  }
  return t.Render();
}

int Frame(const GlobalOptions& g, const QueryOptions& o) {
  auto kb = OpenForReading(g);
  const auto f = RequireFrame(kb, o.id, g);
  Json rec = FrameSummary(f);
  rec["initial"] = {{"params", Values(f.initial_params)},
                    {"metrics", Values(f.initial_metrics)}};
  rec["optimal"] = {{"params", Values(f.optimal_params)},
                    {"metrics", Values(f.optimal_metrics)}};
  Json sensitivity = Json::object();
  for (const auto& e : f.sensitivity)
    sensitivity[e.parameter][e.metric] = e.magnitude;
  rec["sensitivity"] = sensitivity;
  rec["rules"] = f.rules;
  rec["ilc"] = ParsedOrNull(f.ilc_json);
  rec["bounds"] = ParsedOrNull(f.bounds_json);
  rec["origin"] = f.origin;
  std::ostringstream h;
  h << "frame " << f.id << "  region " << f.region << "  learner " << f.learner
    << "  " << database::ToString(f.status) << "  " << f.created << "\n";
  if (f.session_id) h << "session " << *f.session_id << ", ";
  h << f.evaluations << " evaluations"
    << (f.origin.empty() ? "" : ", " + f.origin) << "\n\n";
  Table t({{"", Align::kLeft},
           {"parameters", Align::kLeft},
           {"rms", Align::kRight},
           {"me", Align::kRight},
           {"st", Align::kRight},
           {"pi", Align::kRight}});
  for (const auto& [label, params, metrics] :
       {std::tuple{"start", &f.initial_params, &f.initial_metrics},
        std::tuple{"S_opt", &f.optimal_params, &f.optimal_metrics}}) {
    t.AddRow({label, ParamsText(*params),
              FormatNumber(database::ValueOf(*metrics, "rms")),
              FormatNumber(database::ValueOf(*metrics, "me")),
              FormatNumber(database::ValueOf(*metrics, "st")),
              FormatNumber(database::ValueOf(*metrics, "pi"))});
  }
  if (f.optimal_params.empty() && f.sensitivity.empty() &&
      !f.bounds_json.empty()) {
    // An uncertainty frame: its bounds, not a parameter set.
    const Json& b = rec["bounds"];
    double lo = 1e300, hi = 0.0;
    size_t n = 0;
    if (b.is_object() && b.contains("bounds")) {
      for (const auto& x : b["bounds"]) {
        if (!x.contains("delta") || !x["delta"].is_number()) continue;
        lo = std::min(lo, x["delta"].get<double>());
        hi = std::max(hi, x["delta"].get<double>());
        ++n;
      }
    }
    h << "uncertainty bounds at " << n << " frequencies";
    if (n > 0)
      h << ", delta from " << FormatNumber(lo) << " to " << FormatNumber(hi);
    h << "\n";
    if (b.is_object() && b.contains("overbound") && b["overbound"].is_object())
      h << "uncertainty weight W(s) = "
        << b["overbound"].value("transfer_function", std::string("?")) << "\n";
    h << "(query frame " << f.id << " --json has them all)\n";
  } else if (f.optimal_params.empty() && f.sensitivity.empty() &&
             !f.ilc_json.empty()) {
    // A learning-control frame: the learned input and lifted model.
    const Json& ilc = rec["ilc"];
    const size_t steps =
        ilc.is_object() && ilc.contains("u") ? ilc["u"].size() : 0;
    h << "learned input of " << steps << " steps and a " << steps << " x "
      << steps << " lifted model P";
    if (ilc.is_object() && ilc.contains("sse") && !ilc["sse"].empty() &&
        ilc["sse"][0].get<double>() > 0.0) {
      h << "; SSE " << FormatNumber(ilc["sse"].front().get<double>()) << " -> "
        << FormatNumber(ilc["sse"].back().get<double>());
    }
    h << "\n(query frame " << f.id << " --json has them)\n";
  } else {
    h << t.Render() << "\n" << SensitivityText(f);
  }
  if (!f.rules.empty())
    h << "\n"
      << std::count(f.rules.begin(), f.rules.end(), '\n')
      << " lines of rules (query rules " << f.id << ")\n";
  Print(g, Json::array({rec}), h.str());
  return 0;
}

int Sensitivity(const GlobalOptions& g, const QueryOptions& o) {
  auto kb = OpenForReading(g);
  const auto f = RequireFrame(kb, o.id, g);
  Json out = Json::array();
  int64_t k = 0;
  for (const auto& e : f.sensitivity) {
    out.push_back({{"id", ++k},
                   {"frame", f.id},
                   {"parameter", e.parameter},
                   {"metric", e.metric},
                   {"magnitude", e.magnitude},
                   {"signed_mean", e.signed_mean},
                   {"samples", e.samples}});
  }
  Print(g, out,
        "sensitivity table of frame " + std::to_string(f.id) + " (" + f.region +
            ")\n" + SensitivityText(f));
  return 0;
}

int Rules(const GlobalOptions& g, const QueryOptions& o) {
  auto kb = OpenForReading(g);
  const auto f = RequireFrame(kb, o.id, g);
  Print(g,
        Json::array({{{"id", f.id}, {"region", f.region}, {"rules", f.rules}}}),
        f.rules.empty()
            ? "(frame " + std::to_string(f.id) + " has no generated rules)\n"
            : f.rules);
  return 0;
}

int Sessions(const GlobalOptions& g) {
  auto kb = OpenForReading(g);
  Json out = Json::array();
  Table t({{"id", Align::kRight},
           {"region", Align::kLeft},
           {"learner", Align::kLeft},
           {"status", Align::kLeft},
           {"trials", Align::kRight},
           {"started", Align::kLeft},
           {"finished", Align::kLeft},
           {"settings", Align::kLeft},
           {"message", Align::kLeft}});
  for (const auto& s : kb.ListSessions()) {
    out.push_back(
        {{"id", s.id},
         {"region", s.region},
         {"learner", s.learner},
         {"status", database::ToString(s.status)},
         {"started", s.started},
         {"finished", s.finished.empty() ? Json(nullptr) : Json(s.finished)},
         {"trials", s.trials},
         {"message", s.message},
         {"owner", s.owner},
         {"options", ParsedOrNull(s.options_json)}});
    t.AddRow({std::to_string(s.id), s.region, s.learner,
              database::ToString(s.status), std::to_string(s.trials), s.started,
              s.finished.empty() ? "-" : s.finished,
              engine::SearchOptionsBrief(s.options_json), s.message});
  }
  Print(g, out, t.Render());
  return 0;
}

// Why a trial failed, or that it repeated an earlier one.
std::string TrialReason(const database::TrialRecord& t) {
  const Json detail = Json::parse(t.detail_json, nullptr, false);
  std::string reason = t.message;
  if (detail.is_object() && detail.contains("cached_from") &&
      detail["cached_from"].is_number_integer()) {
    const std::string same =
        "same point as trial " +
        std::to_string(detail["cached_from"].get<int64_t>()) +
        ", not run again";
    reason = reason.empty() ? same : same + ": " + reason;
  }
  return reason;
}

int Trials(const GlobalOptions& g, const QueryOptions& o) {
  auto kb = OpenForReading(g);
  if (!kb.GetSession(o.id))
    throw UsageError("no session " + std::to_string(o.id) + " in " + g.db);
  Json out = Json::array();
  Table t({{"seq", Align::kRight},
           {"parameters", Align::kLeft},
           {"rms", Align::kRight},
           {"me", Align::kRight},
           {"st", Align::kRight},
           {"pi", Align::kRight},
           {"status", Align::kLeft},
           {"wall (ms)", Align::kRight},
           {"reason", Align::kLeft}});
  for (const auto& tr : kb.ListTrials(o.id)) {
    out.push_back(
        {{"id", tr.id},
         {"session", tr.session_id},
         {"seq", tr.seq},
         {"params", Values(tr.params)},
         {"metrics", Values(tr.metrics)},
         {"objective", tr.objective ? Json(*tr.objective) : Json(nullptr)},
         {"status", tr.status},
         {"message", tr.message},
         {"started", tr.started},
         {"wall_seconds", tr.wall_seconds},
         {"detail", ParsedOrNull(tr.detail_json)}});
    t.AddRow({std::to_string(tr.seq), ParamsText(tr.params),
              FormatNumber(database::ValueOf(tr.metrics, "rms")),
              FormatNumber(database::ValueOf(tr.metrics, "me")),
              FormatNumber(database::ValueOf(tr.metrics, "st")),
              FormatNumber(database::ValueOf(tr.metrics, "pi")), tr.status,
              FormatNumber(tr.wall_seconds * 1e3, 4), TrialReason(tr)});
  }
  Print(g, out, t.Render());
  return 0;
}

// A supervision's decisions, window by window: the region of the frame in
// use, how it was chosen, and each change with the rule that made it and why
// (the trials' detail, as the supervisor journaled them).
int Decisions(const GlobalOptions& g, const QueryOptions& o) {
  auto kb = OpenForReading(g);
  const auto session = kb.GetSession(o.id);
  if (!session)
    throw UsageError("no session " + std::to_string(o.id) + " in " + g.db);
  if (session->learner != "supervisor")
    throw UsageError("session " + std::to_string(o.id) + " is a " +
                     session->learner +
                     " session; query decisions shows a supervision's "
                     "(query trials shows any session's)");
  Json out = Json::array();
  Table t({{"window", Align::kRight},
           {"t (s)", Align::kRight},
           {"region", Align::kLeft},
           {"how", Align::kLeft},
           {"changes", Align::kLeft}});
  for (const auto& tr : kb.ListTrials(o.id)) {
    const Json detail = ParsedOrNull(tr.detail_json);
    const Json answer = detail.is_object() && detail.contains("answer")
                            ? detail["answer"]
                            : Json::object();
    const auto text = [](const Json& j, const char* key) {
      return j.contains(key) && j[key].is_string() ? j[key].get<std::string>()
                                                   : std::string();
    };
    const Json changes =
        answer.contains("changes") ? answer["changes"] : Json::array();
    out.push_back(
        {{"id", tr.id},
         {"window", tr.seq},
         {"t", detail.is_object() && detail.contains("t") ? detail["t"]
                                                          : Json(nullptr)},
         {"announced", text(detail, "announced")},
         {"region",
          answer.contains("region") ? answer["region"] : Json(nullptr)},
         {"how", text(answer, "how")},
         {"changes", changes},
         {"params",
          answer.contains("params") ? answer["params"] : Json(nullptr)}});
    std::string said;
    for (const auto& c : changes) {
      if (!said.empty()) said += "; ";
      said += text(c, "rule") + ": " + text(c, "param") + " " +
              FormatNumber(c.value("from", 0.0), 4) + " -> " +
              FormatNumber(c.value("to", 0.0), 4);
      if (!text(c, "reason").empty()) said += " (" + text(c, "reason") + ")";
    }
    t.AddRow(
        {std::to_string(tr.seq),
         detail.is_object() && detail.contains("t") && detail["t"].is_number()
             ? FormatNumber(detail["t"].get<double>())
             : "-",
         text(answer, "region"), text(answer, "how"),
         said.empty() ? "-" : said});
  }
  Print(g, out, t.Render());
  return 0;
}

// PRAGMA integrity_check, read-only: "ok", or what SQLite found (exit 1).
int Check(const GlobalOptions& g) {
  auto kb = OpenForReading(g);
  const std::string result = kb.IntegrityCheck();
  const auto sessions = kb.ListSessions();
  int64_t trials = 0;
  for (const auto& s : sessions) trials += s.trials;
  Print(g,
        Json::array({{{"id", 1},
                      {"integrity", result},
                      {"regions", kb.ListRegions().size()},
                      {"sessions", sessions.size()},
                      {"trials", trials},
                      {"frames", kb.ListFrames().size()}}}),
        g.db + ": " + result + " (" + std::to_string(sessions.size()) +
            " sessions, " + std::to_string(trials) + " trials)\n");
  return result == "ok" ? 0 : 1;
}

int Export(const GlobalOptions& g, const QueryOptions& o) {
  if (!o.output.empty()) report::CheckWritable(o.output, "--output");
  auto kb = OpenForReading(g);
  if (!o.region.empty() && !kb.FindRegion(o.region)) {
    throw UsageError("--region: no region named '" + o.region + "' in " + g.db);
  }
  if (o.frame != 0 && !kb.GetFrame(o.frame))
    throw UsageError("--frame: no frame " + std::to_string(o.frame));
  const std::string doc = kb.ExportJson(
      o.region.empty() ? std::nullopt : std::optional<std::string>(o.region),
      o.frame != 0 ? std::optional<int64_t>(o.frame) : std::nullopt);
  if (o.output.empty()) {
    std::cout << doc;
  } else {
    report::WriteFileAtomically(o.output, doc);
  }
  return 0;
}

int Import(const GlobalOptions& g, const QueryOptions& o) {
  std::ifstream in(o.file, std::ios::binary);
  if (!in) throw UsageError(o.file + ": cannot open the file for reading");
  std::ostringstream text;
  text << in.rdbuf();
  // Into a file that is not there yet: first into an empty knowledge base
  // in memory, as the new file would be, so that a bad file makes none.
  std::error_code ec;
  if (!database::IsServerAddress(g.db) && !std::filesystem::exists(g.db, ec))
    KnowledgeBase::Open(":memory:").ImportJson(text.str(), o.file);
  auto kb = KnowledgeBase::Open(g.db);
  const auto summary = kb.ImportJson(text.str(), o.file);
  Json out = Json::array();
  for (int64_t id : summary.frame_ids) {
    const auto f = kb.GetFrame(id);
    out.push_back({{"id", id},
                   {"region", f->region},
                   {"learner", f->learner},
                   {"origin", f->origin}});
  }
  std::ostringstream h;
  h << "imported " << summary.frames_added << " frame(s)";
  if (summary.frames_present > 0)
    h << ", " << summary.frames_present
      << " already present (not imported again)";
  h << "; regions: " << summary.regions_added << " added, "
    << summary.regions_matched << " already present\n";
  Print(g, out, h.str());
  return 0;
}

}  // namespace

Action RegisterQuery(CLI::App* app, GlobalOptions* global) {
  auto o = std::make_shared<QueryOptions>();
  app->add_flag("--json", global->json,
                "print a JSON array of records on standard output");
  app->require_subcommand(1);
  auto sub = [&](const char* name, const char* help) {
    CLI::App* s = app->add_subcommand(name, help);
    s->fallthrough();
    s->callback([o, name] { o->what = name; });
    return s;
  };
  sub("regions", "operating regions, their frames and current frame");
  sub("frames", "learned frames, oldest first")
      ->add_option("--region", o->region, "only this region");
  sub("frame", "one frame in full")
      ->add_option("ID", o->id, "frame id")
      ->required();
  sub("sensitivity", "a frame's sensitivity table")
      ->add_option("ID", o->id, "frame id")
      ->required();
  sub("rules", "a frame's generated tuning rules")
      ->add_option("ID", o->id, "frame id")
      ->required();
  sub("sessions", "learning sessions, oldest first");
  sub("check", "check the file's integrity (SQLite's integrity_check)");
  sub("trials", "the trials of one session")
      ->add_option("SESSION", o->id, "session id")
      ->required();
  sub("decisions",
      "a supervision's decisions per window: frame, how, changes and their "
      "rules")
      ->add_option("SESSION", o->id, "session id (learner supervisor)")
      ->required();
  CLI::App* exp =
      sub("export",
          "write regions and frames as JSON (all, one region, or one frame)");
  exp->add_option("--region", o->region, "only this region and its frames");
  exp->add_option("--frame", o->frame, "only this frame and its region");
  exp->add_option("--output,-o", o->output,
                  "write to FILE instead of standard output");
  sub("import", "add the regions and frames of an export file (all or nothing)")
      ->add_option("FILE", o->file, "export file (JSON)")
      ->required();
  return [o, global]() -> int {
    const GlobalOptions& g = *global;
    if (o->what == "regions") return Regions(g);
    if (o->what == "frames") return Frames(g, *o);
    if (o->what == "frame") return Frame(g, *o);
    if (o->what == "sensitivity") return Sensitivity(g, *o);
    if (o->what == "rules") return Rules(g, *o);
    if (o->what == "sessions") return Sessions(g);
    if (o->what == "trials") return Trials(g, *o);
    if (o->what == "decisions") return Decisions(g, *o);
    if (o->what == "export") return Export(g, *o);
    if (o->what == "check") return Check(g);
    if (o->what == "import") return Import(g, *o);
    throw UsageError(
        "query: name what to show (regions, frames, frame, sensitivity, rules, "
        "sessions, trials, decisions, check, export, import)");
  };
}

}  // namespace adaptune::cli
