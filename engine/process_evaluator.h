#pragma once
// Drives an external process with the JSON-lines protocol of INTERFACE.md: one
// request
// {"params": {"NAME": VALUE, ...}} per line on its standard input, one reply
// {"rms": R, "me": M, "st": S} (or {"error": "..."}) per line on its standard
// output; its standard error passes through.
//
// Faults are outcomes, never hangs or crashes: a process that exits, closes
// its output, answers half a line or a line over the size limit, answers
// something that is not a JSON object with three finite numbers >= 0 (and a
// finite PI), or takes longer than the timeout makes that experiment failed
// with the reason. After any fault but an {"error"} reply the process is killed
// and a fresh one is started for the next experiment, so a stale or partial
// reply can never be taken for the next answer.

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

/// The outcome of an experiment that measured `rms`, `me` and `st`: failed
/// ("bad_reply") when one is not finite or below 0, ("overflow") when the PI
/// is not finite; else ok with the PI of `weights`. Every evaluator's answer
/// (a process's reply line, a Python callable's dict) passes through it.
ExperimentOutcome MetricsOutcome(double rms,
                                 double me,
                                 double st,
                                 const adaptive::PerformanceWeights& weights);

/// A command run once through /bin/sh -c that answers one JSON line per
/// request line, with the fault handling above: the transport under both
/// external-process protocols (parameter tuning and learning control).
///
/// At every end (the session's, a fault, a timeout, an interrupt) the whole
/// process group goes: standard input is closed, the command gets a moment to
/// exit, then its group (whatever it started in the background too) gets
/// SIGTERM and, after a short grace, SIGKILL. A reply line may be at most
/// `max_reply_bytes` long; a longer one is a fault.
class LineProcess {
 public:
  static constexpr size_t kDefaultMaxReplyBytes = size_t{64} << 20;  // 64 MiB
  /// `role` names the process in messages ("the evaluator exited ...").
  LineProcess(std::string command,
              double timeout_s,
              std::string directory,
              std::string role = "process",
              size_t max_reply_bytes = kDefaultMaxReplyBytes);
  ~LineProcess();  // ends the process group as above
  LineProcess(const LineProcess&) = delete;
  LineProcess& operator=(const LineProcess&) = delete;
  /// Sends `request` (one line, newline added) and reads one reply line. On a
  /// fault returns false with `status` (exited, timeout, failed) and
  /// `message`, and the process is gone (the next exchange starts a new one).
  bool Exchange(const std::string& request,
                std::string* reply,
                std::string* status,
                std::string* message);
  /// Kills the process (after a reply that was not a valid answer).
  void Restart() { Stop(true); }
  int starts() const { return starts_; }
  /// After an exchange that failed with "exited": true when the process closed
  /// its output at a line's end and exited with status 0 (or kept running),
  /// the way a conversation is ended on purpose.
  bool closed_cleanly() const { return closed_cleanly_; }
  const std::string& command() const { return command_; }

 private:
  bool Start(std::string* why);
  void Stop(bool kill_now);
  std::string command_;
  double timeout_s_;
  std::string directory_;
  std::string role_;
  pid_t pid_ = -1;
  bool reaped_ = false;  // the command has exited and been waited for
  int to_child_ = -1;
  int from_child_ = -1;
  std::string buffer_;  // bytes read past the last line
  size_t max_reply_bytes_;
  int starts_ = 0;
  bool closed_cleanly_ = false;
};

class ProcessEvaluator {
 public:
  /// `directory`: where the command runs (the region file's folder); empty: the
  /// current one.
  ProcessEvaluator(std::string command,
                   double timeout_s,
                   adaptive::PerformanceWeights weights,
                   std::vector<std::string> names,
                   std::string directory = "",
                   size_t max_reply_bytes = LineProcess::kDefaultMaxReplyBytes);
  ProcessEvaluator(const ProcessEvaluator&) = delete;
  ProcessEvaluator& operator=(const ProcessEvaluator&) = delete;

  ExperimentOutcome Evaluate(const std::vector<double>& values);
  int starts() const { return process_.starts(); }  // processes started so far

 private:
  LineProcess process_;
  adaptive::PerformanceWeights weights_;
  std::vector<std::string> names_;
};

}  // namespace adaptune::engine
