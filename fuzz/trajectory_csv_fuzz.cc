// Fuzzes the desired-trajectory CSV reader of `adaptune ilc --trajectory`: any
// input is a trajectory (h > 0, finite outputs) or an invalid_argument naming
// the line.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "ilc/ilc.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto tr = adaptune::ilc::ParseTrajectoryCsv(text, "fuzz.csv");
    if (!(tr.h > 0.0) || tr.y.rows() < 1 || tr.y.cols() < 1 ||
        !tr.y.allFinite())
      std::abort();
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
