#pragma once
// Disturbances of an operating region (the "type of disturbance" a frame is
// filed under, Gao et al. section 6). Two entry points, as on a real structure:
//   step, sinusoid: a force d(t) added to the actuator command, u = u_p + d;
//   noise:          zero-mean Gaussian measurement noise n_k added to the
//                   sensed output the controller sees, y_p = y + n_k.
// All start at `start` seconds into a run. The noise is a pure function of the
// seed and the sample number, so every run of a region sees the same noise.

#include <string>

#include "config/archive.h"

namespace adaptune::adaptive {

enum class DisturbanceKind { kNone, kStep, kSinusoid, kNoise };
std::string ToString(DisturbanceKind kind);
/// "none", "step", "sinusoid", "noise"; false for anything else.
bool FromString(const std::string& text, DisturbanceKind* kind);

struct DisturbanceSettings {
  double amplitude = 0.0;  // force (step, sinusoid) or noise standard deviation
  double frequency = 0.0;  // rad/s, sinusoid only
  double phase = 0.0;      // rad, sinusoid only
  double start = 0.0;      // s into the run
  int seed = 1;            // noise only
  void Serialize(config::Archive* a);
};

struct Disturbance {
  DisturbanceKind kind = DisturbanceKind::kNone;
  DisturbanceSettings settings;
  /// The force added to the actuator at time t (0 for none and noise).
  double Actuator(double t) const;
  /// The noise added to the sensed output at sample k, time t (0 unless noise).
  double Sensor(long k, double t) const;
};

/// A standard normal number that depends on (seed, k) alone (splitmix64 and
/// Box-Muller): reproducible, and needs no generator state in the simulation.
double GaussianAt(int seed, long k);

}  // namespace adaptune::adaptive
