#include "engine/rule_test.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "config/archive.h"
#include "engine/clips.h"
#include "engine/hooke_jeeves.h"

namespace adaptune::engine {
namespace {

struct Reply {
  double pi = 0.0, rms = 0.0, me = 0.0, st = 0.0;
  std::string status = "ok";
};

struct ExpectedRequest {
  std::vector<double> values;
  std::string purpose;  // empty: not checked
};

struct RuleTestFile {
  std::string description;
  std::vector<std::string> rules;
  std::vector<std::string> facts;
  std::vector<Reply> replies;
  std::vector<ExpectedRequest> requests;
  std::vector<std::string> expect;
  std::string transcript;
  bool exact_requests =
      true;  // the rules must make no request beyond the expected ones

  void Serialize(config::Archive* a) {
    a->Visit("description", &description, "what the test pins");
    a->Visit("rules", &rules, "rule files to load, relative to this file");
    a->Visit("facts", &facts, "facts asserted after (reset), in order");
    a->VisitArray<Reply>(
        "reply", &replies,
        [](config::Archive* b, Reply* r) {
          b->Visit("pi", &r->pi, "PI of the experiment");
          b->Visit("rms", &r->rms, "RMS");
          b->Visit("me", &r->me, "ME");
          b->Visit("st", &r->st, "ST");
          b->Visit("status", &r->status,
                   "ok, or why the experiment failed (diverged, ...)");
        },
        "answers to the rules' requests, in order");
    a->VisitArray<ExpectedRequest>(
        "expect_request", &requests,
        [](config::Archive* b, ExpectedRequest* r) {
          b->Visit(
              "values", &r->values,
              "the values the request must carry (relative tolerance 1e-9)");
          b->Visit("purpose", &r->purpose,
                   "initial, coordinate or pattern (optional)");
        },
        "the requests the rules must make, in order");
    a->Visit("expect", &expect,
             "CLIPS expressions that must not be FALSE when the rules stop");
    a->Visit("transcript", &transcript,
             "file with the expected `watch rules` transcript (optional)");
    a->Visit("exact_requests", &exact_requests,
             "fail when the rules make more requests than expected");
    if (rules.empty()) a->Fail("rules", "must name at least one rule file");
  }
};

std::string ValuesText(const std::vector<double>& v) {
  std::ostringstream out;
  out << "[";
  for (size_t i = 0; i < v.size(); ++i) out << (i ? ", " : "") << v[i];
  return out.str() + "]";
}

bool Close(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::abs(a[i] - b[i]) > 1e-9 * std::max(1.0, std::abs(b[i])))
      return false;
  }
  return true;
}

// Signals that the scripted replies ran out: the test looks at what was asked
// so far.
struct RepliesExhausted {};

}  // namespace

RuleTestReport RunRuleTest(const std::string& path) {
  namespace fs = std::filesystem;
  RuleTestFile test;
  config::ReadTomlFile(path,
                       [&test](config::Archive* a) { test.Serialize(a); });
  RuleTestReport report;
  report.file = path;
  const fs::path dir = fs::path(path).parent_path();

  ClipsEnvironment env;
  for (const auto& rules : test.rules) {
    const fs::path p =
        fs::path(rules).is_absolute() ? fs::path(rules) : dir / rules;
    env.LoadFile(p.string());
  }
  if (!test.transcript.empty()) env.WatchRules();
  env.Reset();
  for (const auto& fact : test.facts) env.AssertString(fact);

  std::vector<Experiment> asked;
  size_t next_reply = 0;
  Experimenter scripted = [&](const Experiment& e) -> ExperimentOutcome {
    asked.push_back(e);
    if (next_reply >= test.replies.size()) throw RepliesExhausted{};
    const Reply& r = test.replies[next_reply++];
    ExperimentOutcome o;
    o.ok = r.status == "ok";
    o.status = r.status;
    o.pi = r.pi;
    o.rms = r.rms;
    o.me = r.me;
    o.st = r.st;
    return o;
  };
  double rules_seconds = 0.0, answer_seconds = 0.0;
  if (test.replies.empty() && test.requests.empty()) {
    // Rules that ask for no experiments (the supervisor's): run them out.
    constexpr long long kLimit = 100000;
    if (env.Run(kLimit) >= kLimit) {
      report.failures.push_back("the rules fired " + std::to_string(kLimit) +
                                " times without stopping");
    }
  } else {
    try {
      // A repeated point is answered from the earlier reply (as in a
      // session): it is a request, but takes no reply of the script.
      const int limit = static_cast<int>(test.replies.size()) + 1000;
      RunRequestLoop(&env, scripted, RequestLimits{limit, 100 * limit},
                     &rules_seconds, &answer_seconds, nullptr,
                     [&](const Experiment& e, const ExperimentOutcome&) {
                       asked.push_back(e);
                     });
    } catch (const RepliesExhausted&) {
    }
  }
  report.requests = static_cast<int>(asked.size());

  for (size_t i = 0; i < test.requests.size(); ++i) {
    const auto& want = test.requests[i];
    if (i >= asked.size()) {
      report.failures.push_back("request " + std::to_string(i + 1) +
                                ": expected " + ValuesText(want.values) +
                                ", but the rules made only " +
                                std::to_string(asked.size()) + " requests");
      break;
    }
    if (!Close(asked[i].values, want.values)) {
      report.failures.push_back("request " + std::to_string(i + 1) +
                                ": the rules asked for " +
                                ValuesText(asked[i].values) + ", expected " +
                                ValuesText(want.values));
    }
    if (!want.purpose.empty() && asked[i].purpose != want.purpose) {
      report.failures.push_back("request " + std::to_string(i + 1) +
                                ": purpose " + asked[i].purpose +
                                ", expected " + want.purpose);
    }
  }
  if (test.exact_requests && asked.size() > test.requests.size()) {
    report.failures.push_back(
        "the rules made " + std::to_string(asked.size()) + " requests, " +
        std::to_string(test.requests.size()) + " expected (next: " +
        ValuesText(asked[test.requests.size()].values) + ")");
  }
  for (const auto& expression : test.expect) {
    try {
      if (!env.EvalTrue(expression))
        report.failures.push_back("expected TRUE: " + expression);
    } catch (const RuleError& e) {
      report.failures.push_back("cannot evaluate " + expression + ": " +
                                e.what());
    }
  }
  report.transcript = env.transcript();
  if (!test.transcript.empty()) {
    const fs::path p = dir / test.transcript;
    std::ifstream in(p);
    if (!in) {
      report.failures.push_back("no transcript file " + p.string() +
                                " (the transcript was:\n" + report.transcript +
                                ")");
    } else {
      std::stringstream want;
      want << in.rdbuf();
      if (want.str() != report.transcript) {
        report.failures.push_back("the `watch rules` transcript differs from " +
                                  p.string() + "; it was:\n" +
                                  report.transcript);
      }
    }
  }
  report.passed = report.failures.empty();
  return report;
}

}  // namespace adaptune::engine
