// adaptune: learns how to tune an adaptive controller, remembers it per
// operating region, uses it online.

#include <signal.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>

#include "cli/commands.h"
#include "config/archive.h"
#include "database/knowledge_base.h"
#include "engine/clips.h"
#include "engine/hooke_jeeves.h"
#include "engine/interrupt.h"

namespace {

// Standard output is flushed before the exit status is settled: a write that
// fails (a full disk, /dev/full) is exit 1 with the reason; a reader that went
// away (`| head -1`) ends the program quietly, as it would other tools (141,
// 128 + SIGPIPE).
int FinishStandardOutput(int status) {
  errno = 0;
  const bool failed = std::fflush(stdout) != 0 || std::ferror(stdout) != 0;
  const int error = errno;
  if (!failed) return status;
  if (error == EPIPE) return 128 + SIGPIPE;
  std::cerr << "adaptune: cannot write standard output: "
            << (error != 0 ? std::strerror(error) : "write error") << "\n";
  return 1;
}

int Run(int argc, char** argv) {
  using namespace adaptune::cli;
  CLI::App app{
      "adaptune: an expert system that learns to tune a model-reference "
      "adaptive controller"};
  app.require_subcommand(1);
  // Every option's default is printed by --help from the variable it sets, so
  // the help cannot drift from the code.
  app.option_defaults()->always_capture_default();
  GlobalOptions global;
  const char* env_db = std::getenv("ADAPTUNE_DB");
  global.db = env_db != nullptr && *env_db != '\0' ? env_db : "adaptune.sqlite";
  app.add_option(
      "--db", global.db,
      "knowledge base: an SQLite file, or postgresql://USER@HOST:PORT/DB; "
      "default $ADAPTUNE_DB or "
      "adaptune.sqlite");
  app.add_flag(
      "--version",
      [](int64_t) {
        std::cout << "adaptune 0.1.0\nrules: "
                  << adaptune::engine::RulesDirectory() << "\n";
        std::exit(0);
      },
      "print the version");

  Action action;
  CLI::App* simulate = app.add_subcommand(
      "simulate", "run one closed-loop (or open-loop) experiment");
  simulate->fallthrough();  // global options (--db) may follow the subcommand
  Action simulate_action = RegisterSimulate(simulate, &global);
  simulate->callback([&] { action = simulate_action; });

  CLI::App* learn = app.add_subcommand("learn",
                                       "offline learning session: tune S by "
                                       "the Hooke-Jeeves rules, store a frame");
  learn->fallthrough();
  Action learn_action = RegisterLearn(learn, &global);
  learn->callback([&] { action = learn_action; });

  CLI::App* supervise = app.add_subcommand(
      "supervise",
      "run a scenario with the online supervisor and with S fixed, and "
      "compare");
  supervise->fallthrough();
  Action supervise_action = RegisterSupervise(supervise, &global);
  supervise->callback([&] { action = supervise_action; });

  CLI::App* mnmv = app.add_subcommand(
      "mnmv",
      "uncertainty learner: minimum norm model-validating uncertainty "
      "(Lim) per frequency");
  mnmv->fallthrough();
  Action mnmv_action = RegisterMnmv(mnmv, &global);
  mnmv->callback([&] { action = mnmv_action; });

  CLI::App* ilc = app.add_subcommand(
      "ilc",
      "iterative learning control of a repeated task (generalized secant "
      "method)");
  ilc->fallthrough();
  Action ilc_action = RegisterIlc(ilc, &global);
  ilc->callback([&] { action = ilc_action; });

  CLI::App* campaign = app.add_subcommand(
      "campaign",
      "learn many operating regions, variations of one base region "
      "(list, grid, Monte Carlo)");
  campaign->fallthrough();
  Action campaign_action = RegisterCampaign(campaign, &global);
  campaign->callback([&] { action = campaign_action; });

  CLI::App* test_rules =
      app.add_subcommand("test-rules",
                         "run rule unit tests: scripted experiment results in, "
                         "expected requests out");
  Action test_rules_action = RegisterTestRules(test_rules, &global);
  test_rules->callback([&] { action = test_rules_action; });

  CLI::App* query = app.add_subcommand(
      "query",
      "read the knowledge database (regions, frames, sessions, trials)");
  query->fallthrough();
  Action query_action = RegisterQuery(query, &global);
  query->final_callback([&] { action = query_action; });

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "adaptune: " << e.what() << "\n";
    return 2;
  }
  try {
    return FinishStandardOutput(action ? action() : 2);
  } catch (const adaptune::engine::Interrupted& e) {
    std::cout.flush();
    if (e.session_id() != 0) {
      const bool default_db = global.db == "adaptune.sqlite";
      std::cerr << "\nadaptune: " << e.what() << "; continue with: adaptune "
                << (default_db ? std::string() : "--db " + global.db + " ")
                << "learn --resume " << e.session_id() << "\n";
    } else {
      std::cerr << "\nadaptune: " << e.what() << "\n";
    }
    return e.exit_status();
  } catch (const adaptune::database::DatabaseError& e) {
    std::cerr << "adaptune: " << e.what() << "\n";
    return e.kind() == adaptune::database::ErrorKind::kBadInput ? 2 : 1;
  } catch (const adaptune::engine::RuleError& e) {
    std::cerr << "adaptune: rules: " << e.what() << "\n";
    return 2;
  } catch (const UsageError& e) {
    std::cerr << "adaptune: " << e.what() << "\n";
    return 2;
  } catch (const adaptune::config::ConfigError& e) {
    std::cerr << "adaptune: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "adaptune: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "adaptune: error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "adaptune: error: " << e.what() << "\n";
  } catch (...) {
    std::cerr << "adaptune: unknown error\n";
  }
  return 1;
}
