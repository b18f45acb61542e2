// The rule-test runner fails when the rules do something else than the test
// expects.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "config/archive.h"
#include "engine/clips.h"
#include "engine/rule_test.h"
#include "test_utilities/temp_dir.h"

namespace adaptune::engine {
namespace {

using ::testing::HasSubstr;

class RuleTestRunner : public testing::TempDirTest {
 protected:
  std::string WriteTest(const std::string& body) {
    const std::string path = Path("case.toml");
    Write(path, "rules = [\"" + std::string(ADAPTUNE_KB_DIR) +
                    "/hooke_jeeves.clp\"]\n" +
                    "facts = [\"(settings)\", \"(parameter (name x) (index 1) "
                    "(initial 1.0))\", "
                    "\"(start (values 1.0))\"]\n" +
                    body);
    return path;
  }
};

TEST_F(RuleTestRunner, AWrongExpectedRequestFailsNamingBothValues) {
  const auto report =
      RunRuleTest(WriteTest("[[reply]]\npi = 10.0\n[[expect_request]]\nvalues "
                            "= [1.0]\n[[expect_request]]\nvalues = [1.2]\n"));
  EXPECT_FALSE(report.passed);
  ASSERT_EQ(report.failures.size(), 1u);
  EXPECT_THAT(report.failures[0], HasSubstr("asked for [1.1], expected [1.2]"));
}

TEST_F(RuleTestRunner, UnexpectedExtraRequestsFailUnlessAllowed) {
  const std::string body =
      "[[reply]]\npi = 10.0\n[[expect_request]]\nvalues = [1.0]\n";
  EXPECT_FALSE(RunRuleTest(WriteTest(body)).passed);
  EXPECT_TRUE(RunRuleTest(WriteTest("exact_requests = false\n" + body)).passed);
}

TEST_F(RuleTestRunner, AFalseExpectationFails) {
  const auto report =
      RunRuleTest(WriteTest("expect = [\"(any-factp ((?d search-done)) "
                            "TRUE)\"]\n[[reply]]\npi = 10.0\n"
                            "[[expect_request]]\nvalues = "
                            "[1.0]\n[[expect_request]]\nvalues = [1.1]\n"));
  EXPECT_FALSE(report.passed);
  EXPECT_THAT(report.failures.at(0), HasSubstr("expected TRUE"));
}

TEST_F(RuleTestRunner, AMalformedTestFileIsAConfigErrorWithItsLine) {
  const std::string path = Path("bad.toml");
  Write(path, "rules = [\"x.clp\"]\nreplies = 3\n");
  try {
    RunRuleTest(path);
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.toml:2:"));
    EXPECT_THAT(e.what(), HasSubstr("unknown key 'replies'"));
  }
}

TEST_F(RuleTestRunner, ABrokenRuleFileIsARuleErrorWithItsLine) {
  Write(Path("broken.clp"),
        "(deftemplate a (slot x))\n(defrule r\n  (a (x ?x)\n  =>\n  (assert (a "
        "(x 1))))\n");
  Write(Path("case.toml"), "rules = [\"broken.clp\"]\n");
  try {
    RunRuleTest(Path("case.toml"));
    FAIL() << "no error";
  } catch (const RuleError& e) {
    EXPECT_THAT(e.what(), HasSubstr("broken.clp:"));
  }
}

}  // namespace
}  // namespace adaptune::engine
