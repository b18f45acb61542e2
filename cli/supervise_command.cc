// adaptune supervise: runs a scenario with the online supervisor steering S
// (frames and generated rules from the knowledge base) and again with S fixed
// at the starting values, and compares the two per region segment.

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>

#include "adaptive/scenario.h"
#include "cli/commands.h"
#include "database/knowledge_base.h"
#include "engine/live_supervision.h"
#include "engine/supervisor.h"
#include "report/files.h"
#include "report/svg_plot.h"
#include "report/table.h"

namespace adaptune::cli {
namespace {

using Json = nlohmann::ordered_json;
using report::FormatNumber;
using Align = report::Table::Align;

struct SuperviseCliOptions {
  std::string scenario = "builtin";
  std::string rules;
  std::string plot_file;
  bool print_scenario = false;
  bool all_firings = false;
  bool frames_only = false;
  std::string process;  // supervise a loop that runs elsewhere
  std::string region;   // --process: the region it starts in
  double timeout = 60.0;
};

Json Optional(const std::optional<double>& v) {
  return v ? Json(*v) : Json(nullptr);
}

Json WindowJson(const adaptive::WindowReport& w) {
  Json params = Json::object();
  for (const auto& name : w.params.names()) params[name] = w.params.Get(name);
  if (!w.metrics) return {{"params", params}, {"pi", nullptr}};
  return {{"params", params},    {"rms", w.metrics->rms},
          {"me", w.metrics->me}, {"st", w.metrics->st},
          {"pi", w.metrics->pi}, {"settled", w.metrics->settled}};
}

std::string Plot(const adaptive::Scenario& scenario,
                 const engine::SupervisedScenario& r) {
  report::Figure f;
  f.title = scenario.name + ": supervised against fixed S";
  f.panel_height = 170;
  f.x_label = "t (s)";
  const size_t every = 10;  // one point per 0.1 s at the built-in rate
  report::Series ym{"y_m (reference)", {}, {}, "#7f7f7f", true};
  report::Series ys{"y_p supervised", {}, {}, "#1f77b4", false};
  report::Series yf{"y_p fixed S", {}, {}, "#ff7f0e", false};
  for (size_t k = 0; k < r.supervised_samples.size(); k += every) {
    const auto& s = r.supervised_samples[k];
    ym.x.push_back(s.t);
    ym.y.push_back(s.y_m);
    ys.x.push_back(s.t);
    ys.y.push_back(s.y_p);
  }
  for (size_t k = 0; k < r.fixed_samples.size(); k += every) {
    yf.x.push_back(r.fixed_samples[k].t);
    yf.y.push_back(r.fixed_samples[k].y_p);
  }
  f.panels.push_back({"output", {ym, yf, ys}, false});

  // Each parameter in a panel of its own, as steps at the window ends, so
  // that parameters at equal values (or equal ratios) stay apart.
  for (const auto& name : scenario.parameters.names()) {
    report::Series s{name + " supervised", {}, {}, "#1f77b4", false};
    report::Series start{name + " fixed", {}, {}, "#ff7f0e", true};
    for (const auto& w : r.supervised) {
      const double v = w.params.Get(name);
      s.x.insert(s.x.end(), {w.t0, w.t1});
      s.y.insert(s.y.end(), {v, v});
      start.x.insert(start.x.end(), {w.t0, w.t1});
      start.y.insert(start.y.end(), {scenario.parameters.Get(name),
                                     scenario.parameters.Get(name)});
    }
    f.panels.push_back({name, {start, s}, false});
  }

  // Which region: the scenario's segment and the frame the supervisor used,
  // named on the axis.
  report::Panel regions{"region", {}, false};
  auto add_name = [&regions](const std::string& name) {
    if (!name.empty() &&
        std::find(regions.y_names.begin(), regions.y_names.end(), name) ==
            regions.y_names.end())
      regions.y_names.push_back(name);
  };
  for (const auto& seg : scenario.segments) add_name(seg.region);
  for (const auto& decision : r.decisions) add_name(decision.region);
  report::Series truth{"region of the scenario", {}, {}, "#7f7f7f", true};
  report::Series used{"region of the frame in use", {}, {}, "#2ca02c", false};
  auto index_of = [&](const std::string& region) {
    for (size_t k = 0; k < regions.y_names.size(); ++k)
      if (regions.y_names[k] == region) return static_cast<double>(k + 1);
    return std::numeric_limits<double>::quiet_NaN();  // no frame in use yet
  };
  std::string current;
  size_t d = 0;
  for (const auto& w : r.supervised) {
    while (d < r.decisions.size() && r.decisions[d].window < w.index)
      current = r.decisions[d++].region;
    const double seg = index_of(scenario.segments[w.segment].region);
    const double use = index_of(current);
    truth.x.insert(truth.x.end(), {w.t0, w.t1});
    truth.y.insert(truth.y.end(), {seg, seg});
    used.x.insert(used.x.end(), {w.t0, w.t1});
    used.y.insert(used.y.end(), {use, use});
  }
  regions.series = {truth, used};
  f.panels.push_back(std::move(regions));
  return report::RenderSvg(f);
}

// supervise --process: the loop is another process (engine/live_supervision.h).
int RunLive(const SuperviseCliOptions& o,
            const GlobalOptions& g,
            const adaptive::Scenario& scenario) {
  if (!(o.timeout > 0.0)) throw UsageError("--timeout must be positive");
  if (!o.region.empty())
    RequireKnowledgeBase(g.db, "--region: '" + o.region + "'");
  auto kb =
      database::KnowledgeBase::Open(g.db, {.existing = !o.region.empty()});
  engine::LiveSupervisionOptions options;
  options.command = o.process;
  options.timeout_s = o.timeout;
  options.supervisor.rules_file = o.rules;
  options.supervisor.tuning_rules = !o.frames_only;
  options.supervisor.explain_facts = false;
  if (!o.region.empty()) {
    const auto record = kb.FindRegion(o.region);
    if (!record)
      throw UsageError("--region: no region named '" + o.region + "' in " +
                       g.db);
    options.start = adaptive::ParseRegion(
        record->definition, "region '" + o.region + "' in " + g.db);
  } else {
    // The scenario's first region, and its envelope, as in-process.
    options.start = adaptive::ScenarioRegion(scenario, 0);
    options.supervisor.envelope = scenario.envelope;
  }
  // The scenario's regions may be announced, learned or not.
  if (o.region.empty() || o.scenario != "builtin") {
    for (int s = 0; s < static_cast<int>(scenario.segments.size()); ++s)
      options.regions.push_back(adaptive::ScenarioRegion(scenario, s));
  }
  const auto r = engine::SuperviseProcess(&kb, options);
  if (g.json) {
    Json decisions = Json::array();
    for (const auto& d : r.decisions)
      decisions.push_back({{"t", d.t},
                           {"window", d.window},
                           {"region", d.frame == 0 ? Json() : Json(d.region)},
                           {"how", d.how}});
    Json params = Json::object();
    for (const auto& name : r.last_sent.names())
      params[name] = r.last_sent.Get(name);
    std::cout << Json{{"session", r.session},
                      {"windows", r.windows},
                      {"status", r.ok ? "finished" : "failed"},
                      {"message", r.message},
                      {"decisions", decisions},
                      {"changes", r.changes.size()},
                      {"params", params},
                      {"notes", r.notes}}
                     .dump(2)
              << "\n";
  } else {
    for (const auto& note : r.notes)
      std::fprintf(stderr, "supervise: %s\n", note.c_str());
    std::printf(
        "session %lld (query trials %lld): %d windows answered, %zu parameter "
        "changes, %zu region decisions\n%s\n",
        static_cast<long long>(r.session), static_cast<long long>(r.session),
        r.windows, r.changes.size(), r.decisions.size(), r.message.c_str());
  }
  if (!r.ok) {
    std::fprintf(stderr, "supervise: %s\n", r.message.c_str());
    return 1;
  }
  return 0;
}

int RunSupervise(const SuperviseCliOptions& o, const GlobalOptions& g) {
  const adaptive::Scenario scenario =
      o.scenario == "builtin" ? adaptive::BuiltinScenario()
                              : adaptive::LoadScenarioFile(o.scenario);
  if (o.print_scenario) {
    std::cout << adaptive::ScenarioToToml(scenario);
    return 0;
  }
  if (!o.rules.empty() && !std::filesystem::is_regular_file(o.rules))
    throw UsageError("--rules: no such file: " + o.rules);
  if (!o.process.empty()) return RunLive(o, g, scenario);
  if (!o.region.empty()) throw UsageError("--region needs --process");
  if (!o.plot_file.empty()) report::CheckWritable(o.plot_file, "--plot");

  std::vector<std::string> notes;
  std::vector<engine::KnownRegion> known;
  if (!database::IsServerAddress(g.db) && !std::filesystem::exists(g.db)) {
    notes.push_back("no knowledge base at " + g.db + " (--db)");
  } else {
    database::OpenOptions ro;
    ro.read_only = true;
    const auto kb = database::KnowledgeBase::Open(g.db, ro);
    known = engine::LoadKnownRegions(kb, &notes);
  }
  engine::SupervisorOptions options;
  options.rules_file = o.rules;
  options.tuning_rules = !o.frames_only;
  options.explain_facts = g.json || o.all_firings;  // only they show facts
  const auto r = engine::RunSupervisedScenario(scenario, std::move(known),
                                               options, !o.plot_file.empty());
  notes.insert(notes.end(), r.notes.begin(), r.notes.end());
  if (!o.plot_file.empty())
    report::WriteFileAtomically(o.plot_file, Plot(scenario, r));

  struct SegmentRow {
    std::string region;
    double start, end;
    std::optional<double> supervised, fixed;
  };
  std::vector<SegmentRow> rows;
  for (int s = 0; s < static_cast<int>(scenario.segments.size()); ++s) {
    const int first = static_cast<int>(
        std::lround(scenario.segments[s].start / scenario.interval));
    const int last = static_cast<int>(
        std::lround(scenario.SegmentEnd(s) / scenario.interval));
    rows.push_back({scenario.segments[s].region, scenario.segments[s].start,
                    scenario.SegmentEnd(s),
                    adaptive::MeanPi(r.supervised, first, last),
                    adaptive::MeanPi(r.fixed, first, last)});
  }
  const int n = scenario.num_windows();
  const auto pi_supervised = adaptive::MeanPi(r.supervised, 0, n);
  const auto pi_fixed = adaptive::MeanPi(r.fixed, 0, n);

  if (g.json) {
    Json segments = Json::array();
    for (const auto& row : rows) {
      segments.push_back({{"region", row.region},
                          {"start", row.start},
                          {"end", row.end},
                          {"pi_supervised", Optional(row.supervised)},
                          {"pi_fixed", Optional(row.fixed)}});
    }
    Json trace = Json::array();
    for (const auto& e : r.trace) {
      Json change = Json::object(), reasons = Json::array();
      for (const auto& c : e.changes) {
        change[c.parameter] = {c.old_value, c.new_value};
        reasons.push_back(c.reason);
      }
      trace.push_back({{"t", e.t},
                       {"window", e.window},
                       {"rule", e.rule},
                       {"facts", e.facts},
                       {"change", change},
                       {"reasons", reasons}});
    }
    Json decisions = Json::array();
    for (const auto& d : r.decisions) {
      // "kept" before any frame: the starting parameters, no region.
      const bool none = d.frame == 0;
      decisions.push_back(
          {{"t", d.t},
           {"window", d.window},
           {"region", none ? Json() : Json(d.region)},
           {"frame", none ? Json() : Json(d.frame)},
           {"how", d.how},
           {"distance", d.how == "kept" ? Json() : Json(d.distance)}});
    }
    Json windows = Json::array();
    for (size_t i = 0; i < r.supervised.size(); ++i) {
      const auto& w = r.supervised[i];
      windows.push_back(
          {{"index", w.index},
           {"start", w.t0},
           {"end", w.t1},
           {"region", scenario.segments[w.segment].region},
           {"supervised", WindowJson(w)},
           {"fixed", i < r.fixed.size() ? WindowJson(r.fixed[i]) : Json()}});
    }
    Json doc = {{"scenario", scenario.name},
                {"pi_supervised", Optional(pi_supervised)},
                {"pi_fixed", Optional(pi_fixed)},
                {"segments", segments},
                {"trace", trace},
                {"decisions", decisions},
                {"windows", windows},
                {"notes", notes},
                {"supervisor_seconds", r.supervisor_seconds},
                {"simulation_seconds", r.simulation_seconds}};
    std::cout << doc.dump(2) << "\n";
    return 0;
  }

  for (const auto& note : notes)
    std::fprintf(stderr, "supervise: %s\n", note.c_str());
  std::printf(
      "scenario %s: %d windows of %s s (PI of a window: "
      "adaptive/metrics.h)\n\n",
      scenario.name.c_str(), n, FormatNumber(scenario.interval).c_str());
  report::Table regions({{"t (s)", Align::kRight},
                         {"region of the frame in use", Align::kLeft},
                         {"frame", Align::kRight},
                         {"how", Align::kLeft},
                         {"distance", Align::kRight}});
  for (const auto& d : r.decisions) {
    const bool none = d.frame == 0;  // kept: the starting parameters
    regions.AddRow({FormatNumber(d.t),
                    none ? "(starting parameters)" : d.region,
                    none ? "-" : std::to_string(d.frame), d.how,
                    d.how == "announced" || d.how == "kept"
                        ? ""
                        : FormatNumber(d.distance, 3)});
  }
  if (regions.size() > 0) std::printf("%s\n", regions.Render().c_str());

  report::Table t({{"segment", Align::kLeft},
                   {"start (s)", Align::kRight},
                   {"end (s)", Align::kRight},
                   {"PI supervised", Align::kRight},
                   {"PI fixed S", Align::kRight},
                   {"change", Align::kRight}});
  auto change = [](const std::optional<double>& a,
                   const std::optional<double>& b) {
    if (!a || !b || *b == 0.0) return std::string("-");
    char text[32];
    std::snprintf(text, sizeof(text), "%+.1f %%", 100.0 * (*a - *b) / *b);
    return std::string(text);
  };
  for (const auto& row : rows) {
    t.AddRow({row.region, FormatNumber(row.start), FormatNumber(row.end),
              FormatNumber(row.supervised), FormatNumber(row.fixed),
              change(row.supervised, row.fixed)});
  }
  t.AddRow({"overall", "0", FormatNumber(scenario.duration),
            FormatNumber(pi_supervised), FormatNumber(pi_fixed),
            change(pi_supervised, pi_fixed)});
  std::printf("%s\n", t.Render().c_str());

  int changes = 0;
  std::printf("%s\n", o.all_firings
                          ? "every rule firing:"
                          : "parameter changes (every firing: --all-firings; "
                            "with the facts: --json):");
  for (const auto& e : r.trace) {
    if (e.changes.empty() && !o.all_firings) continue;
    std::printf("  t = %6.1f s  %s\n", e.t, e.rule.c_str());
    for (const auto& c : e.changes) {
      ++changes;
      std::printf("      %s: %s -> %s  (%s)\n", c.parameter.c_str(),
                  FormatNumber(c.old_value).c_str(),
                  FormatNumber(c.new_value).c_str(), c.reason.c_str());
    }
    if (o.all_firings) {
      for (const auto& f : e.facts)
        std::printf("      matched %s\n", f.c_str());
    }
  }
  std::printf(
      "\n%d parameter changes, %zu rule firings; %.3f s in the supervisor, "
      "%.3f s simulating\n",
      changes, r.trace.size(), r.supervisor_seconds, r.simulation_seconds);
  return 0;
}

}  // namespace

Action RegisterSupervise(CLI::App* app, GlobalOptions* global) {
  auto o = std::make_shared<SuperviseCliOptions>();
  app->add_option("--scenario", o->scenario,
                  "scenario file (TOML), or builtin");
  app->add_flag("--print-scenario", o->print_scenario,
                "print the scenario as an editable TOML file and stop");
  app->add_option("--rules", o->rules,
                  "the supervisor's hand-written rules (default: "
                  "kb/supervisor.clp)");
  app->add_option("--plot", o->plot_file,
                  "draw output, parameters and regions against time (SVG)");
  app->add_flag("--frames-only", o->frames_only,
                "send each region's S_opt but load no generated tuning rules "
                "(to see what the rules add)");
  app->add_option("--process", o->process,
                  "supervise a loop that runs elsewhere: CMD, started once "
                  "(/bin/sh -c), reports each window and applies the answer "
                  "(JSON lines, INTERFACE.md)");
  app->add_option("--region", o->region,
                  "--process: the region the loop starts in (default: the "
                  "scenario's first)");
  app->add_option("--timeout", o->timeout,
                  "--process: seconds a window's report may take");
  app->add_flag("--all-firings", o->all_firings,
                "print every rule firing and its facts, not only changes");
  app->add_flag("--json", global->json,
                "print one JSON document on standard output");
  return [o, global] { return RunSupervise(*o, *global); };
}

}  // namespace adaptune::cli
