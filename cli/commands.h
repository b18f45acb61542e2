#pragma once
// The subcommands of the adaptune program. Each registers its options on the
// CLI11 app and returns the action to run once the command line is parsed; the
// action returns the exit status (0, 1 or 2).

#include <CLI/CLI.hpp>
#include <cmath>
#include <filesystem>
#include <functional>
#include <string>

#include "database/knowledge_base.h"

namespace adaptune::cli {

/// Options every subcommand shares.
struct GlobalOptions {
  std::string db;  // --db PATH, default $ADAPTUNE_DB or adaptune.sqlite
  bool json = false;
};

/// Bad usage or input: the message names the option, file, line or key; exit
/// status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A positive, finite number. CLI11's PositiveNumber lets "nan" and "inf"
/// through and, refusing 0, prints the largest double in full; this one names
/// what it wants ("--horizon: 0 is not a positive finite number").
inline const CLI::Validator kPositiveFinite(
    [](std::string& text) -> std::string {
      double x = 0.0;
      if (!CLI::detail::lexical_cast(text, x) || !std::isfinite(x) || x <= 0.0)
        return text + " is not a positive finite number";
      return std::string();
    },
    "POSITIVE");

/// For an option that names something stored (`what`, e.g. "--region:
/// 'a'"): refused as bad usage, before anything is made, when `db` is a
/// file that is not there.
inline void RequireKnowledgeBase(const std::string& db,
                                 const std::string& what) {
  std::error_code ec;
  if (!database::IsServerAddress(db) && !std::filesystem::exists(db, ec))
    throw UsageError(what + " is not in " + db +
                     ": there is no knowledge database there");
}

using Action = std::function<int()>;

Action RegisterSimulate(CLI::App* app, GlobalOptions* global);
Action RegisterQuery(CLI::App* app, GlobalOptions* global);
Action RegisterLearn(CLI::App* app, GlobalOptions* global);
Action RegisterTestRules(CLI::App* app, GlobalOptions* global);
Action RegisterSupervise(CLI::App* app, GlobalOptions* global);
Action RegisterMnmv(CLI::App* app, GlobalOptions* global);
Action RegisterIlc(CLI::App* app, GlobalOptions* global);
Action RegisterCampaign(CLI::App* app, GlobalOptions* global);

}  // namespace adaptune::cli
