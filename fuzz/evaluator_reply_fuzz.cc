// Fuzzes the parser of an external evaluator's reply line: an outcome, never a
// crash; an ok outcome has finite metrics.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "engine/process_evaluator.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string line(reinterpret_cast<const char*>(data), size);
  bool fault = false;
  const auto o = adaptune::engine::ParseEvaluatorReply(
      line, adaptune::adaptive::PerformanceWeights{}, &fault);
  if (o.ok && (fault || !std::isfinite(o.pi))) std::abort();
  return 0;
}
