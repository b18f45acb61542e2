// Fuzzes the reader of external-evaluator region files.
#include <cstddef>
#include <cstdint>
#include <string>

#include "engine/evaluator_region.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto region =
        adaptune::engine::ParseEvaluatorRegion(text, "fuzz.toml");
    adaptune::engine::ParseEvaluatorRegion(
        adaptune::engine::EvaluatorRegionToToml(region), "printed.toml");
  } catch (const adaptune::config::ConfigError&) {
  }
  return 0;
}
