#pragma once
// The online supervisor beside a loop that runs elsewhere (`adaptune supervise
// --process CMD`, INTERFACE.md): the loop is a process started once, which
// reports each window as it ends, one JSON line,
//   {"t": T, "rms": R, "me": M, "st": S, "region": NAME, "signature": {...}}
// (`region`: the region the loop is in from now on, when it announces one;
// `signature`: reference_omega, reference_zeta, effort_rms, effort_frequency
// and effort_line_share, what identifies an unannounced region, as
// adaptive::Signature), and adaptune answers every window with the whole set
// S the loop is to use from now on:
//   {"params": {NAME: VALUE, ...}, "region": NAME, "how": HOW,
//    "changes": [{"rule": R, "param": P, "from": X, "to": Y}, ...]}
// with HOW announced | identified | nearest | kept. Before the first window it
// sends the starting S from the start region's frame. The loop ends the
// supervision by closing its output (exit status 0). Every window is a trial
// of a session with learner "supervisor", journaled as it is answered, so a
// kill leaves every decision made so far (`query trials N`). A loop that
// misbehaves (exits otherwise, half a line, not JSON, a missing or non-finite
// number, a window not after the last, no line within the timeout) ends the
// supervision: the session fails with the reason, and the parameters last
// sent stay the answer of record.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "adaptive/region.h"
#include "database/knowledge_base.h"
#include "engine/supervisor.h"

namespace adaptune::engine {

struct LiveSupervisionOptions {
  std::string command;     // run through /bin/sh -c
  double timeout_s = 60;   // the most a window's report may take
  std::string directory;   // the process's working folder ("" = ours)
  adaptive::Region start;  // the region the loop starts in: S, weights
  // Regions the loop may announce besides those the knowledge base defines
  // (a scenario's): a region without a frame needs its definition for the
  // nearest known one to be found.
  std::vector<adaptive::Region> regions;
  SupervisorOptions supervisor;
};

/// One window of the loop, as it ended.
struct WindowInput {
  double t = 0.0;  // s, the window's end; later than the last window's
  double rms = 0.0, me = 0.0, st = 0.0;  // finite, >= 0
  std::string region;  // the region the loop is in from now on ("" = none)
  std::optional<adaptive::Signature> signature;  // identifies a region
};

/// What the loop is to do from now on.
struct Decision {
  adaptive::ControllerParameters params;  // the whole S
  std::string region;  // the region of the frame in use ("" = none yet)
  std::string how;     // announced | identified | nearest | kept
  struct Change {
    std::string rule, parameter, reason;
    double from = 0.0, to = 0.0;
  };
  std::vector<Change> changes;  // made at this window, with their rules
};

/// The online supervisor for a program's own loop, one Step per window: the
/// same rules, frames and explanation as `supervise`, the supervision a
/// session of `kb` (learner "supervisor", a trial per window, journaled as
/// it is decided). `options.command` and `timeout_s` are not used.
class OnlineSupervisor {
 public:
  OnlineSupervisor(database::KnowledgeBase* kb,
                   const LiveSupervisionOptions& options,
                   const std::string& session_options_json = "{}");
  ~OnlineSupervisor();
  OnlineSupervisor(const OnlineSupervisor&) = delete;
  OnlineSupervisor& operator=(const OnlineSupervisor&) = delete;
  /// Before the first window: the starting S from the start region's frame.
  const Decision& start() const;
  /// Decides after a window. Throws std::invalid_argument, naming what is
  /// wrong, for a window whose t is not after the last one's or whose
  /// numbers are not finite and >= 0; the decision before stays in force.
  Decision Step(const WindowInput& window);
  /// Ends the session: finished, or failed with `message`. When the program
  /// does not, the destructor does: finished, or failed while an exception
  /// unwinds.
  void End(bool ok, const std::string& message);
  int64_t session() const;
  int windows() const;
  const Supervisor& supervisor() const;
  const std::vector<std::string>& notes() const;  // besides supervisor()'s

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct LiveSupervision {
  int64_t session = 0;
  int windows = 0;  // reports answered
  bool ok = true;   // false: the loop misbehaved (message says how)
  std::string message;
  std::vector<RegionDecision> decisions;
  std::vector<ParameterChange> changes;
  std::vector<std::string> notes;
  adaptive::ControllerParameters last_sent;  // the answer of record
};

/// Supervises the loop of `options.command` until it closes its output or
/// misbehaves, journaling into `kb`.
LiveSupervision SuperviseProcess(database::KnowledgeBase* kb,
                                 const LiveSupervisionOptions& options);

}  // namespace adaptune::engine
