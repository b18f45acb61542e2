#include "adaptive/disturbance.h"

#include <cmath>
#include <cstdint>
#include <numbers>

namespace adaptune::adaptive {

std::string ToString(DisturbanceKind kind) {
  switch (kind) {
    case DisturbanceKind::kNone:
      return "none";
    case DisturbanceKind::kStep:
      return "step";
    case DisturbanceKind::kSinusoid:
      return "sinusoid";
    case DisturbanceKind::kNoise:
      return "noise";
  }
  return "none";
}

bool FromString(const std::string& text, DisturbanceKind* kind) {
  for (auto k : {DisturbanceKind::kNone, DisturbanceKind::kStep,
                 DisturbanceKind::kSinusoid, DisturbanceKind::kNoise}) {
    if (ToString(k) == text) {
      *kind = k;
      return true;
    }
  }
  return false;
}

void DisturbanceSettings::Serialize(config::Archive* a) {
  a->Visit("amplitude", &amplitude,
           "force of a step or sinusoid at the actuator; standard deviation "
           "of sensor noise");
  a->Visit("frequency", &frequency, "rad/s (sinusoid)");
  a->Visit("phase", &phase, "rad (sinusoid)");
  a->Visit("start", &start, "s into the run when it appears");
  a->Visit("seed", &seed, "noise seed (noise)");
  if (!std::isfinite(amplitude)) a->Fail("amplitude", "must be finite");
  if (!(frequency >= 0.0) || !std::isfinite(frequency))
    a->Fail("frequency", "must be >= 0 rad/s");
  if (!std::isfinite(phase)) a->Fail("phase", "must be finite");
  if (!(start >= 0.0) || !std::isfinite(start))
    a->Fail("start", "must be >= 0 s");
}

double Disturbance::Actuator(double t) const {
  if (t < settings.start) return 0.0;
  switch (kind) {
    case DisturbanceKind::kStep:
      return settings.amplitude;
    case DisturbanceKind::kSinusoid:
      return settings.amplitude *
             std::sin(settings.frequency * (t - settings.start) +
                      settings.phase);
    default:
      return 0.0;
  }
}

double Disturbance::Sensor(long k, double t) const {
  if (kind != DisturbanceKind::kNoise || t < settings.start) return 0.0;
  return settings.amplitude * GaussianAt(settings.seed, k);
}

namespace {
uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
// A uniform number in (0, 1) from 53 random bits.
double Uniform(uint64_t bits) {
  return (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53;
}
}  // namespace

double GaussianAt(int seed, long k) {
  const uint64_t base =
      SplitMix64(static_cast<uint64_t>(seed) * 0x100000001ULL +
                 static_cast<uint64_t>(k) * 2ULL);
  const double u1 = Uniform(base), u2 = Uniform(SplitMix64(base));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace adaptune::adaptive
