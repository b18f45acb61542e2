// Fuzzes the time-history CSV reader of `adaptune mnmv --data`: any input is a
// record or a ConfigError; an accepted record prints and reads back to the
// same text.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "uncertainty/time_history.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace adaptune::uncertainty;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto h = ParseTimeHistoryCsv(text, "fuzz.csv", 2, 2);
    const std::string printed = TimeHistoryToCsv(h);
    if (TimeHistoryToCsv(ParseTimeHistoryCsv(printed, "printed.csv", 2, 2)) !=
        printed) {
      std::abort();
    }
  } catch (const adaptune::config::ConfigError&) {
  }
  return 0;
}
