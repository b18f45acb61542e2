#pragma once
// Online tuning rules generated from a frame (Gao et al. section 6: "if RMS is
// above the threshold, then tune Ltilde"). For every metric (rms, me, st) and
// every tolerance level, one CLIPS rule: when the window's metric exceeds
// level x the frame's value of that metric at S_opt (and not the next level's
// threshold: each level's rule covers its band, so one window gets one
// proposal per metric and parameter, the highest level's), propose to move the
// parameter the metric is most sensitive to (largest mean |elasticity| in the
// frame's sensitivity table) in the direction that lowers it on average (the
// sign of the signed mean), by the level's bounded factor. The next most
// sensitive parameters get the same rules with a smaller claim (their excess is
// scaled by their sensitivity relative to the first), so that one of them
// takes over when the bounds hold the first at its limit. A rule proposes only
// on windows after the region's entry and not in a direction that is tabu
// (what kb/supervisor_vetoes.clp would drop is not proposed). The rules only
// propose; kb/supervisor.clp decides which proposal is applied, bounds it and
// undoes it when it did not help. The text is stored with the frame and loaded
// into the running supervisor as it is.

#include <string>
#include <vector>

#include "adaptive/metrics.h"
#include "database/knowledge_base.h"

namespace adaptune::engine {

struct ToleranceLevel {
  double above = 1.25;  // threshold = above x the frame's metric at S_opt
  double step = 0.10;   // the parameter is multiplied by 1 + step, or divided
};

struct RuleGenerationOptions {
  /// Two levels: a mild excess moves 10 %, a severe one (twice the optimum's
  /// value) 25 %.
  std::vector<ToleranceLevel> levels = {{1.25, 0.10}, {2.0, 0.25}};
  /// Parameters that move a metric at least this share as strongly as the most
  /// sensitive one get rules too (with their excess scaled by the share).
  double min_share = 0.1;
};

/// The CLIPS text of the tuning rules of `frame` (region, S_opt metrics and
/// sensitivity table); `weights` turn a metric's excess into PI units. A metric
/// without a positive value at S_opt, or whose table row is all zero, gets no
/// rule (a comment says why). Parameter names that are not plain CLIPS symbols
/// are skipped the same way.
std::string GenerateTuningRules(const database::FrameRecord& frame,
                                const adaptive::PerformanceWeights& weights,
                                const RuleGenerationOptions& options = {});

/// The CLIPS-safe form of a region name used inside rule names.
std::string RuleNamePart(const std::string& text);

}  // namespace adaptune::engine
