// adaptune learn: an offline learning session (Hooke-Jeeves rules in kb/) on a
// region, journaled into the knowledge database, ending in a frame; prints Gao
// et al.'s Tables 1 and 2 beside adaptune's.

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "adaptive/closed_loop.h"
#include "adaptive/scenario.h"
#include "cli/commands.h"
#include "config/tuning.h"
#include "database/knowledge_base.h"
#include "engine/evaluator_region.h"
#include "engine/interrupt.h"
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
  int max_evals = config::kDefaultMaxEvaluations;
  int64_t resume = 0;
  std::string rules;
  std::string strategy = config::kDefaultStrategy;
  double initial_step = config::kDefaultInitialStep;
  double pi_tolerance = config::kDefaultPiTolerance;
  double step_tolerance = config::kDefaultStepTolerance;
  int restarts = 0;
  std::string plot_file;
  std::string scenario;
  bool quiet = false;
  // The search options given on the command line (they override [search]).
  std::vector<CLI::Option*> search_options;
  CLI::Option* max_evals_option = nullptr;
  bool Given(const CLI::Option* option) const {
    return option != nullptr && option->count() > 0;
  }
  bool Given(const std::string& name) const {
    for (const auto* opt : search_options) {
      if (opt->get_name() == name) return Given(opt);
    }
    return false;
  }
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
  f.x_label = "request (trial number)";
  f.panels.push_back({"PI", {trial, best}, true});
  return report::RenderSvg(f);
}

// The search options: the defaults, the region file's [search] table, then
// what the command line gives. Bad ones are usage errors.
engine::HookeJeevesOptions SearchOptionsOf(const LearnCliOptions& o,
                                           const config::SearchSettings& file) {
  engine::HookeJeevesOptions search;
  search.Apply(file);
  search.rules_file = o.rules;
  if (o.Given(o.max_evals_option)) search.max_evaluations = o.max_evals;
  if (o.Given("--strategy")) search.strategy = o.strategy;
  if (o.Given("--initial-step")) search.initial_step = o.initial_step;
  if (o.Given("--pi-tolerance")) search.pi_tolerance = o.pi_tolerance;
  if (o.Given("--step-tolerance")) search.step_tolerance = o.step_tolerance;
  if (o.Given("--restarts")) search.restarts = o.restarts;
  std::string why;
  if (!search.IsValid(&why)) throw UsageError("learn: " + why);
  return search;
}

engine::LearnOptions LearnOptionsOf(const LearnCliOptions& o) {
  engine::LearnOptions options;
  options.search = SearchOptionsOf(o, config::SearchSettings{});
  return options;
}

// What a `learn` run tunes and how its experiments run.
struct Target {
  engine::LearningProblem problem;
  std::optional<adaptive::Region> antenna;           // the built-in plant
  std::optional<engine::EvaluatorRegion> evaluator;  // an external process
  config::SearchSettings file_search;                // the region's [search]
};

Target TargetOfRegionFile(const std::string& path) {
  Target t;
  if (!path.empty() && engine::IsEvaluatorRegionFile(path)) {
    t.evaluator = engine::LoadEvaluatorRegion(path);
    t.problem =
        engine::EvaluatorProblem(*t.evaluator, std::filesystem::absolute(path)
                                                   .parent_path()
                                                   .lexically_normal()
                                                   .string());
    t.file_search = t.evaluator->search;
  } else {
    t.antenna = path.empty() ? adaptive::DefaultAntennaRegion()
                             : adaptive::LoadRegionFile(path);
    adaptive::ValidateRegion(*t.antenna);
    t.problem = engine::RegionProblem(*t.antenna);
    t.file_search = t.antenna->search;
  }
  return t;
}

bool SameParameters(const std::vector<engine::ParameterSpec>& a,
                    const std::vector<engine::ParameterSpec>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].name != b[i].name || a[i].initial != b[i].initial ||
        !(a[i].limits == b[i].limits))
      return false;
  }
  return true;
}

// True for Gao et al.'s own experiment: the built-in region from the paper's
// starting S, so that their numbers may stand beside adaptune's.
bool IsPaperExperiment(const engine::LearningProblem& problem) {
  const auto paper = engine::RegionProblem(adaptive::DefaultAntennaRegion());
  return problem.region.name == paper.region.name &&
         database::SameDefinition(problem.region.definition,
                                  paper.region.definition) &&
         SameParameters(problem.parameters, paper.parameters);
}

std::string BoundText(double x) { return FormatNumber(x, 6); }

int RunLearn(const LearnCliOptions& o, const GlobalOptions& g) {
  const bool by_id = o.resume != 0 && o.region_file.empty();
  if (o.resume != 0) {
    for (const auto* opt : o.search_options) {
      if (o.Given(opt))
        throw UsageError(
            "learn --resume: a session keeps its search options; "
            "only --max-evals may change (" +
            opt->get_name() + " was given)");
    }
  }
  Target target;
  engine::LearnOptions options;
  std::optional<database::KnowledgeBase> kb;
  // A session to resume is in a knowledge base that exists: a missing file
  // is refused, not made.
  database::OpenOptions resuming;
  resuming.existing = o.resume != 0;
  if (by_id) {
    kb.emplace(database::KnowledgeBase::Open(g.db, resuming));
    const auto stored = engine::LoadStoredSession(*kb, o.resume);
    if (stored.evaluator &&
        engine::IsCallableCommand(stored.evaluator->command)) {
      const bool python =
          stored.evaluator->command == engine::kPythonCallableCommand;
      throw UsageError(
          "learn --resume " + std::to_string(o.resume) +
          ": the session was learned with a callable of a program; continue "
          "it from there: " +
          (python ? "adaptune.learn(resume=" + std::to_string(o.resume) +
                        ", evaluator=f)"
                  : std::string("LearnOptions::resume_session = ") +
                        std::to_string(o.resume)));
    }
    target.problem = stored.problem;
    target.antenna = stored.antenna;
    target.evaluator = stored.evaluator;
    options.search = stored.search;
    if (!o.rules.empty()) options.search.rules_file = o.rules;
    engine::CheckRules(options.search);
  } else {
    target = TargetOfRegionFile(o.region_file);
    options.search = SearchOptionsOf(o, target.file_search);
    // A bad rule file is found before the knowledge base is created or
    // written.
    engine::CheckRules(options.search);
  }
  if (o.resume != 0) {
    options.resume_session = o.resume;
    if (o.Given(o.max_evals_option)) options.budget = o.max_evals;
  }
  if (!o.plot_file.empty()) report::CheckWritable(o.plot_file, "--plot");
  if (!kb) kb.emplace(database::KnowledgeBase::Open(g.db, resuming));
  if (o.resume != 0 && !by_id) {
    // --region with --resume must name the session's own region and start
    // (a session stored before sessions kept their parameters needs it).
    const auto session = kb->GetSession(o.resume);
    const auto region =
        session ? kb->FindRegion(session->region) : std::nullopt;
    if (session && region &&
        (region->name != target.problem.region.name ||
         !database::SameDefinition(region->definition,
                                   target.problem.region.definition))) {
      throw UsageError("learn --resume " + std::to_string(o.resume) +
                       ": --region " + o.region_file +
                       " is not the session's region '" + region->name +
                       "' (leave --region out to resume by id)");
    }
    std::vector<engine::ParameterSpec> stored;
    std::string directory;
    if (session && engine::ParametersFromJson(session->options_json, &stored,
                                              &directory)) {
      if (!SameParameters(stored, target.problem.parameters))
        throw UsageError("learn --resume " + std::to_string(o.resume) +
                         ": --region " + o.region_file +
                         " declares other parameters than the session ran "
                         "with (leave --region out to resume by id)");
      if (!directory.empty()) target.problem.directory = directory;
    }
  }
  const auto& problem = target.problem;
  std::vector<std::string> names;
  for (const auto& p : problem.parameters) names.push_back(p.name);

  const bool terminal = !o.quiet && isatty(STDERR_FILENO) != 0;
  double best = 1e300;
  std::set<std::string> reported;  // failure reasons already shown
  options.progress = [&](const engine::Experiment& e,
                         const engine::ExperimentOutcome& out, bool replayed) {
    if (out.ok) best = std::min(best, out.pi);
    if (terminal) {
      std::fprintf(stderr, "\r  evaluation %4lld  %-10s PI %-10s best %-10s%s",
                   static_cast<long long>(e.id), e.purpose.c_str(),
                   out.ok ? FormatNumber(out.pi).c_str() : out.status.c_str(),
                   FormatNumber(best).c_str(),
                   replayed     ? " (journal)"
                   : out.cached ? " (cached) "
                                : "          ");
      std::fflush(stderr);
    }
    // A failure's reason: every one on a terminal, else the first of each
    // kind (the closing summary counts them all).
    if (!out.ok && !out.cached && !o.quiet) {
      const std::string why = out.message.empty() ? out.status : out.message;
      if (terminal || reported.insert(engine::FailureKind(out)).second) {
        std::fprintf(stderr, "%strial %lld failed: %s\n", terminal ? "\n" : "",
                     static_cast<long long>(e.id),
                     report::OneLine(why).c_str());
      }
    }
  };
  std::unique_ptr<engine::ProcessEvaluator> process;
  engine::Experimenter experimenter;
  if (target.evaluator) {
    const auto& rig = *target.evaluator;
    process = std::make_unique<engine::ProcessEvaluator>(
        rig.command, rig.timeout_s, rig.weights, names, problem.directory,
        static_cast<size_t>(rig.max_reply_mib * (1 << 20)));
    experimenter = [&process](const engine::Experiment& e) {
      return process->Evaluate(e.values);
    };
  } else {
    experimenter = engine::RegionExperimenter(*target.antenna);
  }
  std::optional<adaptive::RunResult> open;
  if (target.antenna)
    open = adaptive::ClosedLoop(*target.antenna, true)
               .Run(target.antenna->parameters);
  engine::InstallInterruptHandlers();
  const engine::LearnResult r =
      engine::RunLearningSession(&*kb, problem, experimenter, options);
  process.reset();  // the session is over: close the evaluator's input
  if (terminal) std::fprintf(stderr, "\n");
  const auto& s = r.summary;
  if (!o.plot_file.empty()) {
    report::WriteFileAtomically(
        o.plot_file, PiPlot(s, problem.region.name + ": PI against trial"));
  }
  const auto reasons = engine::FailureReasons(s);
  int failed = 0;
  for (const auto& [why, n] : reasons) failed += n;
  const bool start_failed =
      s.termination == engine::SearchTermination::kStartFailed;
  if (start_failed) {
    const auto& first = s.history.front().second;
    std::fprintf(
        stderr, "adaptune: %s: %s\n", s.message.c_str(),
        report::OneLine(first.message.empty() ? first.status : first.message)
            .c_str());
  }

  const engine::ExperimentOutcome open_outcome =
      open ? engine::OutcomeOf(*open) : engine::ExperimentOutcome{};
  if (g.json) {
    Json doc = Json::parse(engine::LearnResultJson(problem, r));
    doc["open_loop"] = nullptr;
    if (open) {
      doc["open_loop"] = {{"rms", open_outcome.rms},
                          {"me", open_outcome.me},
                          {"st", open_outcome.st},
                          {"pi", open_outcome.pi}};
      if (!open_outcome.ok)
        for (const char* k : {"rms", "me", "st", "pi"})
          doc["open_loop"][k] = nullptr;
    }
    std::cout << doc.dump(2) + "\n";
    return start_failed ? 1 : 0;
  }

  std::string out;
  out += "session " + std::to_string(r.session_id) + " on region " +
         problem.region.name + ": " + s.BriefReport() + "\n";
  if (s.cached > 0)
    out += "(" + std::to_string(s.cached) +
           " requests repeated an earlier point and were answered from its "
           "trial)\n";
  if (r.replayed > 0)
    out += "(" + std::to_string(r.replayed) +
           " trials replayed from the journal, not run again)\n";
  if (failed > 0) {
    out += std::to_string(failed) + " of " + std::to_string(s.evaluations) +
           " experiments failed:\n";
    for (const auto& [why, n] : reasons)
      out += "  " + std::to_string(n) + " x " + report::OneLine(why) +
             (n > 1 ? " (the first of them)" : "") + "\n";
  }
  if (start_failed) {
    std::cout << out;
    return 1;
  }
  const bool builtin = IsPaperExperiment(problem);
  out += builtin
             ? std::string("\nTable 1  (adaptune; Gao et al. in brackets)\n")
             : std::string("\nPerformance\n");
  report::Table t1({{"", Align::kLeft},
                    {"PI", Align::kRight},
                    {"RMS", Align::kRight},
                    {"ME", Align::kRight},
                    {"ST", Align::kRight}});
  const engine::ExperimentOutcome* rows[3] = {&open_outcome, &s.initial,
                                              &s.best};
  // An external process has no open loop, and may not be a closed loop at
  // all: its rows are the start and S_opt.
  const char* labels[3] = {
      "open loop", open ? "closed loop without learning" : "at the start",
      open ? "closed loop with learning" : "at S_opt"};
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
  out += t1.Render();
  if (s.initial.ok && s.best.ok && s.initial.pi > 0) {
    char line[96];
    std::snprintf(line, sizeof(line),
                  builtin ? "PI improved by %.1f %% (Gao et al.: 24 %%)\n"
                          : "PI improved by %.1f %%\n",
                  100.0 * (s.initial.pi - s.best.pi) / s.initial.pi);
    out += line;
  }
  out += "\nS_opt = {";
  for (size_t i = 0; i < names.size(); ++i) {
    out +=
        (i ? ", " : "") + names[i] + " = " + FormatNumber(s.best_values[i], 4);
  }
  out += std::string("}") +
         (builtin ? "   [Gao et al.: {0.061, 8.49, 115.5, 178.4}]" : "") + "\n";
  for (const auto& [name, side] : r.at_bound) {
    for (const auto& p : problem.parameters) {
      if (p.name != name) continue;
      out += name + " stopped at its " + side + " bound " +
             BoundText(side == "lower" ? p.limits.lower : p.limits.upper) +
             "\n";
    }
  }

  out += std::string(builtin ? "\nTable 2  sensitivity" : "\nSensitivity") +
         ": mean |relative change of the metric / relative change of the "
         "parameter|\n";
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
  out += t2.Render();
  char tail[256];
  std::snprintf(tail, sizeof(tail),
                "\nframe %lld stored in %s (%d experiments; %.2f s in the "
                "rules, %.2f s in experiments)\n",
                static_cast<long long>(r.frame_id), g.db.c_str(), s.evaluations,
                s.rules_seconds, s.experiment_seconds);
  out += tail;
  std::cout << out;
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
  engine::CheckRules(options.search);
  const std::vector<adaptive::Region> regions =
      engine::ScenarioLearningRegions(scenario);
  auto kb = database::KnowledgeBase::Open(g.db);
  engine::InstallInterruptHandlers();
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
        engine::RegionExperimenter(region), options);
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
  o->max_evals_option =
      app->add_option("--max-evals", o->max_evals,
                      "experiment budget, the starting point included (given: "
                      "overrides the region's [search]; with --resume, a "
                      "larger one continues a session its budget stopped)")
          ->check(CLI::Range(1, 1000000));
  app->add_option("--resume", o->resume,
                  "continue session N from its journal (no --region needed)")
      ->default_str("");
  app->add_option("--rules", o->rules,
                  "the Hooke-Jeeves rule file (default: kb/hooke_jeeves.clp)")
      ->check(CLI::ExistingFile);
  o->search_options.push_back(
      app->add_option("--strategy", o->strategy,
                      "search: gao (the paper's 10 % / x10 line search), "
                      "parabolic (bracket + parabola) or model (quadratic "
                      "model in a trust region); given: overrides the "
                      "region's [search]")
          ->check(CLI::IsMember(config::SearchStrategies())));
  o->search_options.push_back(
      app->add_option("--initial-step", o->initial_step,
                      "first step of every line, x the parameter's scale")
          ->check(kPositiveFinite));
  o->search_options.push_back(
      app->add_option("--pi-tolerance", o->pi_tolerance,
                      "a line ends when PI improves by less than this x |PI "
                      "at the start| ...")
          ->check(kPositiveFinite));
  o->search_options.push_back(
      app->add_option("--step-tolerance", o->step_tolerance,
                      "... over a step below this x the parameter's scale")
          ->check(kPositiveFinite));
  o->search_options.push_back(
      app->add_option("--restarts", o->restarts,
                      "model strategy: after converging, up to N new designs "
                      "around the best point, at radii 2, 6, 18, ... x each "
                      "parameter's model unit; given: overrides the region's "
                      "[search]")
          ->check(CLI::Range(0, config::kMaxRestarts)));
  app->add_option("--plot", o->plot_file, "draw PI against evaluation (SVG)");
  app->add_option("--scenario", o->scenario,
                  "learn every region of a scenario (TOML, or builtin) that "
                  "has no current frame");
  app->add_flag("--quiet", o->quiet,
                "no progress and no failure reasons on standard error");
  app->add_flag("--json", global->json,
                "print one JSON document on standard output");
  return [o, global] {
    return o->scenario.empty() ? RunLearn(*o, *global)
                               : RunLearnScenario(*o, *global);
  };
}

}  // namespace adaptune::cli
