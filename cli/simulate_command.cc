// adaptune simulate: one experiment on a region (the built-in antenna region by
// default).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "adaptive/closed_loop.h"
#include "cli/commands.h"
#include "database/knowledge_base.h"
#include "engine/evaluator_region.h"
#include "engine/journal.h"
#include "engine/process_evaluator.h"
#include "report/files.h"
#include "report/svg_plot.h"
#include "report/table.h"

namespace adaptune::cli {
namespace {

struct SimulateOptions {
  std::string region_file;
  bool print_region = false;
  std::string set;
  bool open_loop = false;
  std::string trace_file;
  std::string plot_file;
  std::string method;
  double horizon = 0.0;
  bool record = false;
};

// Parses "sigma1=0.3,L=60" into name-value pairs; each value must be a finite
// number.
std::vector<std::pair<std::string, double>> ParseSet(const std::string& text) {
  std::vector<std::pair<std::string, double>> out;
  std::stringstream items(text);
  std::string item;
  while (std::getline(items, item, ',')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos)
      throw UsageError("--set: expected NAME=VALUE, got '" + item + "'");
    const std::string name = item.substr(0, eq), value = item.substr(eq + 1);
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size() ||
        !std::isfinite(v)) {
      throw UsageError("--set: the value of '" + name +
                       "' must be a finite number, got '" + value + "'");
    }
    out.emplace_back(name, v);
  }
  return out;
}

// A value --set gives must lie within the parameter's declared bounds.
void CheckWithinBounds(const std::string& name,
                       double value,
                       const config::ParameterLimits& limits) {
  if (const std::string why = config::OutOfBounds(name, value, limits);
      !why.empty())
    throw UsageError("--set: " + why);
}

void ApplySet(const std::string& text, adaptive::ControllerParameters* S) {
  for (const auto& [name, v] : ParseSet(text)) {
    try {
      S->Get(name);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--set: ") + e.what());
    }
    CheckWithinBounds(name, v, S->Limits(name));
    S->Set(name, v);
  }
}

void ApplySet(const std::string& text, engine::EvaluatorRegion* rig) {
  for (const auto& [key, v] : ParseSet(text)) {
    const std::string name = key;  // a structured binding: not capturable
    auto it = std::find_if(rig->parameters.begin(), rig->parameters.end(),
                           [&](const auto& p) { return p.name == name; });
    if (it == rig->parameters.end()) {
      std::string names;
      for (const auto& p : rig->parameters)
        names += (names.empty() ? "" : ", ") + p.name;
      throw UsageError("--set: unknown parameter '" + name +
                       "' (the region's parameters: " + names + ")");
    }
    CheckWithinBounds(name, v, it->limits);
    it->initial = v;
  }
}

// One experiment of an external evaluator region: its metrics and PI (exit
// 0), or the failure and its reason (exit 1).
int RunEvaluatorExperiment(const SimulateOptions& o,
                           const GlobalOptions& global) {
  for (const auto& [given, option] :
       {std::pair{o.open_loop, "--open-loop"},
        std::pair{!o.trace_file.empty(), "--trace"},
        std::pair{!o.plot_file.empty(), "--plot"},
        std::pair{!o.method.empty(), "--method"},
        std::pair{o.horizon > 0.0, "--horizon"},
        std::pair{o.record, "--record"}}) {
    if (given)
      throw UsageError(std::string("simulate: ") + option +
                       " is for built-in plants, not an evaluator region");
  }
  engine::EvaluatorRegion rig = engine::LoadEvaluatorRegion(o.region_file);
  if (!o.set.empty()) ApplySet(o.set, &rig);
  if (o.print_region) {
    std::cout << engine::EvaluatorRegionToToml(rig);
    return 0;
  }
  std::vector<std::string> names;
  for (const auto& p : rig.parameters) names.push_back(p.name);
  const std::string dir = std::filesystem::absolute(o.region_file)
                              .parent_path()
                              .lexically_normal()
                              .string();
  const auto start = std::chrono::steady_clock::now();
  engine::ExperimentOutcome out;
  {
    engine::ProcessEvaluator evaluator(
        rig.command, rig.timeout_s, rig.weights, names, dir,
        static_cast<size_t>(rig.max_reply_mib * (1 << 20)));
    out = evaluator.Evaluate(rig.Initial());
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  auto metric = [&out](double x) {
    return out.ok ? nlohmann::json(x) : nlohmann::json(nullptr);
  };
  if (global.json) {
    nlohmann::ordered_json params = nlohmann::ordered_json::object();
    for (const auto& p : rig.parameters) params[p.name] = p.initial;
    const nlohmann::ordered_json doc = {
        {"region", rig.name},
        {"params", params},
        {"rms", metric(out.rms)},
        {"me", metric(out.me)},
        {"st", metric(out.st)},
        {"pi", metric(out.pi)},
        {"settled", nullptr},  // the evaluator protocol does not say
        {"status", out.ok ? "ok" : out.status},
        {"message", out.message},
        {"wall_seconds", wall}};
    std::cout << doc.dump(2) << "\n";
  } else {
    std::string params;
    for (const auto& p : rig.parameters)
      params += (params.empty() ? "" : ", ") + p.name + " = " +
                report::FormatNumber(p.initial, 6);
    std::printf("region      %s  (evaluator: %s)\n", rig.name.c_str(),
                report::OneLine(rig.command).c_str());
    std::printf("parameters  %s\n", params.c_str());
    if (out.ok) {
      std::printf("\n  %-6s %12s\n", "metric", "value");
      const char* labels[] = {"PI", "RMS", "ME", "ST"};
      const double values[] = {out.pi, out.rms, out.me, out.st};
      for (int i = 0; i < 4; ++i)
        std::printf("  %-6s %12.6g\n", labels[i], values[i]);
      std::printf("\n(one experiment, %.3g s)\n", wall);
    }
  }
  if (!out.ok) {
    std::fprintf(stderr, "adaptune: the experiment failed (%s): %s\n",
                 out.status.c_str(), report::OneLine(out.message).c_str());
    return 1;
  }
  return 0;
}

nlohmann::json Nullable(const std::optional<adaptive::Metrics>& m,
                        double adaptive::Metrics::*field) {
  return m ? nlohmann::json((*m).*field) : nlohmann::json(nullptr);
}

// Channel names: "y_p" for one, "y_p_1", "y_p_2", ... for more.
std::vector<std::string> Channels(const std::string& base, long n) {
  std::vector<std::string> out;
  for (long i = 0; i < n; ++i) {
    std::string name = base;
    if (n > 1) {
      name += '_';
      name += std::to_string(i + 1);
    }
    out.push_back(name);
  }
  return out;
}

std::string TraceCsv(const adaptive::RunResult& r, bool modal) {
  std::ostringstream out;
  out.precision(10);
  const long q = r.trace.empty() ? 1 : r.trace.front().y_p_all.size();
  const long m = r.trace.empty() ? 1 : r.trace.front().u_p_all.size();
  out << "t";
  for (const char* base : {"y_p", "y_m", "e_y"}) {
    for (const auto& c : Channels(base, q)) out << "," << c;
  }
  for (const auto& c : Channels("u_p", m)) out << "," << c;
  if (modal) out << ",deflection";
  const int n =
      r.trace.empty() ? 0 : static_cast<int>(r.trace.front().K.size()) / 2;
  const char* names[] = {"e_y", "y_m", "ydot_m", "u_m"};
  for (const char* part : {"KI", "KP"}) {
    for (int i = 0; i < n; ++i)
      out << "," << part << "_"
          << (n == 4 ? names[i] : std::to_string(i).c_str());
  }
  out << "\n";
  for (const auto& s : r.trace) {
    out << s.t;
    for (long i = 0; i < q; ++i) out << "," << s.y_p_all[i];
    for (long i = 0; i < q; ++i) out << "," << s.y_m_all[i];
    for (long i = 0; i < q; ++i) out << "," << s.y_m_all[i] - s.y_p_all[i];
    for (long i = 0; i < m; ++i) out << "," << s.u_p_all[i];
    if (modal) out << "," << s.deflection;
    for (int i = 0; i < s.K.size(); ++i) out << "," << s.K[i];
    out << "\n";
  }
  return out.str();
}

std::string ResponsePlot(const adaptive::RunResult& r,
                         const std::string& title) {
  report::Figure f;
  f.title = title;
  f.x_label = "time (s)";
  const long q = r.trace.empty() ? 1 : r.trace.front().y_p_all.size();
  const long m = r.trace.empty() ? 1 : r.trace.front().u_p_all.size();
  report::Panel output{"output", {}, false}, error{"tracking error", {}, false},
      control{"control", {}, false};
  const auto yp = Channels("y_p", q), ym = Channels("y_m", q),
             e = Channels("e_y", q), u = Channels("u_p", m);
  for (long i = 0; i < q; ++i) {
    report::Series plant{yp[i] + " plant", {}, {}, "", false};
    report::Series ref{ym[i] + " reference", {}, {}, "", true};
    report::Series err{e[i] + " = y_m - y_p", {}, {}, "", false};
    for (const auto& s : r.trace) {
      plant.x.push_back(s.t), plant.y.push_back(s.y_p_all[i]);
      ref.x.push_back(s.t), ref.y.push_back(s.y_m_all[i]);
      err.x.push_back(s.t), err.y.push_back(s.y_m_all[i] - s.y_p_all[i]);
    }
    output.series.push_back(std::move(plant));
    output.series.push_back(std::move(ref));
    error.series.push_back(std::move(err));
  }
  for (long i = 0; i < m; ++i) {
    report::Series c{u[i] + " control", {}, {}, "", false};
    for (const auto& s : r.trace)
      c.x.push_back(s.t), c.y.push_back(s.u_p_all[i]);
    control.series.push_back(std::move(c));
  }
  if (q == 1) {  // the earlier colours of the SISO plot
    output.series[0].color = "#1f77b4";
    output.series[1].color = "#d62728";
    error.series[0].color = "#ff7f0e";
    control.series[0].color = "#2ca02c";
  }
  f.panels = {output, error, control};
  return report::RenderSvg(f);
}

int RunSimulate(const SimulateOptions& o, const GlobalOptions& global) {
  if (!o.region_file.empty() && engine::IsEvaluatorRegionFile(o.region_file))
    return RunEvaluatorExperiment(o, global);
  adaptive::Region region = o.region_file.empty()
                                ? adaptive::DefaultAntennaRegion()
                                : adaptive::LoadRegionFile(o.region_file);
  if (!o.set.empty()) ApplySet(o.set, &region.parameters);
  if (!o.method.empty()) region.simulation.method = o.method;
  if (o.horizon > 0.0) region.simulation.horizon = o.horizon;
  adaptive::ValidateRegion(region);
  if (o.print_region) {
    std::cout << adaptive::RegionToToml(region);
    return 0;
  }
  if (!o.trace_file.empty()) report::CheckWritable(o.trace_file, "--trace");
  if (!o.plot_file.empty()) report::CheckWritable(o.plot_file, "--plot");
  // A trace keeps every sample (about 150 bytes each in memory, 80 in the CSV).
  constexpr double kMaxTraceSamples = 2e6;
  const double samples =
      region.simulation.horizon / region.controller.sample_period;
  if ((!o.trace_file.empty() || !o.plot_file.empty()) &&
      samples > kMaxTraceSamples) {
    char text[200];
    std::snprintf(text, sizeof(text),
                  "%s: the run has %.3g samples and a trace keeps every one; "
                  "at most %.3g (shorten --horizon)",
                  o.trace_file.empty() ? "--plot" : "--trace", samples,
                  kMaxTraceSamples);
    throw UsageError(text);
  }

  // Open the database before the run, so a bad --db is reported before any
  // work.
  std::optional<database::KnowledgeBase> kb;
  if (o.record) kb.emplace(database::KnowledgeBase::Open(global.db));

  adaptive::ClosedLoop loop(region, o.open_loop);
  const bool keep_trace = !o.trace_file.empty() || !o.plot_file.empty();
  const auto start = std::chrono::steady_clock::now();
  const adaptive::RunResult r = loop.Run(region.parameters, keep_trace);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();

  if (!o.trace_file.empty())
    report::WriteFileAtomically(o.trace_file,
                                TraceCsv(r, region.plant.kind == "modal"));
  if (!o.plot_file.empty()) {
    report::WriteFileAtomically(
        o.plot_file,
        ResponsePlot(r, region.name +
                            (o.open_loop ? " (open loop)" : " (closed loop)")));
  }

  std::optional<engine::RecordedRun> recorded;
  if (kb)
    recorded = engine::RecordSimulation(&*kb, region, r, o.open_loop, wall);

  const auto& m = r.metrics;
  if (global.json) {
    nlohmann::json params;
    for (const auto& name : r.params.names()) params[name] = r.params.Get(name);
    nlohmann::json doc = {{"region", region.name},
                          {"open_loop", o.open_loop},
                          {"params", params},
                          {"rms", Nullable(m, &adaptive::Metrics::rms)},
                          {"me", Nullable(m, &adaptive::Metrics::me)},
                          {"st", Nullable(m, &adaptive::Metrics::st)},
                          {"pi", Nullable(m, &adaptive::Metrics::pi)},
                          {"settled", m ? m->settled : false},
                          {"band", Nullable(m, &adaptive::Metrics::band)},
                          {"horizon", region.simulation.horizon},
                          {"status", plants::ToString(r.summary.termination)},
                          {"message", r.summary.message},
                          {"simulation",
                           {{"method", plants::ToString(r.summary.method)},
                            {"t_end", r.summary.t_end},
                            {"sample_hits", r.summary.sample_hits},
                            {"steps", r.summary.steps},
                            {"rhs_evaluations", r.summary.rhs_evaluations},
                            {"wall_seconds", wall}}}};
    if (recorded) {
      doc["session"] = recorded->session_id;
      doc["trial"] = recorded->trial_id;
      doc["db"] = global.db;
    }
    std::cout << doc.dump(2) << "\n";
    return 0;
  }
  if (recorded) {
    std::printf("recorded    session %lld (trial %lld) in %s\n",
                static_cast<long long>(recorded->session_id),
                static_cast<long long>(recorded->trial_id), global.db.c_str());
  }

  std::printf("region      %s%s\n", region.name.c_str(),
              o.open_loop ? "  (open loop: u_p = 0)" : "");
  std::string params;
  for (const auto& name : r.params.names()) {
    char value[64];
    std::snprintf(value, sizeof(value), "%g", r.params.Get(name));
    params += (params.empty() ? "" : ", ") + name + " = " + value;
  }
  std::printf("parameters  %s\n", params.c_str());
  std::printf("simulation  %s\n", r.summary.BriefReport().c_str());
  if (!m) {
    std::printf("\nno metrics: the run %s (%s)\n",
                plants::ToString(r.summary.termination).c_str(),
                r.summary.message.c_str());
    return 0;
  }
  // Gao et al.'s numbers stand beside adaptune's only for their experiment:
  // the built-in region from its starting S, nothing overridden.
  const bool builtin = adaptive::RegionToToml(region) ==
                       adaptive::RegionToToml(adaptive::DefaultAntennaRegion());
  // Gao et al. Table 1, for comparison in form (their antenna model is not
  // published).
  const double paper_open[] = {9.61, 0.058, 0.139, 24.5},
               paper_closed[] = {1.82, 0.012, 0.021, 4.35};
  const double* paper = o.open_loop ? paper_open : paper_closed;
  std::printf("\n  %-6s %12s", "metric", "adaptune");
  if (builtin) std::printf(" %14s", "Gao Table 1");
  std::printf("\n");
  const char* names[] = {"PI", "RMS", "ME", "ST (s)"};
  const double values[] = {m->pi, m->rms, m->me, m->st};
  for (int i = 0; i < 4; ++i) {
    std::printf("  %-6s %12.4f", names[i], values[i]);
    if (builtin) std::printf(" %14.3f", paper[i]);
    std::printf("\n");
  }
  std::printf("\n%s (y_p within +/- %.4g of its final value, horizon %.4g s)\n",
              m->settled ? "settled" : "did not settle: ST is the horizon",
              m->band, region.simulation.horizon);
  if (region.performance.measure_from > 0.0) {
    std::printf("(metrics measured from t = %.4g s; ST counted from there)\n",
                region.performance.measure_from);
  }
  return 0;
}

}  // namespace

Action RegisterSimulate(CLI::App* app, GlobalOptions* global) {
  auto o = std::make_shared<SimulateOptions>();
  app->add_option(
         "--region", o->region_file,
         "operating region (TOML); default: the built-in antenna region. A "
         "region with an [evaluator] runs one experiment of that process")
      ->check(CLI::ExistingFile);
  app->add_flag("--print-region", o->print_region,
                "write the region (after --set) as TOML and exit");
  app->add_option("--set", o->set,
                  "override parameters within their bounds: "
                  "sigma1=..,sigma2=..,L=..,Ltilde=.. (or an evaluator "
                  "region's names)");
  app->add_flag("--open-loop", o->open_loop,
                "run without the controller (u_p = 0)");
  app->add_option(
      "--trace", o->trace_file,
      "write t, y_p, y_m, e_y, u_p, deflection and the gains (CSV)");
  app->add_option("--plot", o->plot_file, "draw the response (SVG)");
  app->add_option(
         "--method", o->method,
         "simulation path: auto, exact or cvode (overrides the region)")
      ->check(CLI::IsMember({"auto", "exact", "cvode"}));
  app->add_option("--horizon", o->horizon,
                  "simulated time, s (overrides the region's)")
      ->check(kPositiveFinite)
      ->default_str("");
  app->add_flag("--record", o->record,
                "store the run in the knowledge database (--db) as a one-trial "
                "session");
  app->add_flag("--json", global->json,
                "print one JSON document on standard output");
  return [o, global] { return RunSimulate(*o, *global); };
}

}  // namespace adaptune::cli
