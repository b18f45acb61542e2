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
  std::string p0 = "identity";
  double p0_scale = 0.05;
  std::string plot_file;
  bool store = false;
  ilc::IlcOptions options;
};

Json Rows(const Eigen::MatrixXd& m) {
  Json rows = Json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    Json row = Json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(row);
  }
  return rows;
}

// One figure, two panels on a shared integer axis: the relative SSE against
// repetition (log), and the final repetition's tracking against step (t = k h).
std::string Plot(const ilc::IlcResult& r,
                 const Eigen::MatrixXd& yd,
                 const Eigen::MatrixXd& y,
                 const std::string& title) {
  report::Figure f;
  f.title = title;
  f.x_label = "repetition (top); step k, t = k h (bottom)";
  report::Series sse{"SSE / SSE of repetition 0", {}, {}, "#1f77b4", false};
  for (size_t k = 0; k < r.sse.size(); ++k) {
    if (!(r.sse[k] > 0.0)) continue;
    sse.x.push_back(static_cast<double>(k));
    sse.y.push_back(r.sse[k] / r.sse[0]);
  }
  f.panels.push_back({"relative SSE (log)", {sse}, true});
  report::Series want{"desired alpha", {}, {}, "#7f7f7f", true};
  report::Series got{"final repetition", {}, {}, "#d62728", false};
  for (Eigen::Index t = 0; t < yd.rows(); ++t) {
    want.x.push_back(static_cast<double>(t + 1));
    want.y.push_back(yd(t, 0));
    got.x.push_back(static_cast<double>(t + 1));
    got.y.push_back(y(t, 0));
  }
  f.panels.push_back({"alpha (rad)", {want, got}, false});
  return report::RenderSvg(f);
}

int RunIlcCommand(const IlcCliOptions& o, const GlobalOptions& g) {
  std::string why;
  if (!o.options.IsValid(&why)) throw UsageError("ilc: " + why);
  if (!o.plot_file.empty()) report::CheckWritable(o.plot_file, "--plot");
  const auto repeat = ilc::PlantRepetition(o.plant, o.steps, o.horizon);
  const Eigen::MatrixXd yd = ilc::DefaultTrajectory(o.steps, o.horizon);
  const Eigen::MatrixXd P0 =
      o.p0 == "model" ? ilc::LinearMsdModel(o.steps, o.horizon)
                      : Eigen::MatrixXd(o.p0_scale * Eigen::MatrixXd::Identity(
                                                         o.steps, o.steps));
  const auto r =
      ilc::RunIlc(repeat, yd, Eigen::MatrixXd::Zero(o.steps, 1), P0, o.options);
  if (!o.plot_file.empty()) {
    report::WriteFileAtomically(o.plot_file,
                                Plot(r, yd, repeat(r.u),
                                     o.plant + ", " + o.options.method +
                                         ", p = " + std::to_string(o.steps)));
  }
  Json doc = {{"method", o.options.method},
              {"plant", o.plant},
              {"steps", o.steps},
              {"inputs", 1},
              {"outputs", 1},
              {"horizon", o.horizon},
              {"sse", r.sse},
              {"rejected", r.rejected},
              {"converged_at",
               r.converged_at >= 0 ? Json(r.converged_at) : Json(nullptr)},
              {"u", Rows(r.u)},
              {"message", r.message},
              {"failed", r.failed}};
  if (o.store) {
    // The task is a region of its own: plant, steps, horizon, trajectory.
    auto kb = database::KnowledgeBase::Open(g.db);
    database::RegionRecord region;
    std::ostringstream name;
    name << "ilc-" << o.plant << "-p" << o.steps << "-T" << o.horizon;
    region.name = name.str();
    region.plant = o.plant;
    region.disturbance = "none";
    region.reference_json = Json{
        {"trajectory", "1 - cos(pi t / horizon)"},
        {"horizon", o.horizon}}.dump();
    region.description = "repeated task: " + o.plant +
                         " swinging 0 -> 2 rad in " + FormatNumber(o.horizon) +
                         " s, " + std::to_string(o.steps) + " steps";
    region.definition = "plant = \"" + o.plant +
                        "\"\nsteps = " + std::to_string(o.steps) +
                        "\nhorizon = " + FormatNumber(o.horizon, 17) + "\n";
    auto batch = kb.BeginBatch();
    const int64_t region_id = kb.EnsureRegion(region);
    const int64_t session = kb.BeginSession(
        region_id, o.options.method + "-ilc",
        Json{{"rho", o.options.rho}, {"tol", o.options.tolerance}, {"p0", o.p0}}
            .dump());
    for (size_t k = 0; k < r.sse.size(); ++k) {
      database::TrialRecord t;
      t.session_id = session;
      t.seq = static_cast<int64_t>(k + 1);
      t.params = {{"repetition", static_cast<double>(k)}};
      t.metrics = {{"sse", r.sse[k]}};
      t.objective = r.sse[k];
      t.detail_json =
          Json{{"rejected", static_cast<bool>(r.rejected[k])}}.dump();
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
    doc["frame"] = kb.AddFrame(frame);
    kb.EndSession(session, database::SessionStatus::kFinished, r.message);
    batch.Commit();
    doc["session"] = session;
    doc["region"] = region.name;
  }
  if (g.json) {
    std::cout << doc.dump(2) << "\n";
    return 0;
  }
  report::Table t({{"repetition", Align::kRight},
                   {"SSE", Align::kRight},
                   {"SSE / SSE_0", Align::kRight},
                   {"", Align::kLeft}});
  for (size_t k = 0; k < r.sse.size(); ++k) {
    t.AddRow(
        {std::to_string(k), FormatNumber(r.sse[k], 3),
         FormatNumber(r.sse[k] / r.sse[0], 3),
         r.rejected[k] ? "step rejected (Barnes): small step along z" : ""});
  }
  std::printf("%s, %s, p = %d steps over %s s (m p = %d)\n\n%s\n%s\n",
              o.plant.c_str(), o.options.method.c_str(), o.steps,
              FormatNumber(o.horizon).c_str(), o.steps, t.Render().c_str(),
              r.message.c_str());
  if (doc.contains("frame"))
    std::printf("stored as frame %lld of region %s\n",
                static_cast<long long>(doc["frame"].get<int64_t>()),
                doc["region"].get<std::string>().c_str());
  return 0;
}

}  // namespace

Action RegisterIlc(CLI::App* app, GlobalOptions* global) {
  auto o = std::make_shared<IlcCliOptions>();
  app->add_option("--plant", o->plant, "linear-msd, nonlinear-msd or pendulum")
      ->check(CLI::IsMember({"linear-msd", "nonlinear-msd", "pendulum"}));
  app->add_option("--steps", o->steps, "p, the task's steps (default 9)")
      ->check(CLI::Range(1, 2000));
  app->add_option("--horizon", o->horizon,
                  "the task's duration in s; sample time = horizon / p")
      ->check(CLI::PositiveNumber);
  app->add_option("--method", o->options.method,
                  "secant (default), p-type, inverse")
      ->check(CLI::IsMember({"secant", "p-type", "inverse"}));
  app->add_option("--reps", o->options.max_repetitions,
                  "repetition limit after the initial one (default 20)")
      ->check(CLI::Range(1, 100000));
  app->add_option("--rho", o->options.rho,
                  "Barnes' rejection threshold (default 1e-4; 0: no test)");
  app->add_option("--tol", o->options.tolerance,
                  "relative SSE that counts as converged (default 1e-20)");
  app->add_option("--small-step", o->options.small_step,
                  "size of a replacement step, relative to 1 + |u| (1e-8)");
  app->add_option("--gain", o->options.gain,
                  "p-type learning gain (default 1)");
  app->add_option("--p0", o->p0,
                  "initial model: identity (scaled by --p0-scale) or model "
                  "(the exact linear-msd lifted model)")
      ->check(CLI::IsMember({"identity", "model"}));
  app->add_option("--p0-scale", o->p0_scale, "scale of the identity P0 (0.05)");
  app->add_option("--plot", o->plot_file,
                  "SSE against repetition (log) and the final tracking (SVG)");
  app->add_flag("--store", o->store,
                "store the repetitions, the learned input and P as a frame");
  app->add_flag("--json", global->json,
                "print one JSON document on standard output");
  return [o, global] { return RunIlcCommand(*o, *global); };
}

}  // namespace adaptune::cli
