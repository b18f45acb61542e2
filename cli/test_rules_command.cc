// adaptune test-rules: run rule unit tests (engine/rule_test.h; format in the
// README).

#include <iostream>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "engine/rule_test.h"

namespace adaptune::cli {

Action RegisterTestRules(CLI::App* app, GlobalOptions* global) {
  auto files = std::make_shared<std::vector<std::string>>();
  auto show = std::make_shared<bool>(false);
  app->add_option("FILE", *files, "rule test files (TOML)")
      ->default_str("")
      ->required()
      ->check(CLI::ExistingFile);
  app->add_flag("--transcript", *show,
                "print each test's `watch rules` transcript");
  app->add_flag("--json", global->json,
                "print one JSON document on standard output");
  return [files, show, global]() -> int {
    int passed = 0, failed = 0;
    nlohmann::ordered_json results = nlohmann::ordered_json::array();
    for (const auto& file : *files) {
      const engine::RuleTestReport r = engine::RunRuleTest(file);
      (r.passed ? passed : failed)++;
      results.push_back({{"file", file},
                         {"passed", r.passed},
                         {"requests", r.requests},
                         {"failures", r.failures}});
      if (*show) results.back()["transcript"] = r.transcript;
      if (!global->json) {
        std::cout << (r.passed ? "PASS " : "FAIL ") << file << " ("
                  << r.requests << " requests)\n";
        for (const auto& f : r.failures) std::cout << "     " << f << "\n";
        if (*show) std::cout << r.transcript;
      }
    }
    if (global->json) {
      std::cout << nlohmann::ordered_json{{"passed", passed},
                                          {"failed", failed},
                                          {"tests", results}}
                       .dump(2)
                << "\n";
    } else {
      std::cout << passed << " passed, " << failed << " failed\n";
    }
    return failed == 0 ? 0 : 1;
  };
}

}  // namespace adaptune::cli
