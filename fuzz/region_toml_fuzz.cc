// Fuzzes the strict reader of antenna region files: any input is a Region or a
// ConfigError, never a crash; an accepted region prints and reads back to
// itself.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "adaptive/region.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto region = adaptune::adaptive::ParseRegion(text, "fuzz.toml");
    const std::string printed = adaptune::adaptive::RegionToToml(region);
    if (adaptune::adaptive::RegionToToml(adaptune::adaptive::ParseRegion(
            printed, "printed.toml")) != printed) {
      std::abort();  // a region that does not survive its own round trip
    }
  } catch (const adaptune::config::ConfigError&) {
  }
  return 0;
}
