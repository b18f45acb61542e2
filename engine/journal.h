#pragma once
// The bridge between experiments (adaptive/) and the knowledge base
// (database/): how a region, a run and a one-run session become rows. Every
// learner journals its trials through these calls.

#include <cstdint>

#include "adaptive/closed_loop.h"
#include "adaptive/region.h"
#include "database/knowledge_base.h"

namespace adaptune::engine {

/// The region as the database keeps it: its name, plant, disturbance, reference
/// model (JSON) and the whole region file (TOML).
database::RegionRecord RegionRecordOf(const adaptive::Region& region);

/// `record`, or the region `kb` already holds under its name when that one's
/// definition is the same region written in an earlier form of the region
/// file (a knowledge base made before the [plant] table): the stored record
/// then goes to EnsureRegion, so frames keep filing under it.
database::RegionRecord StoredOrNew(const database::KnowledgeBase& kb,
                                   const database::RegionRecord& record);

/// S as named values, in the controller's order.
database::NamedValues ParamsOf(const adaptive::ControllerParameters& S);
/// rms, me, st, pi (null when the run diverged or the solver failed).
database::NamedOptionals MetricsOf(const adaptive::RunResult& run);

/// One experiment as a trial row: parameters, metrics, objective = PI, status =
/// the simulation's termination, and the simulator's counters in `detail`.
database::TrialRecord TrialRecordOf(const adaptive::RunResult& run,
                                    int64_t session_id,
                                    int64_t seq,
                                    double wall_seconds);

struct RecordedRun {
  int64_t region_id = 0;
  int64_t session_id = 0;
  int64_t trial_id = 0;
};

/// Stores one run as a one-trial session of learner "simulate" (`adaptune
/// simulate --record`).
RecordedRun RecordSimulation(database::KnowledgeBase* kb,
                             const adaptive::Region& region,
                             const adaptive::RunResult& run,
                             bool open_loop,
                             double wall_seconds);

}  // namespace adaptune::engine
