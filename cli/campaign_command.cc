// adaptune campaign: many operating regions, variations of one base region,
// learned as one job (engine/campaign.h, docs/campaign.md).

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "cli/commands.h"
#include "config/tuning.h"
#include "database/knowledge_base.h"
#include "engine/campaign.h"
#include "engine/interrupt.h"
#include "report/files.h"
#include "report/svg_plot.h"
#include "report/table.h"

namespace adaptune::cli {
namespace {

using Json = nlohmann::ordered_json;
using report::FormatNumber;
using Align = report::Table::Align;

struct CampaignCliOptions {
  std::string file;
  int jobs = 1;
  bool force = false;
  bool worker = false;
  bool status = false;
  std::string strategy;
  int max_evals = 0;
  std::string plot_file;
};

struct Row {
  engine::CampaignOutcome outcome;
  const engine::CampaignRegion* region = nullptr;
  std::optional<database::FrameRecord> frame;
};

// S_opt against the first varied key, one panel per tuned parameter and one
// for the PI: the gain schedule the frames make.
std::string Plot(const engine::Campaign& c, const std::vector<Row>& rows) {
  report::Figure f;
  f.title = c.name + ": S_opt of each region";
  f.x_label = c.varied_keys.empty() ? "region" : c.varied_keys.front();
  std::map<std::string, report::Series> params;
  report::Series pi{"PI at S_opt", {}, {}, "#d62728", false};
  std::vector<std::string> order;
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    if (!r.frame) continue;
    double x = static_cast<double>(i + 1);
    for (const auto& [k, v] : r.region->keys)
      if (k == f.x_label) x = v;
    for (const auto& [name, value] : r.frame->optimal_params) {
      if (!params.count(name)) {
        params[name] = report::Series{name, {}, {}, "", false};
        order.push_back(name);
      }
      params[name].x.push_back(x);
      params[name].y.push_back(value);
    }
    if (const auto p = database::ValueOf(r.frame->optimal_metrics, "pi")) {
      pi.x.push_back(x);
      pi.y.push_back(*p);
    }
  }
  for (const auto& name : order) f.panels.push_back({name, {params[name]}});
  f.panels.push_back({"PI", {pi}});
  return report::RenderSvg(f);
}

int RunCampaignCommand(const CampaignCliOptions& o, const GlobalOptions& g) {
  if (o.jobs < 1) throw UsageError("campaign: --jobs must be at least 1");
  const auto campaign = engine::LoadCampaign(o.file);
  if (!o.plot_file.empty()) report::CheckWritable(o.plot_file, "--plot");
  std::vector<engine::CampaignOutcome> outcomes;
  if (o.status) {
    outcomes = engine::CampaignStatus(g.db, campaign);
  } else {
    engine::CampaignOptions options;
    options.jobs = o.jobs;
    options.force = o.force;
    options.worker = o.worker;
    if (!o.strategy.empty()) options.strategy = o.strategy;
    if (o.max_evals > 0) options.max_evals = o.max_evals;
    options.progress = [](const engine::CampaignOutcome& r) {
      std::fprintf(
          stderr, "campaign: %s: %s%s%s\n", r.region.c_str(), r.status.c_str(),
          r.frame != 0 ? (" (frame " + std::to_string(r.frame) + ")").c_str()
                       : "",
          r.status == "failed" ? (": " + report::OneLine(r.message)).c_str()
                               : "");
    };
    engine::InstallInterruptHandlers();
    outcomes = engine::RunCampaign(g.db, campaign, options);
  }
  std::vector<Row> rows;
  std::optional<database::KnowledgeBase> kb;
  if (database::IsServerAddress(g.db) || std::filesystem::exists(g.db)) {
    database::OpenOptions read;
    read.read_only = true;
    kb.emplace(database::KnowledgeBase::Open(g.db, read));
  }
  for (size_t i = 0; i < outcomes.size(); ++i) {
    Row r{outcomes[i], &campaign.regions[i], std::nullopt};
    if (kb && r.outcome.frame != 0) r.frame = kb->GetFrame(r.outcome.frame);
    rows.push_back(std::move(r));
  }
  if (!o.plot_file.empty())
    report::WriteFileAtomically(o.plot_file, Plot(campaign, rows));
  std::map<std::string, int> counts;
  for (const auto& r : rows) ++counts[r.outcome.status];
  auto count = [&counts](const char* s) {
    const auto it = counts.find(s);
    return it == counts.end() ? 0 : it->second;
  };
  const bool ok = count("failed") == 0 && count("running") == 0 &&
                  (o.status || count("waiting") + count("interrupted") == 0);
  if (g.json) {
    Json regions = Json::array();
    for (const auto& r : rows) {
      Json keys = Json::object();
      for (const auto& [k, v] : r.region->keys) keys[k] = v;
      Json entry = {
          {"region", r.outcome.region},
          {"keys", keys},
          {"status", r.outcome.status},
          {"session", r.outcome.session ? Json(r.outcome.session) : Json()},
          {"frame", r.outcome.frame ? Json(r.outcome.frame) : Json()},
          {"message", r.outcome.message}};
      if (r.frame) {
        Json params = Json::object();
        for (const auto& [k, v] : r.frame->optimal_params) params[k] = v;
        const auto pi0 = database::ValueOf(r.frame->initial_metrics, "pi");
        const auto pi = database::ValueOf(r.frame->optimal_metrics, "pi");
        entry["optimal"] = {{"params", params},
                            {"pi", pi ? Json(*pi) : Json()}};
        entry["initial_pi"] = pi0 ? Json(*pi0) : Json();
        entry["evaluations"] = r.frame->evaluations;
      }
      regions.push_back(entry);
    }
    Json summary = Json::object();
    for (const auto& [k, n] : counts) summary[k] = n;
    std::cout << Json{{"campaign", campaign.name},
                      {"regions", regions},
                      {"counts", summary}}
                     .dump(2)
              << "\n";
    return ok ? 0 : 1;
  }
  std::vector<std::pair<std::string, Align>> columns = {
      {"region", Align::kLeft}};
  for (const auto& k : campaign.varied_keys)
    columns.emplace_back(k, Align::kRight);
  columns.emplace_back("status", Align::kLeft);
  std::vector<std::string> params;
  for (const auto& r : rows) {
    if (!r.frame) continue;
    for (const auto& [k, v] : r.frame->optimal_params)
      if (std::find(params.begin(), params.end(), k) == params.end())
        params.push_back(k);
  }
  for (const auto& p : params) columns.emplace_back(p, Align::kRight);
  for (const char* c : {"PI start", "PI S_opt", "experiments"})
    columns.emplace_back(c, Align::kRight);
  report::Table t(columns);
  for (const auto& r : rows) {
    std::vector<std::string> cells = {r.outcome.region};
    for (const auto& k : campaign.varied_keys) {
      std::string cell = "-";
      for (const auto& [key, v] : r.region->keys)
        if (key == k) cell = FormatNumber(v, 4);
      cells.push_back(cell);
    }
    cells.push_back(r.outcome.status);
    for (const auto& p : params) {
      std::string cell = "-";
      if (r.frame)
        for (const auto& [k, v] : r.frame->optimal_params)
          if (k == p) cell = FormatNumber(v, 4);
      cells.push_back(cell);
    }
    const auto pi0 = r.frame ? database::ValueOf(r.frame->initial_metrics, "pi")
                             : std::nullopt;
    const auto pi = r.frame ? database::ValueOf(r.frame->optimal_metrics, "pi")
                            : std::nullopt;
    cells.push_back(pi0 ? FormatNumber(*pi0, 4) : "-");
    cells.push_back(pi ? FormatNumber(*pi, 4) : "-");
    cells.push_back(r.frame ? std::to_string(r.frame->evaluations) : "-");
    t.AddRow(cells);
  }
  std::string summary;
  for (const auto& [k, n] : counts)
    summary += (summary.empty() ? "" : ", ") + std::to_string(n) + " " + k;
  std::printf("campaign %s: %zu regions (%s) in %s\n\n%s",
              campaign.name.c_str(), rows.size(), summary.c_str(), g.db.c_str(),
              t.Render().c_str());
  for (const auto& r : rows)
    if (r.outcome.status == "failed")
      std::fprintf(stderr, "campaign: %s failed: %s\n",
                   r.outcome.region.c_str(),
                   report::OneLine(r.outcome.message).c_str());
  return ok ? 0 : 1;
}

}  // namespace

Action RegisterCampaign(CLI::App* app, GlobalOptions* global) {
  auto o = std::make_shared<CampaignCliOptions>();
  app->add_option("file", o->file, "the campaign file (TOML, docs/campaign.md)")
      ->required();
  app->add_option("--jobs", o->jobs,
                  "worker processes, each learning whole regions");
  app->add_flag("--force", o->force, "relearn the regions that have a frame");
  app->add_flag("--worker", o->worker,
                "one of many workers on a PostgreSQL --db: take unclaimed "
                "regions until all are learned");
  app->add_flag("--status", o->status,
                "show each region's state; learn nothing");
  app->add_option(
         "--strategy", o->strategy,
         config::SearchStrategyChoices() + ", over the regions' [search]")
      ->check(CLI::IsMember(config::SearchStrategies()));
  app->add_option("--max-evals", o->max_evals, "experiment budget per region")
      ->check(kPositiveFinite);
  app->add_option("--plot", o->plot_file,
                  "S_opt against the first varied key (SVG)");
  app->add_flag("--json", global->json, "one JSON document on stdout");
  return [o, global] { return RunCampaignCommand(*o, *global); };
}

}  // namespace adaptune::cli
