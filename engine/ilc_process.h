#pragma once
// Learning control of an external process (a rig or a foreign simulator) with
// the JSON-lines protocol of INTERFACE.md: each repetition is one request
// {"u": [[u(0) ... m values], ..., [u(p-1) ...]]} and one reply
// {"y": [[y(1) ... q values], ..., [y(p) ...]]}. The learner never needs the
// plant's equations.

#include <string>

#include "engine/process_evaluator.h"
#include "ilc/ilc.h"

namespace adaptune::engine {

/// A Repetition that asks `process`. A fault (exit, half a line, not JSON, a
/// non-finite or missing value, the wrong number of rows or values, a timeout,
/// an {"error"} reply) throws std::runtime_error with the reason: the learner
/// ends cleanly with the last good input.
ilc::Repetition ProcessRepetition(LineProcess* process, int steps, int outputs);

/// Parses one reply; throws std::runtime_error naming what is wrong.
Eigen::MatrixXd ParseIlcReply(const std::string& line, int steps, int outputs);

}  // namespace adaptune::engine
