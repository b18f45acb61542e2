#pragma once
// A campaign: many operating regions, variations of one base region, learned
// as one job (`adaptune campaign FILE.toml`, docs/campaign.md).
//
//   name = "fopdt-family"
//   base = "fopdt-pid.toml"         # a plant region file (beside this one), or
//   "builtin" [search]                        # the campaign's search settings,
//   over each region's strategy = "parabolic"
//   [[variations]]                  # an explicit list of overrides
//   name = "slow"                   # optional: the region's suffix
//   set = {"plant.den[0]" = 14.0}
//   [grid]                          # every combination, keys in file order
//   "plant.delay" = [1.0, 2.0, 3.0]
//   "reference.omega" = [0.8, 1.2]
//   [monte_carlo]                   # samples, reproducible from the seed
//   count = 8
//   seed = 1
//   [monte_carlo.keys]
//   "plant.delay" = {distribution = "uniform", low = 1.0, high = 3.0}
//   "plant.num[0]" = {distribution = "normal", mean = 1.0, std = 0.1}
//   "reference.omega" = {distribution = "log-uniform", low = 0.5, high = 2.0}
//
// A key is a path into the base region file (tables by dots, arrays by
// [index]) naming a number the file already has. Each variation is a region
// named NAME-SUFFIX: the list's own name or l1, l2, ...; g followed by the
// grid indices (g0-1: the first key's first value, the second's second);
// mc1, mc2, ... for the samples. Names and values depend only on the file.
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "adaptive/region.h"
#include "database/knowledge_base.h"
#include "engine/learn_session.h"

namespace adaptune::engine {

struct CampaignRegion {
  std::string name;
  std::vector<std::pair<std::string, double>> keys;  // the varied values
  adaptive::Region region;                           // validated
};

struct Campaign {
  std::string name;
  std::string description;
  std::string source;                    // the file, for messages
  std::vector<std::string> varied_keys;  // every key any variation sets
  std::vector<CampaignRegion> regions;   // list, then grid, then samples
};

/// Strict read: an unknown key, a path the base region lacks or that names no
/// number, an empty grid axis, a bad distribution: config::ConfigError naming
/// the file, line and key. Every region is built and validated here, so
/// nothing is learned from a campaign with one bad variation.
Campaign LoadCampaign(const std::string& path);
Campaign ParseCampaign(const std::string& toml_text,
                       const std::string& source,
                       const std::string& directory);

/// What became of a region in a campaign run.
struct CampaignOutcome {
  std::string region;
  // learned | resumed | skipped (had a frame) | partial (its session spent
  // its budget: a partial frame, kept; --force relearns) | failed |
  // interrupted | running (in another process) | done, waiting (status only)
  std::string status;
  int64_t session = 0, frame = 0;
  std::string message;
};

struct CampaignOptions {
  int jobs = 1;        // worker processes, each running whole sessions
  bool force = false;  // relearn regions that have a current frame
  /// One of many workers on a shared PostgreSQL knowledge base, anywhere:
  /// see RunCampaign.
  bool worker = false;
  std::optional<std::string> strategy;  // over the regions' [search]
  std::optional<int> max_evals;
  /// Told of each region as a worker finishes it (in the worker's process).
  std::function<void(const CampaignOutcome&)> progress;
};

/// Throws DatabaseError (bad input) naming the first region `kb_path` holds
/// under a campaign region's name with another definition: nothing is
/// learned then.
void CheckCampaignRegions(const std::string& kb_path, const Campaign& c);

/// Learns every region without a current Hooke-Jeeves frame (all with
/// `force`): a region whose last session was interrupted or failed is resumed
/// from its journal, so no trial runs twice; one another process is running
/// is left to it. With jobs > 1 the regions are shared out to that many
/// forked workers as each becomes free, each with its own connection. Returns
/// one outcome per region, in the campaign's order. Throws Interrupted after
/// SIGINT / SIGTERM, once every worker has stopped (their sessions
/// interrupted and resumable).
///
/// With `worker` (a PostgreSQL knowledge base; not with `force` or jobs > 1)
/// this process is one of any number of workers started anywhere on the same
/// campaign: it takes the first region no one has claimed
/// (KnowledgeBase::TryClaim), learns or resumes it, and goes on until every
/// region is done; while other workers still hold regions it waits for them,
/// so that the region of a worker that dies (its claim and its session's
/// lease end with its connection) is resumed from its journal by one that
/// lives. A region that fails is tried once by each worker that meets it
/// failed when it starts, and not again.
std::vector<CampaignOutcome> RunCampaign(const std::string& kb_path,
                                         const Campaign& campaign,
                                         const CampaignOptions& options);

/// The state of each region in the knowledge base, learning nothing:
/// skipped (has a frame: "done"), running, interrupted, failed, or waiting.
std::vector<CampaignOutcome> CampaignStatus(const std::string& kb_path,
                                            const Campaign& campaign);

}  // namespace adaptune::engine
