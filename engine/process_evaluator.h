#pragma once
// Drives an external process with the JSON-lines protocol of INTERFACE.md: one
// request
// {"params": {"NAME": VALUE, ...}} per line on its standard input, one reply
// {"rms": R, "me": M, "st": S} (or {"error": "..."}) per line on its standard
// output; its standard error passes through.
//
// Faults are outcomes, never hangs or crashes: a process that exits, answers
// half a line, answers something that is not a JSON object with three finite
// numbers, or takes longer than the timeout makes that experiment failed with
// the reason. After any fault but an {"error"} reply the process is killed and
// a fresh one is started for the next experiment, so a stale or partial reply
// can never be taken for the next answer.

#include <sys/types.h>

#include <string>
#include <utility>
#include <vector>

#include "adaptive/metrics.h"
#include "engine/hooke_jeeves.h"

namespace adaptune::engine {

/// Parses one reply line of the protocol. `fault` is set when the reply is not
/// a valid answer (the process must then be restarted); an {"error": ...} reply
/// is a failed outcome without a fault.
ExperimentOutcome ParseEvaluatorReply(
    const std::string& line,
    const adaptive::PerformanceWeights& weights,
    bool* fault);

class ProcessEvaluator {
 public:
  /// `directory`: where the command runs (the region file's folder); empty: the
  /// current one.
  ProcessEvaluator(std::string command,
                   double timeout_s,
                   adaptive::PerformanceWeights weights,
                   std::vector<std::string> names,
                   std::string directory = "");
  ~ProcessEvaluator();  // closes standard input (the session is over), then
                        // waits briefly, then kills
  ProcessEvaluator(const ProcessEvaluator&) = delete;
  ProcessEvaluator& operator=(const ProcessEvaluator&) = delete;

  ExperimentOutcome Evaluate(const std::vector<double>& values);
  int starts() const { return starts_; }  // processes started so far

 private:
  bool Start(std::string* why);
  void Stop(bool kill_now);
  std::string command_;
  double timeout_s_;
  adaptive::PerformanceWeights weights_;
  std::vector<std::string> names_;
  std::string directory_;
  pid_t pid_ = -1;
  int to_child_ = -1;
  int from_child_ = -1;
  std::string buffer_;  // bytes read past the last line
  int starts_ = 0;
};

}  // namespace adaptune::engine
