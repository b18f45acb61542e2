#pragma once
// The window stream the supervisor's tests and its cycle benchmark
// (bench/supervisor_bench.cc) feed it: 6 s windows, every other one
// intolerable in RMS, so the generated rules, the vetoes, the choice and the
// undo all get their turn.

#include "adaptive/scenario.h"

namespace adaptune::testing {

/// Window k (from 0): RMS 0.002 when k is even, else 0.0004; ME 0.0015; ST
/// 2.9; PI under the default weights (100, 10, 0.1).
inline adaptive::WindowReport AlternatingWindow(int k) {
  adaptive::WindowReport w;
  w.index = k;
  w.t1 = 6.0 * (k + 1);
  w.metrics = adaptive::Metrics{};
  w.metrics->rms = k % 2 == 0 ? 0.002 : 0.0004;
  w.metrics->me = 0.0015;
  w.metrics->st = 2.9;
  w.metrics->pi = 100 * w.metrics->rms + 10 * w.metrics->me + 0.29;
  return w;
}

}  // namespace adaptune::testing
