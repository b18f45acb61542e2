// adaptune ilc: iterative learning control of a repeated task (Beigi, Li &
// Longman) on a built-in plant; the SSE of every repetition, the learned
// input, and (stored as a frame of the task's region) the learned P.

#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli/commands.h"
#include "database/knowledge_base.h"
#include "engine/ilc_process.h"
#include "ilc/ilc.h"
#include "report/files.h"
#include "report/svg_plot.h"
#include "report/table.h"

namespace adaptune::cli {
namespace {

using Json = nlohmann::ordered_json;
using report::FormatNumber;
using Align = report::Table::Align;

struct IlcCliOptions {
  std::string plant = "linear-msd";
  int steps = 9;
  double horizon = 2.0;
  std::string p0 = "auto";  // model for a built-in plant, identity otherwise
  double p0_scale = 0.05;
  double rls_covariance = 1e6;  // --p0 self-tuning: RLS's initial covariance
  const CLI::Option* p0_scale_option = nullptr;  // given: auto is identity
  std::string plot_file;
  bool store = false;
  std::string process;     // --process CMD
  int inputs = 1;          // m, with --process
  std::string trajectory;  // --trajectory FILE.csv
  double timeout_s = 30.0;
  ilc::IlcOptions options;
};

Json Rejected(const ilc::IlcResult& r) {
  Json rejected = Json::array();
  for (const auto kind : r.steps) rejected.push_back(ilc::Replaced(kind));
  return rejected;
}

Json StepNames(const ilc::IlcResult& r) {
  Json names = Json::array();
  for (const auto kind : r.steps) names.push_back(ilc::ToString(kind));
  return names;
}

std::string StepNote(ilc::StepKind kind) {
  switch (kind) {
    case ilc::StepKind::kBarnes:
      return "step rejected (Barnes): small step along z";
    case ilc::StepKind::kConditioning:
      return "step replaced (conditioning): same size along z";
    case ilc::StepKind::kNoUpdate:
      return "model complete: step applied, no update";
    default:
      return "";
  }
}

Json Rows(const Eigen::MatrixXd& m) {
  Json rows = Json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    Json row = Json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(row);
  }
  return rows;
}

// One figure, two panels, each on its own axis: the relative SSE against
// repetition (log), and the final repetition's tracking against time (t = k h).
std::string Plot(const ilc::IlcResult& r,
                 const Eigen::MatrixXd& yd,
                 const Eigen::MatrixXd& y,
                 double h,
                 const std::string& title) {
  report::Figure f;
  f.title = title;
  f.x_label = "repetition";
  report::Series sse{"SSE / SSE of repetition 0", {}, {}, "#1f77b4", false};
  for (size_t k = 0; k < r.sse.size(); ++k) {
    if (!(r.sse[k] > 0.0)) continue;
    sse.x.push_back(static_cast<double>(k));
    sse.y.push_back(r.sse[k] / r.sse[0]);
  }
  f.panels.push_back({"relative SSE (log)", {sse}, true});
  report::Panel tracking{"output", {}, false};
  tracking.x_label = "t (s), the task's time (t = k h)";
  for (Eigen::Index i = 0; i < yd.cols(); ++i) {
    const std::string n = yd.cols() > 1 ? " " + std::to_string(i + 1) : "";
    report::Series want{"desired" + n, {}, {}, "", true};
    report::Series got{"final repetition" + n, {}, {}, "", false};
    for (Eigen::Index t = 0; t < yd.rows(); ++t) {
      want.x.push_back(static_cast<double>(t + 1) * h);
      want.y.push_back(yd(t, i));
      got.x.push_back(static_cast<double>(t + 1) * h);
      got.y.push_back(y(t, i));
    }
    tracking.series.push_back(std::move(want));
    tracking.series.push_back(std::move(got));
  }
  f.panels.push_back(std::move(tracking));
  return report::RenderSvg(f);
}

// Files the task as a region, the repetitions as a session's trials and the
// learned input and P as a frame, in one transaction.
void Store(const GlobalOptions& g,
           const std::string& task,
           const IlcCliOptions& o,
           int steps,
           double horizon,
           const ilc::IlcResult& r,
           Json* doc) {
  auto kb = database::KnowledgeBase::Open(g.db);
  database::RegionRecord region;
  std::ostringstream name;
  name << "ilc-" << task << "-p" << steps << "-T" << horizon;
  if (!o.trajectory.empty()) name << "-" << o.trajectory;
  if (!o.process.empty()) {
    // Another command is another task: tell them apart by an FNV-1a hash.
    uint32_t hash = 2166136261u;
    for (unsigned char c : o.process) hash = (hash ^ c) * 16777619u;
    char hex[16];
    std::snprintf(hex, sizeof(hex), "%08x", hash);
    name << "-" << hex;
  }
  region.name = name.str();
  region.plant = o.process.empty() ? o.plant : "external";
  region.disturbance = "none";
  region.reference_json = Json{
      {"trajectory",
       o.trajectory.empty() ? "1 - cos(pi t / horizon)" : o.trajectory},
      {"horizon", horizon}}.dump();
  region.description = "repeated task: " + task + ", " + std::to_string(steps) +
                       " steps over " + FormatNumber(horizon) + " s";
  region.definition = "task = \"" + task + "\"\nprocess = \"" + o.process +
                      "\"\ntrajectory = \"" + o.trajectory +
                      "\"\nsteps = " + std::to_string(steps) +
                      "\nhorizon = " + FormatNumber(horizon, 17) + "\n";
  auto batch = kb.BeginBatch();
  const int64_t region_id = kb.EnsureRegion(region);
  // The settings that decide the repetitions, so the session can be rerun.
  Json settings{{"rho", o.options.rho},
                {"tol", o.options.tolerance},
                {"p0", o.p0},
                {"p0_scale", o.p0_scale}};
  if (o.p0 == "self-tuning") settings["rls_covariance"] = o.rls_covariance;
  const int64_t session =
      kb.BeginSession(region_id, o.options.method + "-ilc", settings.dump());
  for (size_t k = 0; k < r.sse.size(); ++k) {
    database::TrialRecord t;
    t.session_id = session;
    t.seq = static_cast<int64_t>(k + 1);
    t.params = {{"repetition", static_cast<double>(k)}};
    t.metrics = {{"sse", r.sse[k]}};
    t.objective = r.sse[k];
    t.detail_json = Json{{"rejected", ilc::Replaced(r.steps[k])},
                         {"step", ilc::ToString(r.steps[k])}}
                        .dump();
    kb.AddTrial(t);
  }
  database::FrameRecord frame;
  frame.region_id = region_id;
  frame.session_id = session;
  frame.learner = o.options.method + "-ilc";
  frame.evaluations = static_cast<int64_t>(r.sse.size());
  frame.status = r.converged_at >= 0 ? database::FrameStatus::kFinished
                                     : database::FrameStatus::kPartial;
  frame.ilc_json =
      Json{{"u", Rows(r.u)}, {"P", Rows(r.P)}, {"sse", r.sse}}.dump();
  (*doc)["frame"] = kb.AddFrame(frame);
  kb.EndSession(session,
                r.failed ? database::SessionStatus::kFailed
                         : database::SessionStatus::kFinished,
                r.message);
  batch.Commit();
  (*doc)["session"] = session;
  (*doc)["region"] = region.name;
}

int RunIlcCommand(const IlcCliOptions& given, const GlobalOptions& g) {
  IlcCliOptions o = given;  // with the default P0 resolved below
  std::string why;
  if (!o.options.IsValid(&why)) throw UsageError("ilc: " + why);
  if (!o.plot_file.empty()) report::CheckWritable(o.plot_file, "--plot");
  // The task: the built-in swing, or a trajectory file (p, h and q from it).
  int steps = o.steps;
  double horizon = o.horizon;
  Eigen::MatrixXd yd;
  if (!o.trajectory.empty()) {
    const auto tr = ilc::LoadTrajectoryCsv(o.trajectory);
    yd = tr.y;
    steps = static_cast<int>(yd.rows());
    horizon = tr.h * steps;
  } else {
    yd = ilc::DefaultTrajectory(steps, horizon);
  }
  const int q = static_cast<int>(yd.cols());
  const bool external = !o.process.empty();
  const int m = external ? o.inputs : 1;
  if (!external && q != 1) {
    throw UsageError(
        "ilc: the built-in plants have one output; the trajectory "
        "has " +
        std::to_string(q) + " (use --process for MIMO)");
  }
  // The default: the linear model for the built-in plants (it converges on
  // all three within the default 20 repetitions; the scaled identity does
  // not on the nonlinear two), the identity for a process adaptune knows
  // nothing of.
  // A --p0-scale given asks for the scaled identity.
  if (o.p0 == "auto")
    o.p0 = external || (o.p0_scale_option != nullptr &&
                        o.p0_scale_option->count() > 0)
               ? "identity"
               : "model";
  if (o.p0 == "model" && external) {
    throw UsageError(
        "ilc: --p0 model is the linear-msd model, for the built-in plants");
  }
  if (o.p0 == "self-tuning" && external) {
    // The regulator needs the output within the repetition, sample by
    // sample; the process protocol answers whole repetitions.
    throw UsageError(
        "ilc: --p0 self-tuning runs repetition 0 sample by sample, for the "
        "built-in plants");
  }
  if (o.p0 == "identified") {
    if (m != 1)
      throw UsageError("ilc: --p0 identified needs one input (--inputs 1)");
    if (o.options.method != "secant")
      throw UsageError("ilc: --p0 identified is for the secant method");
  }
  ilc::IlcOptions options = o.options;
  options.identify_p0 = o.p0 == "identified";
  std::unique_ptr<engine::LineProcess> process;
  ilc::Repetition repeat;
  if (external) {
    process = std::make_unique<engine::LineProcess>(o.process, o.timeout_s, "");
    repeat = engine::ProcessRepetition(process.get(), steps, q);
  } else {
    repeat = ilc::PlantRepetition(o.plant, steps, horizon);
  }
  Eigen::MatrixXd u0 = Eigen::MatrixXd::Zero(steps, m);
  Eigen::MatrixXd P0;
  if (o.p0 == "self-tuning") {
    // Repetition 0 by the self-tuning regulator, P^0 its model.
    const auto start =
        ilc::SelfTuningRepetition(repeat, yd, o.p0_scale, o.rls_covariance);
    u0 = start.u;
    P0 = start.P;
  } else {
    P0 = o.p0 == "model" ? ilc::LinearMsdModel(steps, horizon)
                         : ilc::IdentityModel(steps, q, m, o.p0_scale);
  }
  const auto r = ilc::RunIlc(repeat, yd, u0, P0, options);
  const std::string task = external ? "process" : o.plant;
  if (!o.plot_file.empty()) {
    Eigen::MatrixXd y_final = yd;
    if (!r.failed) {
      try {
        y_final = repeat(r.u);
      } catch (const std::runtime_error&) {
      }
    }
    report::WriteFileAtomically(o.plot_file,
                                Plot(r, yd, y_final, horizon / steps,
                                     task + ", " + o.options.method +
                                         ", p = " + std::to_string(steps)));
  }
  process.reset();  // the session is over: close the process's input
  if (r.failed || r.diverged)
    std::fprintf(stderr, "ilc: %s\n", r.message.c_str());
  Json doc = {{"method", o.options.method},
              {"plant", external ? Json(nullptr) : Json(o.plant)},
              {"process", external ? Json(o.process) : Json(nullptr)},
              {"steps", steps},
              {"inputs", m},
              {"outputs", q},
              {"horizon", horizon},
              {"sse", r.sse},
              {"rejected", Rejected(r)},
              {"step", StepNames(r)},
              {"converged_at",
               r.converged_at >= 0 ? Json(r.converged_at) : Json(nullptr)},
              {"u", Rows(r.u)},
              {"message", r.message},
              {"failed", r.failed},
              {"diverged", r.diverged}};
  if (o.store) Store(g, task, o, steps, horizon, r, &doc);
  if (g.json) {
    std::cout << doc.dump(2) << "\n";
    return r.failed || r.diverged ? 1 : 0;
  }
  report::Table t({{"repetition", Align::kRight},
                   {"SSE", Align::kRight},
                   {"SSE / SSE_0", Align::kRight},
                   {"", Align::kLeft}});
  for (size_t k = 0; k < r.sse.size(); ++k) {
    t.AddRow({std::to_string(k), FormatNumber(r.sse[k], 3),
              FormatNumber(r.sse[k] / r.sse[0], 3), StepNote(r.steps[k])});
  }
  std::printf("%s, %s, p = %d steps over %s s (m p = %d)\n\n%s\n%s\n",
              task.c_str(), o.options.method.c_str(), steps,
              FormatNumber(horizon).c_str(), m * steps, t.Render().c_str(),
              r.message.c_str());
  if (doc.contains("frame"))
    std::printf("stored as frame %lld of region %s\n",
                static_cast<long long>(doc["frame"].get<int64_t>()),
                doc["region"].get<std::string>().c_str());
  return r.failed || r.diverged ? 1 : 0;
}

}  // namespace

Action RegisterIlc(CLI::App* app, GlobalOptions* global) {
  auto o = std::make_shared<IlcCliOptions>();
  app->add_option("--plant", o->plant, "linear-msd, nonlinear-msd or pendulum")
      ->check(CLI::IsMember({"linear-msd", "nonlinear-msd", "pendulum"}));
  app->add_option("--steps", o->steps, "p, the task's steps")
      ->check(CLI::Range(1, 2000));
  app->add_option("--horizon", o->horizon,
                  "the task's duration in s; sample time = horizon / p")
      ->check(kPositiveFinite);
  app->add_option("--method", o->options.method,
                  "secant, p-type, inverse, direct-search, bfgs-fd, "
                  "powell, rosenbrock, era")
      ->check(CLI::IsMember({"secant", "p-type", "inverse", "direct-search",
                             "bfgs-fd", "powell", "rosenbrock", "era"}));
  app->add_option("--reps", o->options.max_repetitions,
                  "repetition limit after the initial one")
      ->check(CLI::Range(1, 100000));
  app->add_option("--rho", o->options.rho,
                  "Barnes' rejection threshold (0: no test)");
  app->add_option("--tol", o->options.tolerance,
                  "relative SSE that counts as converged");
  app->add_option("--small-step", o->options.small_step,
                  "size of a replacement step, relative to 1 + |u|");
  app->add_option("--cond-limit", o->options.condition_limit,
                  "the window's conditioning test: replace a step that would "
                  "make |R^-1|_F exceed this (0: no test)");
  app->add_flag(
      "--single-pass",
      [o](std::int64_t) { o->options.reorthogonalise = false; },
      "Gram-Schmidt once instead of twice for z (shows the stall with --rho "
      "0 --cond-limit 0)");
  app->add_option("--gain", o->options.gain, "p-type learning gain");
  app->add_option("--p0", o->p0,
                  "initial model: identity (scaled by --p0-scale), model "
                  "(the exact linear-msd lifted model) or identified (from "
                  "the first repetition, a step from the scaled identity: "
                  "one input, time invariant) or self-tuning (repetition 0 "
                  "run by a self-tuning regulator, P0 its model; built-in "
                  "plants); default auto: model for a "
                  "built-in plant, identity for --process or with "
                  "--p0-scale")
      ->check(CLI::IsMember(
          {"auto", "identity", "model", "identified", "self-tuning"}));
  o->p0_scale_option = app->add_option(
      "--p0-scale", o->p0_scale,
      "scale of the identity P0 (given without --p0: the identity); with "
      "--p0 self-tuning, the regulator's first estimate of b1");
  app->add_option("--rls-covariance", o->rls_covariance,
                  "--p0 self-tuning: the initial covariance of the "
                  "regulator's least-squares estimate (x I; its b1 starts at "
                  "--p0-scale)")
      ->check(kPositiveFinite);
  app->add_option("--plot", o->plot_file,
                  "SSE against repetition (log) and the final tracking (SVG)");
  app->add_option("--process", o->process,
                  "learn on an external process (JSON lines, INTERFACE.md) "
                  "instead of a built-in plant");
  app->add_option("--inputs", o->inputs,
                  "m, the process's inputs (with --process)")
      ->check(CLI::Range(1, 1000));
  app->add_option("--trajectory", o->trajectory,
                  "desired outputs (CSV: t = h .. p h, then q columns)")
      ->check(CLI::ExistingFile);
  app->add_option("--timeout", o->timeout_s, "s per repetition of a process")
      ->check(kPositiveFinite);
  app->add_flag("--store", o->store,
                "store the repetitions, the learned input and P as a frame");
  app->add_flag("--json", global->json,
                "print one JSON document on standard output");
  return [o, global] { return RunIlcCommand(*o, *global); };
}

}  // namespace adaptune::cli
