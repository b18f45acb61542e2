// Fuzzes the strict reader of scenario files: any input is a Scenario or a
// ConfigError, never a crash; an accepted scenario prints and reads back to
// itself. (base_region names a file; the fuzzer's inputs that name one are
// refused with a ConfigError like any unreadable file.)
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "adaptive/scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace adaptune::adaptive;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto scenario = ParseScenario(text, "fuzz.toml", "/nonexistent");
    const std::string printed = ScenarioToToml(scenario);
    if (ScenarioToToml(ParseScenario(printed, "printed.toml",
                                     "/nonexistent")) != printed) {
      std::abort();  // a scenario that does not survive its own round trip
    }
  } catch (const adaptune::config::ConfigError&) {
  }
  return 0;
}
