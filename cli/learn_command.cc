// adaptune learn: an offline learning session (Hooke-Jeeves rules in kb/) on a
// region, journaled into the knowledge database, ending in a frame; prints Gao
// et al.'s Tables 1 and 2 beside adaptune's.

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "adaptive/antenna_loop.h"
#include "adaptive/scenario.h"
#include "cli/commands.h"
#include "database/knowledge_base.h"
#include "engine/evaluator_region.h"
#include "engine/learn_session.h"
#include "engine/process_evaluator.h"
#include "report/files.h"
#include "report/svg_plot.h"
#include "report/table.h"

namespace adaptune::cli {
namespace {

using Json = nlohmann::ordered_json;
using report::FormatNumber;
using Align = report::Table::Align;

struct LearnCliOptions {
  std::string region_file;
  int max_evals = 500;
  int64_t resume = 0;
  std::string rules;
  std::string strategy = "gao";
  std::string plot_file;
  std::string scenario;
  bool quiet = false;
};

// Gao et al. Table 1 (PI, RMS, ME, ST) and Table 2 (rows sigma1, sigma2, L,
// Ltilde; columns RMS, ME, ST).
const double kPaperTable1[3][4] = {{9.61, 0.058, 0.139, 24.5},
                                   {1.82, 0.012, 0.021, 4.35},
                                   {1.39, 0.008, 0.019, 4.45}};
const double kPaperTable2[4][3] = {{0.03, 0.04, 0.00},
                                   {0.01, 0.08, 0.00},
                                   {0.10, 0.26, 0.01},
                                   {0.17, 0.25, 0.05}};

Json MetricsJson(const engine::ExperimentOutcome& o,
                 const std::vector<double>& values,
                 const std::vector<std::string>& names) {
  Json params = Json::object();
  for (size_t i = 0; i < names.size() && i < values.size(); ++i)
    params[names[i]] = values[i];
  auto v = [&o](double x) { return o.ok ? Json(x) : Json(nullptr); };
  return {{"params", params},
          {"rms", v(o.rms)},
          {"me", v(o.me)},
          {"st", v(o.st)},
          {"pi", v(o.pi)}};
}

std::string PiPlot(const engine::HookeJeevesSummary& s,
                   const std::string& title) {
  report::Series trial{"PI of each trial", {}, {}, "#1f77b4", false};
  report::Series best{"best so far", {}, {}, "#d62728", false};
  double b = 1e300;
  for (const auto& [e, o] : s.history) {
    if (o.ok) {
      trial.x.push_back(static_cast<double>(e.id));
      trial.y.push_back(o.pi);
      b = std::min(b, o.pi);
    }
    if (b < 1e300) {
      best.x.push_back(static_cast<double>(e.id));
      best.y.push_back(b);
    }
  }
  report::Figure f;
  f.title = title;
  f.x_label = "evaluation";
  f.panels.push_back({"PI", {trial, best}, true});
  return report::RenderSvg(f);
}

// The search options the command line sets; bad ones are usage errors.
engine::LearnOptions LearnOptionsOf(const LearnCliOptions& o) {
  engine::LearnOptions options;
  options.search.max_evaluations = o.max_evals;
  options.search.rules_file = o.rules;
  options.search.strategy = o.strategy;
  std::string why;
  if (!options.search.IsValid(&why)) throw UsageError("learn: " + why);
  return options;
}

int RunLearn(const LearnCliOptions& o, const GlobalOptions& g) {
  // A region file with an [evaluator] table tunes an external process; any
  // other is an antenna region.
  const bool external =
      !o.region_file.empty() && engine::IsEvaluatorRegionFile(o.region_file);
  adaptive::Region region = o.region_file.empty() || external
                                ? adaptive::DefaultAntennaRegion()
                                : adaptive::LoadRegionFile(o.region_file);
  std::optional<engine::EvaluatorRegion> rig;
  if (external) rig = engine::LoadEvaluatorRegion(o.region_file);
  adaptive::ValidateRegion(region);
  const engine::LearningProblem problem = external
                                              ? engine::EvaluatorProblem(*rig)
                                              : engine::AntennaProblem(region);
  std::vector<std::string> names;
  for (const auto& p : problem.parameters) names.push_back(p.name);
  if (!o.plot_file.empty()) report::CheckWritable(o.plot_file, "--plot");
  engine::LearnOptions options = LearnOptionsOf(o);
  if (o.resume != 0) options.resume_session = o.resume;
  auto kb = database::KnowledgeBase::Open(g.db);

  const bool terminal = !o.quiet && isatty(STDERR_FILENO) != 0;
  double best = 1e300;
  options.progress = [&](const engine::Experiment& e,
                         const engine::ExperimentOutcome& out, bool replayed) {
    if (out.ok) best = std::min(best, out.pi);
    if (terminal) {
      std::fprintf(stderr, "\r  evaluation %4lld  %-10s PI %-10s best %-10s%s",
                   static_cast<long long>(e.id), e.purpose.c_str(),
                   out.ok ? FormatNumber(out.pi).c_str() : out.status.c_str(),
                   FormatNumber(best).c_str(),
                   replayed ? " (journal)" : "          ");
      std::fflush(stderr);
    }
  };
  std::unique_ptr<engine::ProcessEvaluator> process;
  engine::Experimenter experimenter;
  if (external) {
    const std::string dir =
        std::filesystem::absolute(o.region_file).parent_path().string();
    process = std::make_unique<engine::ProcessEvaluator>(
        rig->command, rig->timeout_s, rig->weights, names, dir);
    experimenter = [&process](const engine::Experiment& e) {
      return process->Evaluate(e.values);
    };
  } else {
    experimenter = engine::AntennaExperimenter(region);
  }
  std::optional<adaptive::RunResult> open;
  if (!external)
    open = adaptive::AntennaLoop(region, true).Run(region.parameters);
  const engine::LearnResult r =
      engine::RunLearningSession(&kb, problem, experimenter, options);
  process.reset();  // the session is over: close the evaluator's input
  if (terminal) std::fprintf(stderr, "\n");
  const auto& s = r.summary;
  if (!o.plot_file.empty()) {
    report::WriteFileAtomically(
        o.plot_file,
        PiPlot(s, problem.region.name + ": PI against evaluation"));
  }

  const engine::ExperimentOutcome open_outcome =
      open ? engine::OutcomeOf(*open) : engine::ExperimentOutcome{};
  if (g.json) {
    Json sensitivity = Json::object(), signed_mean = Json::object();
    for (const auto& c : s.sensitivity) {
      sensitivity[c.parameter][c.metric] = c.magnitude;
      signed_mean[c.parameter][c.metric] = c.signed_mean;
    }
    Json doc = {{"session", r.session_id},
                {"region", problem.region.name},
                {"frame", r.frame_id != 0 ? Json(r.frame_id) : Json(nullptr)},
                {"evaluations", s.evaluations},
                {"initial",
                 MetricsJson(s.initial, s.history.front().first.values, names)},
                {"optimal", MetricsJson(s.best, s.best_values, names)},
                {"sensitivity", sensitivity},
                {"signed_mean", signed_mean},
                {"open_loop",
                 open ? MetricsJson(open_outcome, {}, names) : Json(nullptr)},
                {"termination", engine::ToString(s.termination)},
                {"message", s.message},
                {"replayed", r.replayed},
                {"rules_seconds", s.rules_seconds},
                {"experiment_seconds", s.experiment_seconds}};
    if (open) doc["open_loop"].erase("params");
    std::cout << doc.dump(2) << "\n";
    return s.termination == engine::SearchTermination::kStartFailed ? 1 : 0;
  }

  std::printf("session %lld on region %s: %s\n",
              static_cast<long long>(r.session_id), problem.region.name.c_str(),
              s.BriefReport().c_str());
  if (r.replayed > 0)
    std::printf("(%d trials replayed from the journal, not run again)\n",
                r.replayed);
  if (s.termination == engine::SearchTermination::kStartFailed) return 1;
  const bool builtin = o.region_file.empty();
  std::printf("\nTable 1  (adaptune%s)\n",
              builtin ? "; Gao et al. in brackets" : "");
  report::Table t1({{"", Align::kLeft},
                    {"PI", Align::kRight},
                    {"RMS", Align::kRight},
                    {"ME", Align::kRight},
                    {"ST", Align::kRight}});
  const engine::ExperimentOutcome* rows[3] = {&open_outcome, &s.initial,
                                              &s.best};
  const char* labels[3] = {"open loop", "closed loop without learning",
                           "closed loop with learning"};
  for (int i = open ? 0 : 1; i < 3;
       ++i) {  // an external process has no open loop
    const auto& m = *rows[i];
    auto cell = [&](double value, int j) {
      std::string text = m.ok ? FormatNumber(value, 4) : "-";
      if (builtin) text += " [" + FormatNumber(kPaperTable1[i][j], 3) + "]";
      return text;
    };
    t1.AddRow({labels[i], cell(m.pi, 0), cell(m.rms, 1), cell(m.me, 2),
               cell(m.st, 3)});
  }
  std::printf("%s", t1.Render().c_str());
  if (s.initial.ok && s.best.ok && s.initial.pi > 0) {
    std::printf(builtin ? "PI improved by %.1f %% (Gao et al.: 24 %%)\n"
                        : "PI improved by %.1f %%\n",
                100.0 * (s.initial.pi - s.best.pi) / s.initial.pi);
  }
  std::printf("\nS_opt = {");
  for (size_t i = 0; i < names.size(); ++i) {
    std::printf("%s%s = %s", i ? ", " : "", names[i].c_str(),
                FormatNumber(s.best_values[i], 4).c_str());
  }
  std::printf("}%s\n",
              builtin ? "   [Gao et al.: {0.061, 8.49, 115.5, 178.4}]" : "");

  std::printf(
      "\nTable 2  sensitivity: mean |relative change of the metric / relative "
      "change of the parameter|\n");
  report::Table t2({{"", Align::kLeft},
                    {"RMS", Align::kRight},
                    {"ME", Align::kRight},
                    {"ST", Align::kRight},
                    {"steps", Align::kRight}});
  for (size_t p = 0; p < names.size(); ++p) {
    std::vector<std::string> row = {names[p]};
    int64_t samples = 0;
    for (int m = 0; m < 3; ++m) {
      const char* metric[] = {"rms", "me", "st"};
      std::string text = "-";
      for (const auto& c : s.sensitivity) {
        if (c.parameter == names[p] && c.metric == metric[m]) {
          if (c.samples > 0 || c.magnitude != 0.0)
            text = FormatNumber(c.magnitude, 3);
          samples = std::max(samples, c.samples);
        }
      }
      if (builtin) text += " [" + FormatNumber(kPaperTable2[p][m], 2) + "]";
      row.push_back(text);
    }
    row.push_back(std::to_string(samples));
    t2.AddRow(row);
  }
  std::printf("%s", t2.Render().c_str());
  std::printf(
      "\nframe %lld stored in %s (%d evaluations; %.2f s in the rules, %.2f s "
      "in experiments)\n",
      static_cast<long long>(r.frame_id), g.db.c_str(), s.evaluations,
      s.rules_seconds, s.experiment_seconds);
  return 0;
}

// `learn --scenario`: one session per learned region of the scenario that has
// no current frame yet. Every region is checked against the database before
// any session starts, so a conflicting definition writes nothing.
int RunLearnScenario(const LearnCliOptions& o, const GlobalOptions& g) {
  if (!o.region_file.empty() || o.resume != 0 || !o.plot_file.empty())
    throw UsageError(
        "learn: --scenario does not go with --region, --resume or --plot");
  const adaptive::Scenario scenario =
      o.scenario == "builtin" ? adaptive::BuiltinScenario()
                              : adaptive::LoadScenarioFile(o.scenario);
  engine::LearnOptions options = LearnOptionsOf(o);
  const std::vector<adaptive::Region> regions =
      engine::ScenarioLearningRegions(scenario);
  auto kb = database::KnowledgeBase::Open(g.db);
  engine::CheckScenarioRegions(kb, scenario);
  const bool terminal = !o.quiet && isatty(STDERR_FILENO) != 0;
  Json out = Json::array();
  report::Table t({{"region", Align::kLeft},
                   {"session", Align::kRight},
                   {"frame", Align::kRight},
                   {"evaluations", Align::kRight},
                   {"PI start", Align::kRight},
                   {"PI S_opt", Align::kRight},
                   {"", Align::kLeft}});
  int failed = 0;
  for (const auto& region : regions) {
    if (const auto frame =
            kb.CurrentFrame(region.name, std::string("hooke-jeeves"))) {
      out.push_back({{"region", region.name},
                     {"learned", false},
                     {"frame", frame->id},
                     {"note", "has a current frame"}});
      t.AddRow({region.name, "", std::to_string(frame->id), "", "", "",
                "has a current frame: not learned again"});
      continue;
    }
    if (terminal)
      std::fprintf(stderr, "learning region %s ...\n", region.name.c_str());
    const auto r = engine::RunLearningSession(
        &kb, engine::ScenarioProblem(scenario, region),
        engine::AntennaExperimenter(region), options);
    const auto& s = r.summary;
    const bool ok = s.termination != engine::SearchTermination::kStartFailed;
    failed += ok ? 0 : 1;
    out.push_back(
        {{"region", region.name},
         {"learned", true},
         {"session", r.session_id},
         {"frame", r.frame_id != 0 ? Json(r.frame_id) : Json(nullptr)},
         {"evaluations", s.evaluations},
         {"initial_pi", s.initial.ok ? Json(s.initial.pi) : Json(nullptr)},
         {"optimal_pi", s.best.ok ? Json(s.best.pi) : Json(nullptr)},
         {"termination", engine::ToString(s.termination)}});
    t.AddRow({region.name, std::to_string(r.session_id),
              r.frame_id != 0 ? std::to_string(r.frame_id) : "-",
              std::to_string(s.evaluations),
              s.initial.ok ? FormatNumber(s.initial.pi) : "-",
              s.best.ok ? FormatNumber(s.best.pi) : "-",
              engine::ToString(s.termination)});
  }
  if (g.json) {
    std::cout << Json{{"scenario", scenario.name}, {"regions", out}}.dump(2)
              << "\n";
  } else {
    std::printf("scenario %s: %zu regions to learn, in %s\n\n%s",
                scenario.name.c_str(), regions.size(), g.db.c_str(),
                t.Render().c_str());
    for (const auto& s : scenario.segments) {
      if (!s.learned)
        std::printf(
            "(region %s is not learned: the scenario marks it "
            "learned = false)\n",
            s.region.c_str());
    }
  }
  return failed > 0 ? 1 : 0;
}

}  // namespace

Action RegisterLearn(CLI::App* app, GlobalOptions* global) {
  auto o = std::make_shared<LearnCliOptions>();
  app->add_option(
         "--region", o->region_file,
         "operating region (TOML); default: the built-in antenna region")
      ->check(CLI::ExistingFile);
  app->add_option(
         "--max-evals", o->max_evals,
         "experiment budget, the starting point included (default 500)")
      ->check(CLI::Range(1, 1000000));
  app->add_option("--resume", o->resume,
                  "continue an interrupted session from its journal");
  app->add_option("--rules", o->rules,
                  "the Hooke-Jeeves rule file (default: kb/hooke_jeeves.clp)")
      ->check(CLI::ExistingFile);
  app->add_option("--strategy", o->strategy,
                  "line search: gao (the paper's 10 % / x10) or parabolic "
                  "(bracket + parabola)")
      ->check(CLI::IsMember({"gao", "parabolic"}));
  app->add_option("--plot", o->plot_file, "draw PI against evaluation (SVG)");
  app->add_option("--scenario", o->scenario,
                  "learn every region of a scenario (TOML, or builtin) that "
                  "has no current frame");
  app->add_flag("--quiet", o->quiet, "no progress on standard error");
  app->add_flag("--json", global->json,
                "print one JSON document on standard output");
  return [o, global] {
    return o->scenario.empty() ? RunLearn(*o, *global)
                               : RunLearnScenario(*o, *global);
  };
}

}  // namespace adaptune::cli
