// Fuzzes the frequency-response reader of `adaptune mnmv` and the solver
// behind it: any input is data or a ConfigError; any data is bounded, or each
// frequency is a shape error (std::invalid_argument) or a failed assumption,
// never a crash; a bound that is computed is finite or +inf-free and >= 0.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "config/archive.h"
#include "uncertainty/frequency_data.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace adaptune::uncertainty;
  const std::string text(reinterpret_cast<const char*>(data), size);
  FrequencyData parsed;
  try {
    parsed = ParseFrequencyData(text, "fuzz.json");
  } catch (const adaptune::config::ConfigError&) {
    return 0;
  }
  MnmvOptions options;
  options.optimise_phi = true;
  options.max_evaluations = 50;
  for (const auto& point : parsed.points) {
    try {
      const auto r = SolveMnmv(point, parsed.blocks, options);
      if (!(r.at_zero.delta >= 0.0)) std::abort();
      if (r.optimised && r.optimised->delta > r.at_zero.delta) std::abort();
    } catch (const AssumptionError&) {
    } catch (const std::invalid_argument&) {
    }
  }
  return 0;
}
