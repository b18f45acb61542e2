#pragma once
// The online supervisor of Gao et al. section 6, built: while the adaptive
// controller runs, it keeps track of the operating region, sends the region's
// S_opt to the controller, loads the tuning rules generated from the region's
// frame, and at the end of every window asserts the window's RMS, ME, ST and
// PI as facts and lets CLIPS decide (kb/supervisor.clp beside the generated
// rules) which parameter to change. Every rule firing is recorded with the
// facts that matched it and the changes it made.
//
// Region identification:
// - an announced region is taken as told; when it has no frame the frame of
//   the nearest known region by DefinitionDistance is used, and a note says so.
//   Only regions of the same task (SameTask) are candidates; when none is,
//   the frame in use (or the starting S) is kept, and a note says so;
// - where no announcement is in force, at every window end, the observed
//   signature (the reference model
//   the controller uses, the control effort's residual level and main line) is
//   is compared with each known region's expected signature (its own
//   experiment, simulated at its S_opt) by SignatureDistance; the supervisor
//   switches to the nearest region when it is nearer than the current one by a
//   margin. The candidates are the regions of the task last announced (all
//   known regions while none has been).
// - Ties: of regions at the same distance (within 1e-9 relative), the one in
//   use wins, then the one stored first (the lowest region id).

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "adaptive/scenario.h"
#include "database/knowledge_base.h"
#include "engine/rule_generation.h"

namespace adaptune::engine {

/// A region with a current frame that can steer the supervisor.
struct KnownRegion {
  adaptive::Region region;  // parsed from the stored definition
  database::FrameRecord frame;
  adaptive::ControllerParameters optimum;  // the frame's S_opt
  adaptive::Signature expected;  // its experiment's signature at S_opt
};

/// The current Hooke-Jeeves frames of the database's antenna regions. Regions
/// whose definition does not parse are skipped with a note.
std::vector<KnownRegion> LoadKnownRegions(const database::KnowledgeBase& kb,
                                          std::vector<std::string>* notes);

/// The signature of `region`'s experiment run with S (the second half of the
/// measured part of the run).
adaptive::Signature ExpectedSignature(const adaptive::Region& region,
                                      const adaptive::ControllerParameters& S);

/// Distance of two operating conditions, with L(x, y) = |ln(x / y)|:
///   L(reference omega) + L(reference zeta)
///   + sum over modes of L(omega_i) + 0.5 L(zeta_i)   (10 if the counts differ)
///     for modal plants; for other linear plants of one kind and size, over
///     the poles p_i of their models (by |p|, then Im p) 0.5 L(|p_i|) + 0.25
///     |change of -Re p_i / |p_i||, plus L(high-frequency gain: the norm of
///     the first non-zero of D, C B, C A B, ...) or 1 when that is another
///     one (10 if the pole counts differ; dead times are not compared);
///     10 for plants of other kinds or output counts
///   + 2 when the disturbance types differ, otherwise L(amplitude)
///     (+ L(frequency) for sinusoids).
double DefinitionDistance(const adaptive::Region& a, const adaptive::Region& b);
/// True when `a` and `b` pose the same task, so that a frame learned on one
/// may stand in for the other: the same controller and tuned parameters, the
/// same plant kind and size, the same command (constant, schedule or
/// alternation), the same initial state of the plant and of the reference
/// model, the same horizon and measured part. What may differ is the operating
/// condition DefinitionDistance measures (the plant's and the reference
/// model's dynamics, the disturbance). Otherwise `why` names the first key
/// that differs and both values: "reference.command 0, not 0.1" (b's, then
/// a's).
bool SameTask(const adaptive::Region& a,
              const adaptive::Region& b,
              std::string* why = nullptr);
/// Distance of an observed window from a region's expected signature:
///   L(reference omega) + L(reference zeta) + L(effort RMS)
///   + min(line shares) x L(effort line frequency).
double SignatureDistance(const adaptive::Signature& observed,
                         const adaptive::Signature& expected);

struct ParameterChange {
  std::string parameter;
  double old_value = 0.0, new_value = 0.0;
  std::string reason;
};

/// One rule firing.
struct TraceEntry {
  int window = 0;  // -1: before the first window
  double t = 0.0;  // s, when it fired (the window's end)
  std::string rule;
  std::vector<std::string> facts;  // the facts that matched, as CLIPS prints
                                   // (Supervisor::trace renders them)
  std::vector<ParameterChange> changes;
};

/// A region the supervisor switched to.
struct RegionDecision {
  int window = 0;
  double t = 0.0;
  std::string region;  // the frame's region
  int64_t frame = 0;
  std::string how;  // announced | identified | nearest | kept
  double distance = 0.0;
  std::string note;
};

struct SupervisorOptions {
  std::string rules_file;  // "" = kb/supervisor.clp
  RuleGenerationOptions generation;
  double switch_margin = 0.3;  // identification hysteresis
  double range = 4.0;          // S within [S_opt / range, S_opt x range]
  double envelope = 1e300;     // and within [S / envelope, S x envelope] of
                               // the starting S
  int max_firings_per_cycle = 10000;
  bool tuning_rules = true;  // false: frames' S_opt only, no generated rules
  // Keep the facts each firing matched, for trace() to render (false: every
  // firing and change is kept, TraceEntry::facts left empty, nothing copied).
  bool explain_facts = true;
};

class Supervisor {
 public:
  Supervisor(std::vector<KnownRegion> known,
             const adaptive::ControllerParameters& start,
             const adaptive::PerformanceWeights& weights,
             const SupervisorOptions& options = {});
  ~Supervisor();
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  /// Before the first window: the region announced at t = 0 (or none).
  std::vector<ParameterChange> Start(const adaptive::Region* announced);
  /// At the end of a window: its report, and the region announced for the
  /// next window (null when no announcement is in force: the supervisor then
  /// identifies the region from the window). Returns the changes to apply now.
  std::vector<ParameterChange> Cycle(const adaptive::WindowReport& window,
                                     const adaptive::Region* announced);

  /// Every firing with the text of the facts that matched it. The facts are
  /// copied as they match (nothing printed) and their text is rendered here,
  /// on the first call after the cycles that fired them: printing them costs
  /// more than the cycle itself.
  const std::vector<TraceEntry>& trace() const;
  /// The same without rendering: the facts of firings not yet rendered are
  /// left empty.
  const std::vector<TraceEntry>& firings() const;
  /// Drops the firings recorded so far (and the copies of their facts):
  /// firings() and trace() start empty again. For a supervisor that runs as
  /// long as its loop does and has journaled each window's firings, so that
  /// its memory does not grow with the windows. Decisions are unaffected.
  void ForgetFirings();
  const std::vector<RegionDecision>& decisions() const;
  const std::vector<std::string>& notes() const;
  /// The region of the frame in use ("" before any).
  std::string active_region() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The rules file the supervisor loads by default.
std::string DefaultSupervisorRulesFile();
/// The vetoes the supervisor loads beside a frame's rule text that is not
/// the one adaptune generates from the frame (kb/supervisor_vetoes.clp).
std::string SupervisorVetoesFile();

struct SupervisedScenario {
  std::vector<adaptive::WindowReport> supervised, fixed;
  std::vector<TraceEntry> trace;
  std::vector<RegionDecision> decisions;
  std::vector<std::string> notes;
  std::vector<adaptive::TraceSample> supervised_samples, fixed_samples;
  double supervisor_seconds = 0.0;  // inside Start/Cycle
  double simulation_seconds = 0.0;  // both runs
};

/// Runs `scenario` twice: with the supervisor steering S, and with S fixed at
/// the scenario's starting values.
SupervisedScenario RunSupervisedScenario(const adaptive::Scenario& scenario,
                                         std::vector<KnownRegion> known,
                                         const SupervisorOptions& options,
                                         bool record_samples = false);

}  // namespace adaptune::engine
