#pragma once
// A region that tunes an external process instead of the built-in antenna
// (INTERFACE.md, "A region with an external evaluator"): the parameters with
// their starting values, the command, and the PI weights.
//
//   name = "my-rig"
//   [parameters]
//   kp = {initial = 1.0, lower = 0.1, upper = 20.0}
//   ki = 0.5
//   [evaluator]
//   command = "python3 rig.py"
//   timeout_s = 30
//   [performance.weights]
//   rms = 100.0
//   me = 10.0
//   st = 0.1
//   [search]
//   strategy = "parabolic"

#include <string>
#include <utility>
#include <vector>

#include "adaptive/metrics.h"
#include "config/archive.h"

namespace adaptune::engine {

/// The command a region learned through the Python module's evaluator
/// callable is stored with: no process runs it, and `learn --resume` of such a
/// session belongs to Python (adaptune.learn(resume=N, evaluator=f)).
inline constexpr char kPythonCallableCommand[] = "python:callable";
/// The same for a C++ program's own callable (docs/library.md).
inline constexpr char kProgramCallableCommand[] = "program:callable";
/// True for either: no process runs the command.
inline bool IsCallableCommand(const std::string& command) {
  return command.rfind("python:", 0) == 0 || command.rfind("program:", 0) == 0;
}

struct EvaluatorRegion {
  std::string name;
  std::string description;
  std::string disturbance = "none";
  // In file order: the search's coordinates, with their bounds and scales.
  std::vector<config::TunedParameter> parameters;
  std::string
      command;  // run once through /bin/sh -c, in the region file's folder
  double timeout_s = 30.0;      // per experiment
  double max_reply_mib = 64.0;  // the longest answer line, MiB
  adaptive::PerformanceWeights weights;
  config::SearchSettings search;  // [search]: how `learn` searches
  // Reading a definition stored without parameters (ParseEvaluatorDefinition).
  bool definition_only = false;
  void Serialize(config::Archive* a);
  /// The parameters' starting values, in order.
  std::vector<double> Initial() const;
};

/// True when the region file has an `evaluator` table ([evaluator] or an
/// inline `evaluator = {...}`). A file that is not TOML is not one (the
/// antenna region's strict reader then reports the error).
bool IsEvaluatorRegionFile(const std::string& path);
/// Strict read; errors name file, line and key.
EvaluatorRegion LoadEvaluatorRegion(const std::string& path);
EvaluatorRegion ParseEvaluatorRegion(const std::string& toml_text,
                                     const std::string& source);
/// Without parameters (and [search]): the database's region definition
/// (starting values, bounds and search settings belong to sessions).
std::string EvaluatorRegionToToml(const EvaluatorRegion& region,
                                  bool with_parameters = true);
/// Reads a definition stored without parameters (a session's region, for
/// `learn --resume N`); the parameters are the session's.
EvaluatorRegion ParseEvaluatorDefinition(
    const std::string& toml_text,
    const std::string& source,
    std::vector<config::TunedParameter> parameters);

}  // namespace adaptune::engine
