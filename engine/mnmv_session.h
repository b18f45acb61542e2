#pragma once
// The uncertainty learner as a session of the knowledge base: Lim's bounds at
// every frequency of a data set, an overbound by a low-order weight, and the
// result stored as a frame of a named region (learner "mnmv"; one trial per
// frequency, objective = delta; the bounds document in the frame's bounds
// column).

#include <optional>
#include <string>
#include <vector>

#include "database/knowledge_base.h"
#include "uncertainty/frequency_data.h"
#include "uncertainty/overbound.h"

namespace adaptune::engine {

struct MnmvRun {
  std::string source;
  uncertainty::MnmvOptions options;
  std::vector<uncertainty::BlockSize> blocks;
  std::vector<uncertainty::MnmvResult> results;  // the frequencies that solved
  struct Failure {
    double omega = 0.0;
    int assumption = 0;
    std::string message;
  };
  std::vector<Failure> failures;
  std::optional<uncertainty::Overbound> overbound;
  double seconds = 0.0;  // in the bounds
};

/// Solves every frequency; a frequency whose data break an assumption is a
/// failure with its message, the others go on. Shape errors throw
/// std::invalid_argument.
MnmvRun RunMnmv(const uncertainty::FrequencyData& data,
                const uncertainty::MnmvOptions& options,
                const std::string& source,
                int overbound_order);

/// The `mnmv --json` document: {"bounds": [{"omega", "delta", "blocks", ...}],
/// "failures", "overbound"} (INTERFACE.md, with more fields).
std::string MnmvJson(const MnmvRun& run);

struct StoredMnmv {
  int64_t session_id = 0, frame_id = 0;
};
/// Stores the run as a session and a frame of `region`, which must be in the
/// knowledge base (DatabaseError kBadInput otherwise; nothing is written).
StoredMnmv StoreMnmv(database::KnowledgeBase* kb,
                     const std::string& region,
                     const MnmvRun& run);

}  // namespace adaptune::engine
