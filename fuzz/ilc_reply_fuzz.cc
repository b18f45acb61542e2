// Fuzzes the reply parser of `adaptune ilc --process`: any line is a p x q
// output history of finite numbers or a runtime_error with the reason.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "engine/ilc_process.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string line(reinterpret_cast<const char*>(data), size);
  try {
    const auto y = adaptune::engine::ParseIlcReply(line, 3, 2);
    if (y.rows() != 3 || y.cols() != 2 || !y.allFinite()) std::abort();
  } catch (const std::runtime_error&) {
  }
  return 0;
}
