#pragma once
// A scenario: a long run of the antenna's adaptive control (minutes of
// simulated time) through a sequence of operating regions (Gao et al. section
// 6, "severe environmental changes").
//
// The task: the antenna slews. Every `interval` seconds the command u_m steps,
// alternately to `amplitude` and back to 0, and the reference model carries the
// output along. One interval is one episode and one supervisor window: its RMS,
// ME, ST and PI are measured exactly as an offline experiment's are
// (adaptive/metrics.h), so a frame's numbers and a window's compare like with
// like.
//
// Segments change the operating region at window boundaries: the reference
// model (omega, zeta), a disturbance (a step or a sinusoid at the actuator,
// noise on the sensor), the structure (modal frequencies and dampings
// scaled) or any coefficient of the plant (its own [segments.plant] table).
// Each segment names its region. The region's offline experiment
// (ScenarioRegion) is one episode from rest: a slew of `amplitude` over
// `interval` seconds in that segment's conditions, which is what
// `adaptune learn --scenario` learns. The format is in docs/supervisor.md.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "adaptive/closed_loop.h"
#include "adaptive/region.h"

namespace adaptune::adaptive {

struct ModeChange {
  int mode = 1;                  // 1-based
  double frequency_scale = 1.0;  // omega_i -> scale * omega_i
  double damping_scale = 1.0;    // zeta_i -> scale * zeta_i
};

struct Segment {
  double start = 0.0;  // s, a multiple of the interval
  std::string region;  // the operating region's name (the database key)
  std::string description;
  bool announced = true;  // the supervisor is told the region at the start
  bool learned = true;    // `learn --scenario` learns its region
  // The reference model's rad/s and damping: one for every output or one
  // per output; empty (0 in a file) keeps the base region's.
  std::vector<double> reference_omega, reference_zeta;
  std::string disturbance = "none";
  DisturbanceSettings disturbance_model;  // its start is s into the segment
  std::vector<ModeChange> modes;
  /// The segment's own plant: `[segments.plant]`, any key of a region's
  /// [plant] table over the base region's plant (absent: the base's). Its
  /// structure must stay the base's (ScenarioRun carries the state over).
  std::optional<PlantSettings> plant;
  /// What `[segments.plant]` is read over (set by Scenario::Serialize, not
  /// serialized).
  const PlantSettings* base_plant = nullptr;
  void Serialize(config::Archive* a);
};

struct Scenario {
  std::string name = "antenna-mission";
  std::string description;
  std::string base_region;  // region file the segments modify; "" = built-in
  double duration = 288.0;  // s
  double interval = 6.0;    // s between slews: one episode, one window
  double amplitude = 0.1;   // the slew's command
  ControllerParameters parameters;  // the starting S (the fixed run keeps it)
  /// Offline learning keeps each parameter within [S / envelope, S x envelope]
  /// of the starting S: a frame's S_opt must stay safe for the long run.
  double envelope = 4.0;
  std::vector<Segment> segments;
  Region base;            // the base region, loaded (not serialized)
  std::string directory;  // where base_region is relative to (not serialized)
  void Serialize(config::Archive* a);
  int num_windows() const;
  /// The segment in effect during window `w`.
  int SegmentOfWindow(int w) const;
  double SegmentEnd(int s) const;
};

/// The built-in scenario (docs/supervisor.md describes it).
Scenario BuiltinScenario();
/// Strict read: unknown keys, bad values, segments that do not start at 0, are
/// not increasing or not on window boundaries, and two segments that give one
/// region name different conditions throw config::ConfigError naming the file
/// and key. `base_region` is relative to the scenario file.
Scenario LoadScenarioFile(const std::string& path);
Scenario ParseScenario(const std::string& toml_text,
                       const std::string& source,
                       const std::string& directory = ".");
std::string ScenarioToToml(const Scenario& scenario);

/// The operating region of segment `s`, as an offline experiment: one episode
/// (a slew of `amplitude` from rest over `interval` seconds) in the segment's
/// conditions, starting from the scenario's S.
Region ScenarioRegion(const Scenario& scenario, int s);

/// What a supervisor can observe of a window besides its metrics: the reference
/// model it commands, and the control effort u_p over the window's second half
/// (after the slew's transient). A disturbance the loop rejects hides in the
/// effort, not in the error: the controller cancels it.
struct Signature {
  double reference_omega = 0.0, reference_zeta = 0.0;
  double effort_rms = 0.0;         // RMS of u_p - its mean
  double effort_frequency = 0.0;   // rad/s of the largest line of its spectrum
  double effort_line_share = 0.0;  // share of the residual power in that line
};
/// The signature of effort samples u at times t (equally spaced).
Signature EffortSignature(const std::vector<double>& t,
                          const std::vector<double>& u);

struct WindowReport {
  int index = 0;
  double t0 = 0.0, t1 = 0.0;
  int segment = 0;
  ControllerParameters params;     // in effect during the window
  std::optional<Metrics> metrics;  // absent when the run diverged in it
  Signature observed;
  std::string message;  // why the run stopped, when it did
};

/// Steps a scenario one window at a time; parameters may change between
/// windows (the supervisor) or not (the fixed run).
class ScenarioRun {
 public:
  ScenarioRun(const Scenario& scenario,
              const ControllerParameters& start,
              bool record_trace = false);
  ScenarioRun(const ScenarioRun&) = delete;
  ScenarioRun& operator=(const ScenarioRun&) = delete;
  ~ScenarioRun();

  bool done() const;
  int next_window() const { return next_; }
  /// Simulates the next window. After a divergence the run is done.
  WindowReport NextWindow();
  /// Takes effect from the next window on.
  void SetParameter(const std::string& name, double value);
  const ControllerParameters& parameters() const { return params_; }
  const std::vector<TraceSample>& trace() const { return trace_; }

 private:
  void EnterSegment(int s);
  const Scenario& scenario_;
  std::vector<Region> regions_;  // each segment's region (ScenarioRegion)
  ControllerParameters params_;
  bool record_;
  // The long run's loop per segment: one for every run of segments with the
  // same plant; a segment with another plant takes the context over.
  std::vector<std::shared_ptr<const ClosedLoop>> loops_;
  const ClosedLoop* loop_ = nullptr;  // the current segment's
  plants::Context context_;
  int next_ = 0;
  int segment_ = -1;
  bool stopped_ = false;
  std::vector<TraceSample> trace_;
};

/// Mean of the window PIs of windows [first, last) (null when one diverged).
std::optional<double> MeanPi(const std::vector<WindowReport>& windows,
                             int first,
                             int last);

}  // namespace adaptune::adaptive
