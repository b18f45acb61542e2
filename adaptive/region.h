#pragma once
// An operating region: the plant, the controller that runs it, the reference,
// the metrics and the simulation, everything one closed-loop run needs, and
// the knowledge key the database files frames under. It reads and writes TOML
// through one visitor (Serialize), so the built-in antenna region, `adaptune
// simulate --print-region` and `--region FILE` share one definition. Region
// files of the earlier form (a top-level `plant = "antenna"` and a
// [structure] table) still load, as the modal plant they describe.

#include <limits>
#include <string>
#include <vector>

#include "adaptive/disturbance.h"
#include "adaptive/metrics.h"
#include "config/archive.h"
#include "plants/flexible_structure.h"

namespace adaptune::adaptive {

/// The tuned set of a region's controller, by name, each with its starting
/// value, hard bounds and step unit: the MRAC's S = {sigma1, sigma2, L,
/// Ltilde} (Gao et al. eqs. 3-4), or the PID's gains (kp, ki, kd; kp_1, ...
/// for several loops). The names are the controller's; `simulate --set`,
/// learning sessions and the supervisor use them.
class ControllerParameters {
 public:
  /// The MRAC's S at Gao et al.'s start: sigma1 = 0.5, sigma2 = 6, L = Ltilde =
  /// 50, each bounded below by 0 (a negative leak or adaptation rate turns the
  /// laws' damping into growth; Gao et al.'s search stops a parameter at
  /// zero).
  ControllerParameters();
  static ControllerParameters Mrac();
  /// kp = 1, ki = kd = 0 per loop, unbounded (a loop on a process of negative
  /// gain needs negative gains).
  static ControllerParameters Pid(int loops);
  /// The MRAC's names in order: sigma1, sigma2, L, Ltilde.
  static const std::vector<std::string>& MracNames();

  const std::vector<std::string>& names() const { return names_; }
  const std::vector<config::TunedParameter>& all() const { return p_; }
  bool Has(const std::string& name) const;
  /// Access by name; throws std::invalid_argument listing the names.
  double Get(const std::string& name) const;
  void Set(const std::string& name, double value);
  const config::ParameterLimits& Limits(const std::string& name) const;
  config::ParameterLimits& Limits(const std::string& name);
  /// [parameters]: every name of the set (absent keys keep their values; an
  /// unknown one is an error listing the names).
  void Serialize(config::Archive* a);

 private:
  explicit ControllerParameters(std::vector<config::TunedParameter> p);
  int Index(const std::string& name) const;  // -1 when absent
  std::vector<config::TunedParameter> p_;
  std::vector<std::string> names_;
};

/// The plant, continuous and linear, `[plant] kind =`:
/// - "modal": the antenna's structure (modes of frequency, damping, colocated
///   gain and initial state; the rate blend of the sensor), one input, one
///   output (plants/flexible_structure.h);
/// - "state-space": xdot = A x + B u, y = C x + D u (A, B, C, D as arrays of
///   rows, D zero and x0 zero unless given), m inputs and q outputs;
/// - "transfer-function": SISO `num`, `den` (descending powers of s, proper)
///   and `delay` (s); or a matrix of `[[plant.entries]]` with row and col
///   (1-based), num, den, delay; absent entries are zero.
/// A delay must be a whole number of controller samples; the input before t =
/// 0 is 0. A direct term D u without dead time reaches the sampled output one
/// sample late (the sample y_k is taken before u_k is applied), so that no
/// controller forms an algebraic loop with it; with a dead time of d >= 1
/// samples it arrives d samples late, as the rest of its entry.
struct PlantSettings {
  struct Entry {
    int row = 1, col = 1;
    std::vector<double> num, den;
    double delay = 0.0;  // s
  };
  std::string kind = "modal";
  plants::FlexibleStructureModel modal;
  std::vector<std::vector<double>> A, B, C, D;
  std::vector<double> x0;
  std::vector<double> num, den;
  double delay = 0.0;
  std::vector<Entry> entries;
  int inputs() const;
  int outputs() const;
  /// States of the plant's model (delays not counted).
  int states() const;
  /// The transfer-function matrix (SISO: one entry), delays in seconds.
  std::vector<Entry> TransferEntries() const;
  /// The plant's LTI model without its dead times: A, B, C, D as given for
  /// a state-space plant, the realisation of a transfer function
  /// (plants/linear_plants.h), the modal structure's own model.
  plants::LinearModel Model() const;
  void Serialize(config::Archive* a);
};

/// The digital controller, `[controller] kind =`, sampled at sample_period h,
/// its output held (zero-order hold), the output sample y_k = y(k h) used in
/// the same sample's u_k:
/// - "mrac": Gao et al. eqs. 1-4 for a square plant (adaptive/mrac.h);
/// - "pid": one loop per output (adaptive/pid.h).
struct ControllerSettings {
  std::string kind = "mrac";
  double sample_period = 0.01;  // s; the digital controller's period h
  // mrac: diagonals of T (eq. 3) and Tbar (eq. 4), one weight per entry of
  // r~ = [e_y; x_m; u_m] (4 per output).
  std::vector<double> T;
  std::vector<double> Tbar;
  // pid
  double derivative_filter = 0.0;  // Tf, s
  double u_min = -std::numeric_limits<double>::infinity();
  double u_max = std::numeric_limits<double>::infinity();
  std::vector<double> pairing;     // 1-based: loop i drives input pairing[i]
  std::vector<std::string> tuned;  // the gains a session tunes; empty: all
  void Serialize(config::Archive* a);
};

/// The reference model, one second-order system per output (a number applies
/// to every output, an array gives one per output), and the command u_m: a
/// constant (per output), or a schedule of steps.
struct ReferenceSettings {
  struct Step {
    double t = 0.0;             // s
    std::vector<double> value;  // u_m from t on (one number: every output)
  };
  std::vector<double> omega = {2.0};    // rad/s; settles (2 %) in 2.9 s alone
  std::vector<double> zeta = {1.0};     // Gao et al. section 5: highly damped
  std::vector<double> y0 = {0.1};       // initial output
  std::vector<double> ydot0 = {0.0};    // initial rate
  std::vector<double> command = {0.0};  // u_m (0: regulation)
  std::vector<Step> schedule;  // steps of u_m; when given, `command` is unused
  double alternate = 0.0;      // s; > 0: u_m alternates +command, -command, ...
                               // every `alternate` seconds (slews)
  /// u_m of output i at time t.
  double CommandAt(double t, int i = 0) const;
  /// The value of a per-output setting for output i.
  static double Of(const std::vector<double>& v, int i) {
    return v.size() == 1 ? v[0] : v[static_cast<size_t>(i)];
  }
  void Serialize(config::Archive* a);
};

struct PerformanceSettings {
  PerformanceWeights weights;
  SettlingRule
      settling;  // band and hold of the settling time (adaptive/metrics.h)
  double measure_from = 0.0;  // s; the metrics cover [measure_from, horizon]
  void Serialize(config::Archive* a);
};

struct SimulationSettings {
  double horizon = 24.5;  // s (Gao et al. Table 1: the open loop's ST is the
                          // horizon, 24.5 s)
  std::string method = "auto";     // auto | exact | cvode
  std::string integrator = "bdf";  // CVODE's method: bdf | adams
  double rtol = 1e-8;
  double atol = 1e-10;
  double divergence_limit = 1e6;  // a state above this ends the run as diverged
  void Serialize(config::Archive* a);
};

struct Region {
  std::string name = "antenna-initial-deflection";
  std::string description;
  std::string disturbance =
      "none";  // the disturbance type: none | step | sinusoid | noise
  DisturbanceSettings
      disturbance_model;  // its size and timing ([disturbance_model],
                          // absent when the type is none)
  PlantSettings plant;
  ControllerSettings controller;
  // The tuned set, the starting point of a learning session.
  ControllerParameters parameters;
  ReferenceSettings reference;
  PerformanceSettings performance;
  SimulationSettings simulation;
  config::SearchSettings
      search;  // how `learn` searches (a session's setting, not the region's)
  int outputs() const { return plant.outputs(); }
  /// The parameters a learning session tunes (the PID's `tuned`; all else).
  std::vector<std::string> TunedNames() const;
  void Serialize(config::Archive* a);
};

/// Limits of one run, so that a mistyped number is an error naming its key
/// rather than hours or gigabytes: samples per run (horizon / sample_period),
/// structural modes, and the work of the exact path (samples x states^2).
inline constexpr double kMaxSamplesPerRun = 1e7;
inline constexpr int kMaxModes = 1000;
inline constexpr double kMaxRunWork = 2e10;

/// Gao et al.'s experiment ("initial deflection regulation") on the built-in
/// antenna.
Region DefaultAntennaRegion();
/// Strict read: unknown keys, wrong types and values out of range throw
/// config::ConfigError naming the file, line and key.
Region LoadRegionFile(const std::string& path);
Region ParseRegion(const std::string& toml_text, const std::string& source);
/// Without parameters (and [search]) the text is the operating condition alone
/// (the database's region definition: the starting S, its bounds and the
/// search settings are properties of a session, not of the region).
std::string RegionToToml(const Region& region, bool with_parameters = true);
/// Throws config::ConfigError naming the first key out of range.
void ValidateRegion(const Region& region);
/// The region's disturbance as a signal source.
Disturbance DisturbanceOf(const Region& region);

}  // namespace adaptune::adaptive
