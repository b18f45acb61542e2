// adaptune mnmv: the uncertainty learner. Lim's closed-form minimum norm
// model-validating uncertainty at every frequency of measured data, an
// overbound by a low-order weight, and (with --region) the result stored as a
// frame of that region.

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "database/knowledge_base.h"
#include "engine/mnmv_session.h"
#include "report/files.h"
#include "report/svg_plot.h"
#include "report/table.h"
#include "uncertainty/frequency_data.h"
#include "uncertainty/time_history.h"

namespace adaptune::cli {
namespace {

using report::FormatNumber;
using Align = report::Table::Align;

struct MnmvCliOptions {
  std::string frequency_data;
  std::string plant_file, data_file;
  double excitation = 1e-6;
  std::string example;
  bool optimise_phi = false;
  int order = 2;
  std::string region;
  std::string plot_file;
};

std::string Plot(const engine::MnmvRun& run) {
  report::Figure f;
  f.title = "minimum norm model-validating uncertainty";
  f.x_label = "omega (rad/s)";
  f.log_x = true;
  report::Series zero{"delta, phi = 0", {}, {}, "#1f77b4", false};
  report::Series best{"delta, phi optimised", {}, {}, "#2ca02c", false};
  std::vector<report::Series> blocks;
  for (size_t j = 0; j < run.blocks.size(); ++j) {
    blocks.push_back({"block " + std::to_string(j + 1), {}, {}, "", true});
  }
  double lo = 1e300, hi = 0.0;
  for (const auto& r : run.results) {
    zero.x.push_back(r.omega);
    zero.y.push_back(r.at_zero.delta);
    if (r.optimised) {
      best.x.push_back(r.omega);
      best.y.push_back(r.optimised->delta);
    }
    for (size_t j = 0; j < blocks.size(); ++j) {
      blocks[j].x.push_back(r.omega);
      blocks[j].y.push_back(r.best().blocks[j]);
    }
    if (r.omega > 0.0) lo = std::min(lo, r.omega), hi = std::max(hi, r.omega);
  }
  report::Panel p{"bound (log)", {zero}, true};
  if (!best.x.empty()) p.series.push_back(best);
  if (blocks.size() > 1) {
    for (auto& b : blocks) p.series.push_back(std::move(b));
  }
  if (run.overbound && hi > 0.0) {
    report::Series w{
        "|W(j omega)|: " + run.overbound->Text(), {}, {}, "#d62728", false};
    for (int k = 0; k <= 200; ++k) {
      const double omega = lo * std::pow(hi / lo, k / 200.0);
      w.x.push_back(omega);
      w.y.push_back(run.overbound->Magnitude(omega));
    }
    p.series.push_back(std::move(w));
  }
  f.panels.push_back(std::move(p));
  return report::RenderSvg(f);
}

int RunMnmvCommand(const MnmvCliOptions& o, const GlobalOptions& g) {
  if (o.example == "plant") {
    std::cout << uncertainty::PlantModelToToml(
        uncertainty::ExamplePlantModel());
    return 0;
  }
  if (o.example == "time-history") {
    std::cout << uncertainty::TimeHistoryToCsv(
        uncertainty::ExampleTimeHistory(nullptr));
    return 0;
  }
  if (!o.example.empty()) {
    std::cout << uncertainty::FrequencyDataToJson(
        uncertainty::ExampleData(o.example == "closed-loop", nullptr));
    return 0;
  }
  const bool time_domain = !o.plant_file.empty() || !o.data_file.empty();
  if (time_domain == !o.frequency_data.empty() ||
      (time_domain && (o.plant_file.empty() || o.data_file.empty()))) {
    throw UsageError(
        "mnmv: give either --frequency-data FILE.json, or --plant FILE.toml "
        "and --data FILE.csv (or --example)");
  }
  if (!o.plot_file.empty()) report::CheckWritable(o.plot_file, "--plot");
  uncertainty::FrequencyData data;
  std::string source = o.frequency_data;
  if (time_domain) {
    const auto model = uncertainty::LoadPlantModelFile(o.plant_file);
    const auto history =
        uncertainty::LoadTimeHistoryCsv(o.data_file, model.n_u, model.n_y);
    data = uncertainty::FrequencyDataFromTimeHistory(model, history,
                                                     o.excitation, o.data_file);
    source = o.plant_file + " + " + o.data_file;
  } else {
    data = uncertainty::LoadFrequencyDataFile(o.frequency_data);
  }
  std::optional<database::KnowledgeBase> kb;
  if (!o.region.empty()) {  // a region of a knowledge base that exists
    RequireKnowledgeBase(g.db, "--region: '" + o.region + "'");
    kb.emplace(database::KnowledgeBase::Open(g.db, {.existing = true}));
    if (!kb->FindRegion(o.region)) {
      throw database::DatabaseError(
          database::ErrorKind::kBadInput,
          "--region: '" + o.region + "' is not in " + g.db);
    }
  }
  uncertainty::MnmvOptions options;
  options.optimise_phi = o.optimise_phi;
  const auto run = engine::RunMnmv(data, options, source, o.order);
  std::optional<engine::StoredMnmv> stored;
  if (kb) stored = engine::StoreMnmv(&*kb, o.region, run);
  if (!o.plot_file.empty()) report::WriteFileAtomically(o.plot_file, Plot(run));
  for (const auto& f : run.failures)
    std::fprintf(stderr, "mnmv: %s\n", f.message.c_str());

  if (g.json) {
    auto doc = nlohmann::ordered_json::parse(engine::MnmvJson(run));
    doc["session"] = stored ? nlohmann::ordered_json(stored->session_id)
                            : nlohmann::ordered_json(nullptr);
    doc["frame"] = stored ? nlohmann::ordered_json(stored->frame_id)
                          : nlohmann::ordered_json(nullptr);
    std::cout << doc.dump(2) << "\n";
    return 0;
  }
  std::vector<std::pair<std::string, Align>> columns = {
      {"omega (rad/s)", Align::kRight}, {"delta (phi = 0)", Align::kRight}};
  if (o.optimise_phi) columns.emplace_back("delta (phi opt)", Align::kRight);
  for (size_t j = 0; j < data.blocks.size(); ++j) {
    columns.emplace_back("block " + std::to_string(j + 1) + " (" +
                             std::to_string(data.blocks[j].m) + "x" +
                             std::to_string(data.blocks[j].n) + ")",
                         Align::kRight);
  }
  columns.emplace_back("eq. 31 residual", Align::kRight);
  if (run.overbound) columns.emplace_back("|W|", Align::kRight);
  report::Table t(columns);
  for (const auto& r : run.results) {
    std::vector<std::string> row = {FormatNumber(r.omega),
                                    FormatNumber(r.at_zero.delta)};
    if (o.optimise_phi) row.push_back(FormatNumber(r.optimised->delta));
    for (double b : r.best().blocks) row.push_back(FormatNumber(b));
    row.push_back(FormatNumber(r.best().residual, 2));
    if (run.overbound)
      row.push_back(FormatNumber(run.overbound->Magnitude(r.omega)));
    t.AddRow(row);
  }
  std::printf("%s", t.Render().c_str());
  std::printf("\n%zu frequencies bounded, %zu failed (%.3g s)\n",
              run.results.size(), run.failures.size(), run.seconds);
  if (run.overbound) {
    std::printf(
        "overbound (order %d): W(s) = %s, on average %.2f dB above the "
        "bounds\n",
        run.overbound->order, run.overbound->Text().c_str(),
        run.overbound->mean_excess_db);
  }
  if (stored) {
    std::printf("stored as frame %lld of region %s (session %lld) in %s\n",
                static_cast<long long>(stored->frame_id), o.region.c_str(),
                static_cast<long long>(stored->session_id), g.db.c_str());
  }
  return 0;
}

}  // namespace

Action RegisterMnmv(CLI::App* app, GlobalOptions* global) {
  auto o = std::make_shared<MnmvCliOptions>();
  app->add_option("--frequency-data", o->frequency_data,
                  "measured frequency responses (JSON, INTERFACE.md)");
  app->add_option("--plant", o->plant_file,
                  "state-space nominal augmented plant (TOML), with --data");
  app->add_option("--data", o->data_file,
                  "time histories t, r.., u.., y.. (CSV); the DFT is taken and "
                  "the excited bins are used");
  app->add_option("--excitation", o->excitation,
                  "a bin is excited when |R(k)| exceeds this share of the "
                  "largest")
      ->check(kPositiveFinite);
  app->add_option("--example", o->example,
                  "print a shipped example and stop: open-loop, closed-loop "
                  "(frequency data), plant, time-history")
      ->check(
          CLI::IsMember({"open-loop", "closed-loop", "plant", "time-history"}));
  app->add_flag("--optimise-phi", o->optimise_phi,
                "also use the null-space freedom phi (n_xi > n_y) to lower "
                "delta; both bounds are reported");
  app->add_option("--order", o->order,
                  "order of the overbounding weight W(s) (0-4; -1: none)")
      ->check(CLI::Range(-1, 4));
  app->add_option("--region", o->region,
                  "store the bounds as a frame of this region of the knowledge "
                  "base");
  app->add_option("--plot", o->plot_file,
                  "draw delta and the overbound against frequency (SVG, log "
                  "axes)");
  app->add_flag("--json", global->json,
                "print one JSON document on standard output");
  return [o, global] { return RunMnmvCommand(*o, *global); };
}

}  // namespace adaptune::cli
