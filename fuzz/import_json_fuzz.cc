// Fuzzes knowledge import: any document is imported whole or rejected whole (an
// in-memory database).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "database/knowledge_base.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto kb = adaptune::database::KnowledgeBase::Open(":memory:");
  try {
    kb.ImportJson(text, "fuzz.json");
  } catch (const adaptune::database::DatabaseError& e) {
    if (!kb.ListRegions().empty() || !kb.ListFrames().empty())
      std::abort();  // half an import landed
  }
  return 0;
}
