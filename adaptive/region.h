#pragma once
// An operating region of the antenna experiment: everything one closed-loop run
// needs, and the knowledge key the database will file frames under. It reads
// and writes TOML through one visitor (Serialize), so the built-in default,
// `adaptune simulate --print-region` and `--region FILE` share one definition.

#include <array>
#include <string>
#include <vector>

#include "adaptive/disturbance.h"
#include "adaptive/metrics.h"
#include "config/archive.h"
#include "plants/flexible_structure.h"

namespace adaptune::adaptive {

/// The set S of Gao et al.: the four tunable parameters of the adaptive laws
/// (eqs. 3-4).
struct ControllerParameters {
  double sigma1 = 0.5;   // leak of the integral gain K_I, 1/s
  double sigma2 = 6.0;   // leak of the proportional gain K_P, 1/s
  double L = 50.0;       // adaptation rate of K_I
  double Ltilde = 50.0;  // adaptation rate of K_P
  /// Hard bounds and step units of sigma1, sigma2, L, Ltilde (in Names()
  /// order). Every one is nonnegative by default: a negative leak or
  /// adaptation rate turns the laws' damping into growth, and Gao et al.'s
  /// search stops a parameter at zero rather than pushing it through.
  std::array<config::ParameterLimits, 4> limits = {
      NonNegative(), NonNegative(), NonNegative(), NonNegative()};
  void Serialize(config::Archive* a);
  const config::ParameterLimits& Limits(const std::string& name) const;
  config::ParameterLimits& Limits(const std::string& name);
  static config::ParameterLimits NonNegative() {
    config::ParameterLimits l;
    l.lower = 0.0;
    return l;
  }
  /// The names the CLI accepts, in order: sigma1, sigma2, L, Ltilde.
  static const std::vector<std::string>& Names();
  /// Access by name; throws std::invalid_argument listing the names.
  double Get(const std::string& name) const;
  void Set(const std::string& name, double value);
};

struct ControllerSettings {
  double sample_period = 0.01;  // s; the digital controller's period h
  std::vector<double>
      T;  // diagonal of T (eq. 3), one weight per entry of r~ = [e_y, x_m, u_m]
  std::vector<double> Tbar;  // diagonal of Tbar (eq. 4)
  void Serialize(config::Archive* a);
};

struct ReferenceSettings {
  double omega = 2.0;      // rad/s; settles (2 %) in 2.9 s on its own
  double zeta = 1.0;       // Gao et al. section 5: highly damped
  double y0 = 0.1;         // initial output
  double ydot0 = 0.0;      // initial rate
  double command = 0.0;    // u_m (0: regulation of the initial deflection)
  double alternate = 0.0;  // s; > 0: u_m alternates +command, -command, ...
                           // every `alternate` seconds (slews)
  /// u_m at time t.
  double CommandAt(double t) const;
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
  std::string plant = "antenna";  // the plant variant; "antenna" is the
                                  // built-in flexible structure
  std::string disturbance =
      "none";  // the disturbance type: none | step | sinusoid | noise
  DisturbanceSettings
      disturbance_model;  // its size and timing ([disturbance_model],
                          // absent when the type is none)
  ControllerParameters
      parameters;  // S, the starting point of a learning session
  ControllerSettings controller;
  ReferenceSettings reference;
  plants::FlexibleStructureModel structure;
  PerformanceSettings performance;
  SimulationSettings simulation;
  config::SearchSettings
      search;  // how `learn` searches (a session's setting, not the region's)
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
