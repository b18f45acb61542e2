// Fuzzes loading a user's rule file into CLIPS: it loads or raises a RuleError,
// never a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "engine/clips.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  adaptune::engine::ClipsEnvironment env;
  try {
    env.LoadString(text, "fuzz.clp");
  } catch (const adaptune::engine::RuleError&) {
  }
  return 0;
}
