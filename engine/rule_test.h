#pragma once
// Unit tests of rules, in the manner of CLIPS' own test suite: load the rules,
// assert given facts, run, answer the rules' experiment requests with scripted
// results (no simulator), and compare what the rules asked for, what they
// concluded and, optionally, their `watch rules` transcript with what is
// expected. The file format (TOML) is documented in the README ("Testing your
// rules").

#include <string>
#include <vector>

namespace adaptune::engine {

struct RuleTestReport {
  std::string file;
  bool passed = false;
  int requests = 0;                   // requests the rules made
  std::vector<std::string> failures;  // what did not match, one line each
  std::string
      transcript;  // the `watch rules` output, when the test asks for it
};

/// Runs one rule test file. Throws config::ConfigError for a malformed test
/// file and RuleError for rules that do not load; a behaviour that differs from
/// the expectation is a failed report.
RuleTestReport RunRuleTest(const std::string& path);

}  // namespace adaptune::engine
