// The CLIPS bridge: errors name file and line, facts read back, exceptions stop
// at the boundary.

#include "engine/clips.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>

namespace adaptune::engine {
namespace {

using ::testing::HasSubstr;

// `expression` is refused, as a helper refuses wrong arguments: a RuleError
// naming `function`.
void ExpectRefusedNaming(ClipsEnvironment& env,
                         const std::string& expression,
                         const std::string& function) {
  try {
    env.EvalTrue(expression);
    ADD_FAILURE() << expression << " was accepted";
  } catch (const RuleError& e) {
    EXPECT_THAT(e.what(), HasSubstr(function)) << expression;
  }
}

// A number the rules' arithmetic finds awkward, as CLIPS reads it: a small
// integer, 0.0 or -0.0, the smallest subnormal (an evaluator's rms of
// 4.9e-324), a huge float, or an ordinary one.
std::string AwkwardNumber(std::mt19937& g) {
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  switch (std::uniform_int_distribution<int>(0, 6)(g)) {
    case 0:
      return std::to_string(static_cast<int>(std::lround(3.0 * u(g))));
    case 1:
      return "0.0";
    case 2:
      return "-0.0";
    case 3:
      return "4.9e-324";
    case 4:
      return ClipsNumber(1.0e200 * u(g));
    default:
      return ClipsNumber(u(g));
  }
}

TEST(ClipsEnvironment, ASyntaxErrorNamesTheFileAndLine) {
  ClipsEnvironment env;
  const std::string rules =
      "(deftemplate point (slot x))\n"
      "\n"
      "(defrule broken\n"
      "  (point (x ?x)\n"
      "  =>\n"
      "  (printout t ?x crlf))\n";
  try {
    env.LoadString(rules, "my_rules.clp");
    FAIL() << "no error";
  } catch (const RuleError& e) {
    EXPECT_THAT(e.what(), HasSubstr("my_rules.clp:"));
    EXPECT_THAT(e.what(), HasSubstr("broken"));
  }
}

TEST(ClipsEnvironment, TextThatCrashesTheClipsParserIsARuleErrorNotACrash) {
  // Found by fuzz/rule_file_fuzz: CLIPS 6.30 dereferences a wild pointer
  // parsing this text.
  std::ifstream in(CLIPS_PARSER_SEGV);
  ASSERT_TRUE(in) << CLIPS_PARSER_SEGV;
  std::stringstream text;
  text << in.rdbuf();
  ClipsEnvironment env;
  env.LoadString("(deftemplate before (slot x))", "first.clp");
  EXPECT_THROW(env.LoadString(text.str(), "fuzzed.clp"), RuleError);
  // What was loaded before is intact and the environment goes on.
  env.Reset();
  env.AssertString("(before (x 1))");
  EXPECT_EQ(env.FactsOf("before").size(), 1u);
}

// The crash-safe check's clean verdicts are kept: the same text on the same
// constructs is checked once per process, and a rule file once per cache
// folder; other constructs before it, another text, a text that failed: checked
// again.
TEST(ClipsEnvironment, ACleanVerdictIsCheckedOnce) {
  const std::string folder = ::testing::TempDir() + "adaptune-verdicts";
  std::filesystem::remove_all(folder);
  ASSERT_EQ(setenv("ADAPTUNE_CACHE_DIR", folder.c_str(), 1), 0);
  ClipsEnvironment::ForgetVerdicts();
  const std::string text = "(deftemplate cached (slot x))";
  const long before = ClipsEnvironment::parser_checks();
  {
    ClipsEnvironment a, b;
    a.LoadString(text, "a.clp");
    b.LoadString(text, "b.clp");
    b.Reset();
    b.AssertString("(cached (x 2))");
    EXPECT_EQ(b.FactsOf("cached").size(), 1u);  // loaded, not just skipped
  }
  EXPECT_EQ(ClipsEnvironment::parser_checks(), before + 1);
  {
    ClipsEnvironment c;  // other constructs first: another verdict
    c.LoadString("(deftemplate first (slot y))", "c0.clp");
    c.LoadString(text, "c.clp");
  }
  EXPECT_EQ(ClipsEnvironment::parser_checks(), before + 3);
  const std::string broken = "(defrule r (cached (x ?x) => )";
  for (int i = 0; i < 2; ++i) {
    ClipsEnvironment d;
    d.LoadString(text, "d.clp");
    EXPECT_THROW(d.LoadString(broken, "broken.clp"), RuleError);
  }
  EXPECT_EQ(ClipsEnvironment::parser_checks(), before + 5);

  // A rule file's verdict outlives the process (an empty file in the folder).
  const std::string path = folder + "-rules.clp";
  std::ofstream(path) << "(deftemplate on-disk (slot z))\n";
  ClipsEnvironment().LoadFile(path);
  EXPECT_EQ(ClipsEnvironment::parser_checks(), before + 6);
  ClipsEnvironment::ForgetVerdicts();  // as a new process would start
  ClipsEnvironment().LoadFile(path);
  EXPECT_EQ(ClipsEnvironment::parser_checks(), before + 6);
  EXPECT_FALSE(std::filesystem::is_empty(folder + "/clips-verified"));
  std::ofstream(path) << "(deftemplate on-disk (slot z) (slot w))\n";  // edited
  ClipsEnvironment().LoadFile(path);
  EXPECT_EQ(ClipsEnvironment::parser_checks(), before + 7);
  // A text kept on disk when asked (a frame's rules), not otherwise.
  const std::string frame_rules = "(deftemplate from-a-frame (slot v))";
  ClipsEnvironment().LoadString(frame_rules, "frame.clp", true);
  ClipsEnvironment().LoadString("(deftemplate plain (slot v))", "plain.clp");
  EXPECT_EQ(ClipsEnvironment::parser_checks(), before + 9);
  ClipsEnvironment::ForgetVerdicts();
  ClipsEnvironment().LoadString(frame_rules, "frame.clp", true);
  EXPECT_EQ(ClipsEnvironment::parser_checks(), before + 9);
  ClipsEnvironment().LoadString("(deftemplate plain (slot v))", "plain.clp");
  EXPECT_EQ(ClipsEnvironment::parser_checks(), before + 10);
  ClipsEnvironment::ForgetVerdicts();
  ClipsEnvironment().LoadString(frame_rules, "frame.clp");    // not asked: the
  EXPECT_EQ(ClipsEnvironment::parser_checks(), before + 11);  // disk unread
  const long checked = ClipsEnvironment::parser_checks();
  // Off: nothing on disk.
  ASSERT_EQ(setenv("ADAPTUNE_CACHE_DIR", "off", 1), 0);
  ClipsEnvironment::ForgetVerdicts();
  ClipsEnvironment().LoadFile(path);
  ClipsEnvironment::ForgetVerdicts();
  ClipsEnvironment().LoadFile(path);
  EXPECT_EQ(ClipsEnvironment::parser_checks(), checked + 2);
  unsetenv("ADAPTUNE_CACHE_DIR");
  std::filesystem::remove_all(folder);
  std::filesystem::remove(path);
}

TEST(ClipsEnvironment, ALaterFileMayUseTheTemplatesOfAnEarlierOne) {
  ClipsEnvironment env;
  env.LoadString("(deftemplate point (slot x))", "templates.clp");
  env.LoadString(
      "(defrule seen (point (x ?x)) => (assert (point (x (+ ?x 1)))))",
      "rules.clp");
  env.Reset();
  env.AssertString("(point (x 1))");
  env.Run(1);
  EXPECT_EQ(env.FactsOf("point").size(), 2u);
}

TEST(ClipsEnvironment, AnUnknownTemplateInAFactIsAnError) {
  ClipsEnvironment env;
  env.LoadString("(deftemplate point (slot x))", "t.clp");
  env.Reset();
  EXPECT_THROW(env.AssertString("(point (y 1))"), RuleError);
  env.AssertString("(point (x 2))");  // and the environment still works
  EXPECT_EQ(env.FactsOf("point").size(), 1u);
}

// Assert (CLIPS's C interface) and AssertString (the fact's text) make the
// same fact, checked the same way.
TEST(ClipsEnvironment, AFactAssertedSlotBySlotIsTheFactOfItsText) {
  const std::string rules =
      "(deftemplate r (slot id (type INTEGER)) (slot status (type SYMBOL)\n"
      "  (allowed-symbols ok failed) (default ok)) (slot pi (type NUMBER))\n"
      "  (slot why (type STRING) (default \"\")) (multislot v)\n"
      "  (slot cached (default FALSE)))\n"
      "(defrule count (r (id ?i) (pi ?p&:(> ?p 1.0))) => (assert (big ?i)))";
  ClipsEnvironment by_text, by_slots;
  for (ClipsEnvironment* env : {&by_text, &by_slots}) {
    env->LoadString(rules, "r.clp");
    env->Reset();
  }
  using Slot = ClipsEnvironment::Slot;
  by_text.AssertString(
      "(r (id 7) (status failed) (pi 2.5) (why \"a \\\"quoted\\\" text\") "
      "(v 1.0 -0.5 1e-300))");
  by_slots.Assert(
      "r", {Slot::Integer("id", 7), Slot::Symbol("status", "failed"),
            Slot::Float("pi", 2.5), Slot::String("why", "a \"quoted\" text"),
            Slot::Floats("v", {1.0, -0.5, 1e-300})});
  by_text.AssertString("(r (id 8) (pi 0.25))");  // the rest take defaults
  by_slots.Assert("r", {Slot::Integer("id", 8), Slot::Float("pi", 0.25)});
  for (ClipsEnvironment* env : {&by_text, &by_slots}) env->Run();
  const auto a = by_text.FactsOf("r"), b = by_slots.FactsOf("r");
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 2u);
  for (size_t i = 0; i < a.size(); ++i)
    EXPECT_EQ(by_slots.FactText(b[i].index), by_text.FactText(a[i].index));
  EXPECT_EQ(by_slots.FactsOf("big").size(), 1u);  // rules see it alike
  EXPECT_EQ(by_text.FactsOf("big").size(), 1u);

  // What the text would be refused for is refused, naming what is wrong, and
  // the environment goes on.
  auto ErrorOf = [&by_slots](const std::string& tmpl, const Slot& slot) {
    try {
      by_slots.Assert(tmpl, {Slot::Integer("id", 9), slot});
    } catch (const RuleError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_THAT(ErrorOf("nope", Slot::Float("pi", 1.0)), HasSubstr("nope"));
  EXPECT_THAT(ErrorOf("r", Slot::Float("pie", 1.0)), HasSubstr("pie"));
  EXPECT_THAT(ErrorOf("r", Slot::Symbol("status", "maybe")),
              HasSubstr("status"));
  EXPECT_THAT(ErrorOf("r", Slot::Symbol("pi", "high")), HasSubstr("pi"));
  EXPECT_THAT(ErrorOf("r", Slot::Float("pi", 1.0 / 0.0)),
              HasSubstr("not a finite number"));
  EXPECT_THAT(ErrorOf("r", Slot::Floats("status", {1.0})), HasSubstr("status"));
  by_slots.Assert("r", {Slot::Integer("id", 10), Slot::Float("pi", 3.0)});
  by_slots.Run();
  EXPECT_EQ(by_slots.FactsOf("r").size(), 3u);
  EXPECT_EQ(by_slots.FactsOf("big").size(), 2u);
}

TEST(ClipsEnvironment, FactsReadBackAsTypedValues) {
  ClipsEnvironment env;
  env.LoadString(
      "(deftemplate p (slot name) (slot n) (slot x) (multislot v) (slot s))\n"
      "(defrule double (p (name a) (x ?x)) (not (p (name b))) => (assert (p "
      "(name b) (x (* 2 ?x)))))",
      "t.clp");
  env.Reset();
  env.AssertString(
      "(p (name a) (n 3) (x 1.5) (v 1 2.5 three) (s \"a string\"))");
  env.Run();
  const auto facts = env.FactsOf("p");
  ASSERT_EQ(facts.size(), 2u);
  EXPECT_EQ(facts[0]["name"].text(), "a");
  EXPECT_EQ(std::get<long long>(facts[0]["n"].v), 3);
  EXPECT_DOUBLE_EQ(facts[0]["x"].number(), 1.5);
  ASSERT_EQ(facts[0]["v"].list().size(), 3u);
  EXPECT_DOUBLE_EQ(facts[0]["v"].list()[1].number(), 2.5);
  EXPECT_EQ(facts[0]["v"].list()[2].text(), "three");
  EXPECT_EQ(facts[0]["s"].text(), "a string");
  EXPECT_DOUBLE_EQ(facts[1]["x"].number(), 3.0);
  EXPECT_THROW(facts[0]["nope"], RuleError);
  // An ordered fact: its fields as the one multislot CLIPS names "implied".
  env.AssertString("(flag 7 two)");
  const auto flags = env.FactsOf("flag");
  ASSERT_EQ(flags.size(), 1u);
  ASSERT_EQ(flags[0]["implied"].list().size(), 2u);
  EXPECT_EQ(std::get<long long>(flags[0]["implied"].list()[0].v), 7);
  EXPECT_EQ(flags[0]["implied"].list()[1].text(), "two");
}

TEST(ClipsEnvironment,
     AUserFunctionsExceptionBecomesARuleErrorAndRunningGoesOn) {
  ClipsEnvironment env;
  env.DefineFunction("half", [](const std::vector<double>& a) {
    if (a.empty() || a[0] < 0)
      throw std::domain_error("half of a negative number");
    return a[0] / 2;
  });
  env.LoadString(
      "(deftemplate in (slot x)) (deftemplate out (slot y))\n"
      "(defrule halve (in (x ?x)) => (assert (out (y (half ?x)))))",
      "t.clp");
  env.Reset();
  env.AssertString("(in (x -4.0))");
  try {
    env.Run();
    FAIL() << "no error";
  } catch (const RuleError& e) {
    EXPECT_THAT(e.what(), HasSubstr("half of a negative number"));
  }
  // After the error CLIPS runs rules again (halt and evaluation-error flags are
  // reset).
  env.AssertString("(in (x 8.0))");
  env.Run();
  bool found = false;
  for (const auto& f : env.FactsOf("out"))
    found = found || f["y"].number() == 4.0;
  EXPECT_TRUE(found);
}

TEST(ClipsEnvironment, AFactLogRendersAsCLIPSPrintsTheFact) {
  // The supervisor copies matched facts and renders them later; the text must
  // be CLIPS's own, for every kind of value a slot holds.
  ClipsEnvironment env;
  env.LoadString(
      "(deftemplate t (slot a) (slot b) (multislot c) (slot d))\n"
      "(defrule see-t (t) (not (never)) (seen) =>)\n"
      "(defrule see-ordered (pair $?) (seen) =>)",
      "t.clp");
  env.Reset();
  env.AssertString("(seen)");
  const char* facts[] = {
      "(t (a 1) (b 0.1) (c) (d x))",
      "(t (a -3.0) (b 1e-20) (c 1 2.5 sym \"a string\") (d \"\"))",
      "(t (a 12345678901234567) (b 2.0e300) (c 100.0) (d 0.30000000000000004))",
      "(t (a 3.141592653589793) (b -0.0) (c -7) (d 1.0e15))",
      "(t (d 123456.789))",
      "(pair 1.5 two \"three\" 4)",
  };
  for (const char* f : facts) env.AssertString(f);
  ClipsEnvironment::FactLog log;
  std::map<long long, std::string> printed;  // CLIPS's own text, by index
  int compared = 0;
  for (;;) {
    const auto a = env.NextActivation();
    if (a.rule.empty()) break;
    ASSERT_EQ(a.facts.size(), a.handles.size());
    ASSERT_EQ(a.facts.size(), 2u) << a.rule;  // the not-pattern matches none
    for (size_t i = 0; i < a.facts.size(); ++i) {
      log.Keep(a.facts[i], a.handles[i]);
      printed[a.facts[i]] = env.FactText(a.facts[i]);
      EXPECT_EQ(log.Text(a.facts[i]), printed[a.facts[i]]);
      ++compared;
    }
    env.Run(1);
  }
  EXPECT_EQ(compared, 12);
  EXPECT_EQ(log.size(), 7u);  // (seen) matched six times, kept once
  EXPECT_EQ(log.Text(999), "");
  // The copies outlive the facts.
  env.EvalTrue("(progn (do-for-all-facts ((?f t)) TRUE (retract ?f)) TRUE)");
  EXPECT_EQ(env.FactText(printed.rbegin()->first - 1), "");
  for (const auto& [index, text] : printed) EXPECT_EQ(log.Text(index), text);
  log.Clear();
  EXPECT_FALSE(log.Has(printed.begin()->first));
}

// RunObserved against firing one rule at a time: the same rules, the same
// matched facts, in the same order, and each firing's effects visible to its
// After; an exception from the observer ends the run and comes back out, and
// the environment runs again afterwards.
TEST(ClipsEnvironment, ARunObservedSeesEveryFiringAsOneAtATime) {
  const std::string rules =
      "(deftemplate n (slot v)) (deftemplate done (slot v))\n"
      "(defrule step ?f <- (n (v ?v&:(< ?v 5))) (not (done (v ?v))) =>\n"
      "  (assert (done (v ?v))) (assert (n (v (+ ?v 1)))))\n"
      "(defrule pair (n (v ?a)) (n (v ?b&:(= ?b (+ ?a 2)))) => )\n"
      "(defrule last (declare (salience -5)) (n (v 5)) => (assert (done (v "
      "5))))";
  struct Firing {
    std::string rule;
    std::vector<long long> facts;
    size_t done_after = 0;
  };
  auto start = [&rules](ClipsEnvironment& env) {
    env.LoadString(rules, "observed.clp");
    env.Reset();
    env.AssertString("(n (v 0))");
  };
  std::vector<Firing> one_at_a_time;
  {
    ClipsEnvironment env;
    start(env);
    for (;;) {
      const auto a = env.NextActivation();
      if (a.rule.empty()) break;
      env.Run(1);
      one_at_a_time.push_back({a.rule, a.facts, env.FactsOf("done").size()});
    }
  }
  struct Recorder : ClipsEnvironment::FiringObserver {
    ClipsEnvironment* env = nullptr;
    std::vector<Firing> seen;
    int throw_at = -1;
    int afters = 0;
    void Before(const ClipsEnvironment::Activation& next) override {
      if (static_cast<int>(seen.size()) == throw_at)
        throw std::runtime_error("observer failed");
      seen.push_back({next.rule, next.facts, 0});
    }
    void After() override {
      ++afters;
      seen.back().done_after = env->FactsOf("done").size();
    }
  };
  ClipsEnvironment env;
  start(env);
  Recorder r;
  r.env = &env;
  EXPECT_EQ(env.RunObserved(-1, &r),
            static_cast<long long>(one_at_a_time.size()));
  ASSERT_EQ(r.seen.size(), one_at_a_time.size());
  EXPECT_EQ(r.afters, static_cast<int>(one_at_a_time.size()));
  ASSERT_EQ(one_at_a_time.size(), 10u);  // 5 steps, 4 pairs, the last
  for (size_t i = 0; i < r.seen.size(); ++i) {
    EXPECT_EQ(r.seen[i].rule, one_at_a_time[i].rule) << i;
    EXPECT_EQ(r.seen[i].facts, one_at_a_time[i].facts) << i;
    EXPECT_EQ(r.seen[i].done_after, one_at_a_time[i].done_after) << i;
  }
  // A limit stops the run as Run's does.
  ClipsEnvironment limited;
  start(limited);
  Recorder three;
  three.env = &limited;
  EXPECT_EQ(limited.RunObserved(3, &three), 3);
  EXPECT_EQ(three.seen.size(), 3u);
  EXPECT_EQ(limited.NextActivation().rule, one_at_a_time[3].rule);
  // The observer's exception, after CLIPS has returned; the firing whose
  // Before threw still runs (CLIPS has chosen it), nothing after it; a plain
  // run then finishes what is left.
  ClipsEnvironment failing;
  start(failing);
  Recorder thrower;
  thrower.env = &failing;
  thrower.throw_at = 2;
  EXPECT_THROW(failing.RunObserved(-1, &thrower), std::runtime_error);
  EXPECT_EQ(thrower.seen.size(), 2u);
  EXPECT_EQ(failing.FactsOf("done").size(), one_at_a_time[2].done_after);
  EXPECT_EQ(failing.Run(-1), static_cast<long long>(one_at_a_time.size()) - 3);
}

TEST(ClipsEnvironment, EvalAndWatchTranscript) {
  ClipsEnvironment env;
  env.LoadString(
      "(deftemplate a (slot x)) (defrule seen (a (x 1)) => (assert (a (x 2))))",
      "t.clp");
  env.WatchRules();
  env.Reset();
  env.AssertString("(a (x 1))");
  env.Run();
  EXPECT_TRUE(env.EvalTrue("(any-factp ((?f a)) (= ?f:x 2))"));
  EXPECT_FALSE(env.EvalTrue("(any-factp ((?f a)) (= ?f:x 3))"));
  EXPECT_THAT(env.transcript(), HasSubstr("FIRE    1 seen: f-1"));
}

// The vector helpers the rules call (engine/clips.cc) against the
// deffunctions the rules used before them, kept here as the reference: the
// same values, to the bit and type (CLIPS's eq), on random vectors with
// integer and float fields, zeros and bounds that cut lambda back.
TEST(ClipsEnvironment, TheVectorHelpersAreTheRulesDeffunctions) {
  ClipsEnvironment env;
  env.LoadString(R"((deffunction ref-point-at (?origin ?direction ?lambda)
  (bind ?out (create$))
  (loop-for-count (?i 1 (length$ ?origin)) do
    (bind ?out (create$ ?out (+ (nth$ ?i ?origin) (* ?lambda (nth$ ?i ?direction))))))
  ?out)
(deffunction ref-difference (?a ?b)
  (bind ?out (create$))
  (loop-for-count (?i 1 (length$ ?a)) do (bind ?out (create$ ?out (- (nth$ ?i ?a) (nth$ ?i ?b)))))
  ?out)
(deffunction ref-max-abs (?x ?floor)
  (bind ?u (create$))
  (loop-for-count (?i 1 (length$ ?x)) do (bind ?u (create$ ?u (max (nth$ ?i ?floor) (abs (nth$ ?i ?x))))))
  ?u)
(deffunction ref-all-zero (?v)
  (loop-for-count (?i 1 (length$ ?v)) do (if (<> (nth$ ?i ?v) 0) then (return FALSE)))
  TRUE)
(deffunction ref-relative-change (?dlambda ?direction ?scale)
  (bind ?m 0.0)
  (loop-for-count (?i 1 (length$ ?direction)) do
    (bind ?m (max ?m (/ (abs (* ?dlambda (nth$ ?i ?direction))) (nth$ ?i ?scale)))))
  ?m)
(deffunction ref-clamp-lambda (?origin ?direction ?from ?to ?lower ?upper)
  (bind ?lam ?to)
  (loop-for-count (?i 1 (length$ ?origin)) do
    (bind ?d (nth$ ?i ?direction))
    (bind ?x (+ (nth$ ?i ?origin) (* ?lam ?d)))
    (if (and (< ?x (nth$ ?i ?lower)) (<> ?d 0)) then (bind ?lam (/ (- (nth$ ?i ?lower) (nth$ ?i ?origin)) ?d)))
    (if (and (> ?x (nth$ ?i ?upper)) (<> ?d 0)) then (bind ?lam (/ (- (nth$ ?i ?upper) (nth$ ?i ?origin)) ?d))))
  ?lam))",
                 "reference.clp");
  std::mt19937 g(19);
  std::uniform_int_distribution<int> kind(0, 3), length(1, 6);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  // A field: an integer, 0, a float or -0.0.
  auto field = [&]() -> std::string {
    switch (kind(g)) {
      case 0:
        return std::to_string(static_cast<int>(std::lround(3.0 * u(g))));
      case 1:
        return "0";
      case 2:
        return ClipsNumber(u(g));
      default:
        return "-0.0";
    }
  };
  auto vector = [&](int n, const std::function<std::string()>& f) {
    std::string v = "(create$";
    for (int i = 0; i < n; ++i) v.append(" ").append(f());
    return v.append(")");
  };
  auto positive = [&] { return ClipsNumber(0.1 + std::abs(u(g))); };
  for (int trial = 0; trial < 300; ++trial) {
    const int n = length(g);
    const std::string a = vector(n, field), b = vector(n, field);
    const std::string lower =
        vector(n, [&] { return ClipsNumber(-std::abs(u(g))); });
    const std::string upper =
        vector(n, [&] { return ClipsNumber(std::abs(u(g))); });
    const std::string lambda = ClipsNumber(2.0 * u(g));
    const std::string scale = vector(n, positive);
    for (const std::string& call :
         {"point-at " + a + " " + b + " " + lambda, "difference " + a + " " + b,
          "all-zero " + a, "max-abs " + a + " " + b,
          "max-abs " + a + " " + scale,
          "all-zero " + vector(n, [] { return std::string("-0.0"); }),
          "relative-change " + lambda + " " + a + " " + scale,
          "clamp-lambda " + a + " " + b + " 0.0 " + lambda + " " + lower + " " +
              upper}) {
      std::string same = "(eq (vec-";
      same.append(call).append(") (ref-").append(call).append("))");
      EXPECT_TRUE(env.EvalTrue(same)) << call;
    }
  }
  // Wrong arguments: an error naming the function; the environment goes on.
  for (const char* bad :
       {"(vec-point-at (create$ 1 2) (create$ 1) 0.5)",
        "(vec-difference (create$ 1 a) (create$ 1 2))",
        "(vec-max-abs (create$ 1 2) (create$ 1))",
        "(vec-relative-change (create$ 1 2) (create$ 1) (create$ 1))",
        "(vec-clamp-lambda (create$ 1) (create$ 1) 0 1 (create$) (create$))"}) {
    const std::string call = bad;
    ExpectRefusedNaming(env, call, call.substr(1, call.find(' ') - 1));
  }
  EXPECT_TRUE(env.EvalTrue("(vec-all-zero (create$ 0 0.0))"));
}

// An environment moved onto another replaces it: the one replaced is
// destroyed (the checking build's leak sanitizer fails this test otherwise),
// the moved one works in its new place and the moved-from one may go.
TEST(ClipsEnvironment, AMoveAssignmentDestroysTheEnvironmentItReplaces) {
  ClipsEnvironment kept;
  kept.LoadString("(deftemplate old (slot x))", "old.clp");
  {
    ClipsEnvironment fresh;
    fresh.LoadString(
        "(deftemplate a (slot x)) (defrule seen (a (x 1)) => (assert (a (x "
        "2))))",
        "new.clp");
    kept = std::move(fresh);
  }
  kept.Reset();
  kept.AssertString("(a (x 1))");
  EXPECT_EQ(kept.Run(), 1);
  EXPECT_TRUE(kept.EvalTrue("(any-factp ((?f a)) (= ?f:x 2))"));
}

// (relative-sensitivity M0 M1 DP) against the rules' sample before it was a
// helper (a deffunction, the reference here): ((M1 - M0) / M0) / DP to the
// bit, none where M0 is 0 or the quotient overflows, on random floats and
// integers, zeros, tiny metrics (an evaluator's 4.9e-324) and huge ones.
TEST(ClipsEnvironment, TheSensitivityHelperIsTheRulesSample) {
  ClipsEnvironment env;
  env.LoadString(R"((deffunction ref-sample (?m0 ?m1 ?dp)
  (if (= ?m0 0) then (return none))
  (bind ?v (/ (/ (- ?m1 ?m0) ?m0) ?dp))
  (if (< (abs ?v) 1.0e300) then ?v else none)))",
                 "reference.clp");
  std::mt19937 g(23);
  auto number = [&] { return AwkwardNumber(g); };
  int numbers = 0, nones = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::string dp = number();
    if (dp == "0" || dp == "0.0" || dp == "-0.0")
      dp = "0.1";  // the rules never divide by 0
    const std::string args = number() + " " + number() + " " + dp;
    EXPECT_TRUE(env.EvalTrue("(eq (relative-sensitivity " + args +
                             ") (ref-sample " + args + "))"))
        << args;
    if (env.EvalTrue("(numberp (relative-sensitivity " + args + "))"))
      ++numbers;
    else
      ++nones;
  }
  EXPECT_GT(numbers, 500);  // both outcomes were exercised
  EXPECT_GT(nones, 200);
  EXPECT_TRUE(env.EvalTrue("(= (relative-sensitivity 2.0 3.0 0.5) 1.0)"));
  EXPECT_TRUE(env.EvalTrue("(eq (relative-sensitivity 0 3.0 0.5) none)"));
  EXPECT_TRUE(
      env.EvalTrue("(eq (relative-sensitivity 4.9e-324 1.0 0.1) none)"));
  ExpectRefusedNaming(env, "(relative-sensitivity 1.0 a 0.5)",
                      "relative-sensitivity");
}

// (coordinate-sensitivity ...) is the coordinate step's samples as the rules
// computed them before it (the deffunction below, the reference): the
// parameter's relative change (its scale in place of a zero start), each
// metric's relative-sensitivity, none for all three where the parameter did
// not move; on random steps with awkward numbers.
TEST(ClipsEnvironment, TheCoordinateSensitivityIsTheRulesSample) {
  ClipsEnvironment env;
  env.LoadString(
      R"((deffunction ref-step (?n ?old ?new ?scale ?r0 ?r1 ?m0 ?m1 ?t0 ?t1)
  (bind ?p0 (nth$ ?n ?old))
  (bind ?dp (/ (- (nth$ ?n ?new) ?p0) (if (= ?p0 0) then (nth$ ?n ?scale) else ?p0)))
  (if (= ?dp 0)
   then (create$ none none none)
   else (create$ (relative-sensitivity ?r0 ?r1 ?dp) (relative-sensitivity ?m0 ?m1 ?dp)
                 (relative-sensitivity ?t0 ?t1 ?dp)))))",
      "reference.clp");
  std::mt19937 g(31);
  std::uniform_int_distribution<int> length(1, 4), pick(0, 3);
  std::uniform_real_distribution<double> u(0.1, 3.0);
  int unmoved = 0, zero_starts = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    const int n = length(g);
    const int c = std::uniform_int_distribution<int>(1, n)(g);
    std::string old_v, new_v, scale;
    for (int i = 1; i <= n; ++i) {
      const std::string o = AwkwardNumber(g);
      // the moved coordinate: unmoved, or a new value
      const std::string x = (i == c && pick(g) == 0) ? o : AwkwardNumber(g);
      if (i == c && x == o) ++unmoved;
      if (i == c && (o == "0.0" || o == "-0.0" || o == "0")) ++zero_starts;
      old_v.append(" ").append(o);  // (append: GCC 12 warns, wrongly, on
      new_v.append(" ").append(x);  // " " + o here, -Wrestrict)
      scale.append(" ").append(ClipsNumber(u(g)));
    }
    std::string metrics;
    for (int i = 0; i < 6; ++i) metrics.append(" ").append(AwkwardNumber(g));
    const std::string args = std::to_string(c) + " (create$" + old_v +
                             ") (create$" + new_v + ") (create$" + scale + ")" +
                             metrics;
    EXPECT_TRUE(env.EvalTrue("(eq (coordinate-sensitivity " + args +
                             ") (ref-step " + args + "))"))
        << args;
  }
  EXPECT_GT(unmoved, 100);  // each case was exercised
  EXPECT_GT(zero_starts, 50);
  EXPECT_TRUE(env.EvalTrue(
      "(eq (coordinate-sensitivity 2 (create$ 1.0 2.0) (create$ 1.0 3.0) "
      "(create$ 1.0 1.0) 1.0 2.0 2.0 2.0 4.0 2.0) (create$ 2.0 0.0 -1.0))"));
  for (const char* bad :
       {"(coordinate-sensitivity 3 (create$ 1.0 2.0) (create$ 1.0 3.0) "
        "(create$ 1.0 1.0) 1.0 2.0 2.0 2.0 4.0 2.0)",
        "(coordinate-sensitivity 1 (create$ 1.0) (create$ 2.0) (create$ 1.0) "
        "1.0 2.0)"})
    ExpectRefusedNaming(env, bad, "coordinate-sensitivity");
}

// (quadratic-model-step ...) without DATA reads the successful evaluations
// itself: the same step, to the bit, as with DATA gathered from the same facts
// by the rules (the reference below), over random evaluations, failed ones and
// repeats among them, after a retraction and a modify too; a malformed
// evaluation is an error naming the function.
TEST(ClipsEnvironment, TheModelStepReadsTheSuccessfulEvaluations) {
  {
    ClipsEnvironment bare;  // no evaluation template: no data to fit
    ExpectRefusedNaming(bare,
                        "(quadratic-model-step 1 1.0 (create$ 0.0) (create$ "
                        "1.0) (create$ -1.0e300) (create$ 1.0e300))",
                        "quadratic-model-step");
  }
  ClipsEnvironment env;
  env.LoadString(
      R"((deftemplate evaluation (slot id) (multislot values) (slot ok) (slot pi)
  (slot rms (default 0.0)) (slot me (default 0.0)) (slot st (default 0.0)))
(deffunction ref-data ()
  (bind ?d (create$))
  (do-for-all-facts ((?e evaluation)) (eq ?e:ok TRUE) (bind ?d (create$ ?d ?e:values ?e:pi)))
  ?d))",
      "reference.clp");
  std::mt19937 g(37);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::uniform_int_distribution<int> pick(0, 4);
  const std::string args =
      "2 0.5 (create$ 0.1 -0.2) (create$ 1.0 2.0) (create$ -1.0e300 -1.5) "
      "(create$ 1.0e300 1.0e300)";
  auto same = [&](const std::string& when) {
    EXPECT_TRUE(env.EvalTrue("(eq (quadratic-model-step " + args +
                             ") (quadratic-model-step " + args +
                             " (ref-data)))"))
        << when;
  };
  for (int round = 0; round < 10; ++round) {
    env.Reset();
    std::string last;
    for (int id = 1; id <= 4 + 6 * round; ++id) {
      std::string values = ClipsNumber(u(g)) + " " + ClipsNumber(u(g));
      if (pick(g) == 0 && !last.empty()) values = last;  // a repeated point
      if (pick(g) == 1) values = "1 -1";                 // integers
      last = values;
      const bool ok = pick(g) != 2;
      env.EvalTrue("(progn (assert (evaluation (id " + std::to_string(id) +
                   ") (values " + values + ") (ok " + (ok ? "TRUE" : "FALSE") +
                   ") (pi " +
                   (ok ? ClipsNumber(1.0 + u(g) * u(g)) : "1.0e300") +
                   "))) TRUE)");
      // The helper keeps what it read for the next fit (as a session calls
      // it, after each experiment), and after a reset (the fact indices
      // start again) reads the new facts, not the old.
      if (round % 2 == 1 && id >= 2)
        same("round " + std::to_string(round) + ", after " +
             std::to_string(id));
    }
    same("round " + std::to_string(round));
  }
  env.EvalTrue(
      "(progn (do-for-fact ((?e evaluation)) (eq ?e:ok TRUE) (retract ?e)) "
      "TRUE)");
  same("after a retraction");
  env.EvalTrue(
      "(progn (assert (evaluation (id 100) (values 0.3 0.4) (ok TRUE) (pi "
      "2.5))) TRUE)");
  same("after a retraction and an assertion");
  env.EvalTrue(
      "(progn (do-for-fact ((?e evaluation)) (eq ?e:ok TRUE) (modify ?e (pi "
      "0.5))) TRUE)");
  same("after a modify");
  env.EvalTrue(
      "(progn (assert (evaluation (id 99) (values 1.0 2.0 3.0) (ok TRUE) (pi "
      "1.0))) TRUE)");
  // an evaluation of three values is not read as two
  ExpectRefusedNaming(env, "(quadratic-model-step " + args + ")",
                      "quadratic-model-step");
}

// (sensitivity-sums P) is the pass over the samples the table's rule made in
// CLIPS before it (kb/hooke_jeeves.clp): the same counts and the same sums to
// the bit, over samples of several parameters mixing numbers (integers, -0.0,
// tiny and huge ones) and none.
TEST(ClipsEnvironment, TheSensitivitySumsAreTheRulesPass) {
  ClipsEnvironment env;
  env.LoadString(R"((deftemplate sensitivity-sample (slot step) (slot parameter)
  (slot rms (default none)) (slot me (default none)) (slot st (default none)))
(deffunction ref-sums (?p)
  (bind ?n-rms 0) (bind ?sum-rms 0.0) (bind ?abs-rms 0.0)
  (bind ?n-me 0) (bind ?sum-me 0.0) (bind ?abs-me 0.0)
  (bind ?n-st 0) (bind ?sum-st 0.0) (bind ?abs-st 0.0)
  (do-for-all-facts ((?s sensitivity-sample)) (eq ?s:parameter ?p)
    (bind ?v ?s:rms)
    (if (numberp ?v) then (bind ?n-rms (+ ?n-rms 1)) (bind ?sum-rms (+ ?sum-rms ?v)) (bind ?abs-rms (+ ?abs-rms (abs ?v))))
    (bind ?v ?s:me)
    (if (numberp ?v) then (bind ?n-me (+ ?n-me 1)) (bind ?sum-me (+ ?sum-me ?v)) (bind ?abs-me (+ ?abs-me (abs ?v))))
    (bind ?v ?s:st)
    (if (numberp ?v) then (bind ?n-st (+ ?n-st 1)) (bind ?sum-st (+ ?sum-st ?v)) (bind ?abs-st (+ ?abs-st (abs ?v)))))
  (create$ ?n-rms ?sum-rms ?abs-rms ?n-me ?sum-me ?abs-me ?n-st ?sum-st ?abs-st)))",
                 "reference.clp");
  std::mt19937 g(29);
  auto value = [&]() -> std::string {  // a sample, or none one time in six
    return std::uniform_int_distribution<int>(0, 5)(g) == 0 ? "none"
                                                            : AwkwardNumber(g);
  };
  for (int round = 0; round < 20; ++round) {
    env.Reset();
    const int samples = round * 7;  // none at first: the counts are 0
    for (int i = 0; i < samples; ++i) {
      const char* p = (i % 3 == 0) ? "a" : (i % 3 == 1) ? "b" : "c";
      env.EvalTrue("(progn (assert (sensitivity-sample (step " +
                   std::to_string(i) + ") (parameter " + p + ") (rms " +
                   value() + ") (me " + value() + ") (st " + value() +
                   "))) TRUE)");
    }
    for (const char* p : {"a", "b", "c", "unsampled"}) {
      const std::string q = std::string(" ") + p + ")";
      EXPECT_TRUE(
          env.EvalTrue("(eq (sensitivity-sums" + q + " (ref-sums" + q + ")"))
          << "round " << round << ", parameter " << p;
      EXPECT_TRUE(
          env.EvalTrue("(integerp (nth$ 1 (sensitivity-sums" + q + ")))"));
    }
  }
  EXPECT_TRUE(env.EvalTrue(
      "(progn (reset) (assert (sensitivity-sample (step 1) (parameter a) "
      "(rms -2.0) (me none) (st 3))) (eq (sensitivity-sums a) (create$ 1 "
      "-2.0 2.0 0 0.0 0.0 1 3.0 3.0)))"));
  // a number is not a parameter's name
  ExpectRefusedNaming(env, "(sensitivity-sums 1.0)", "sensitivity-sums");
}

// A text a rule leaves to adaptune (the supervisor's change reasons) reads as
// CLIPS's own (format nil ...) prints it, checked against CLIPS on the same
// formats and values.
TEST(FormatLikeClips, PrintsAsCLIPSsFormat) {
  ClipsEnvironment env;
  env.LoadString("(deftemplate out (slot n) (slot text))", "t.clp");
  env.Reset();
  using V = std::vector<ClipsValue>;
  const std::vector<std::pair<std::string, V>> cases = {
      {"PI rose from %.4g to %.4g after %s",
       {ClipsValue{0.412718776884597}, ClipsValue{0.5},
        ClipsValue{std::string("slew-nominal/rms-above-2x-raise-L")}}},
      {"%s costs %.3g of PI above its optimum",
       {ClipsValue{std::string("rms")}, ClipsValue{0.00626980699060219}}},
      {"%.4g %.4g %.4g %.4g",
       {ClipsValue{1234567.0}, ClipsValue{-2.5e-7}, ClipsValue{3LL},
        ClipsValue{0.0}}},
      {
          "%g|%10.3f|%-9.2e|%-4d|%05d%n",
          {ClipsValue{1.0 / 3.0}, ClipsValue{-12.3456}, ClipsValue{6.02e23},
           ClipsValue{42LL}, ClipsValue{7LL}},
      },
      {"%d of 100%% sure", {ClipsValue{3.9}}},
      {"[%8s|%-6s|%.3s]",
       {ClipsValue{std::string("a b")}, ClipsValue{std::string("xy")},
        ClipsValue{std::string("truncated")}}},
      {"no directive", {}},
  };
  int n = 0;
  for (const auto& [format, values] : cases) {
    std::string args;
    for (const auto& v : values) {
      args += ' ';
      if (const auto* i = std::get_if<long long>(&v.v))
        args += std::to_string(*i);
      else if (const auto* d = std::get_if<double>(&v.v))
        args += ClipsNumber(*d);
      else
        args += ClipsString(v.text());
    }
    env.AssertString("(out (n " + std::to_string(n) + ") (text (format nil " +
                     ClipsString(format) + args + ")))");
    const auto facts = env.FactsOf("out");
    ASSERT_EQ(facts.size(), static_cast<size_t>(n + 1));
    EXPECT_EQ(FormatLikeClips(format, values), facts.back()["text"].text())
        << format;
    ++n;
  }
  // Longer than CLIPS's own buffer for one directive (which a %f of 1e300
  // overruns): printed whole.
  EXPECT_EQ(FormatLikeClips("%f", {ClipsValue{1e300}}), [] {
    std::vector<char> b(400);
    std::snprintf(b.data(), b.size(), "%f", 1e300);
    return std::string(b.data());
  }());
  // What it refuses, each named in the message.
  auto refused = [](const std::string& format, const V& values) {
    try {
      FormatLikeClips(format, values);
    } catch (const RuleError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  const V one_number = {ClipsValue{1.0}};
  EXPECT_THAT(refused("%q", one_number), HasSubstr("%q is not one of"));
  EXPECT_THAT(refused("%+g", one_number), HasSubstr("%+ is not one of"));
  EXPECT_THAT(refused("%.4g and %g", one_number), HasSubstr("%g has no value"));
  EXPECT_THAT(refused("%s", one_number), HasSubstr("%s takes a symbol"));
  EXPECT_THAT(refused("%g", {ClipsValue{std::string("rms")}}),
              HasSubstr("%g takes a number"));
  EXPECT_THAT(refused("plain", one_number), HasSubstr("more values"));
  EXPECT_THAT(refused("%123g", one_number), HasSubstr("over two digits"));
  EXPECT_THAT(refused("%.4", one_number), HasSubstr("ends inside"));
  EXPECT_THAT(refused("%d", {ClipsValue{1e300}}), HasSubstr("range"));
}

TEST(ClipsNumber, RoundTripsThroughCLIPS) {
  ClipsEnvironment env;
  env.LoadString("(deftemplate v (slot x))", "t.clp");
  env.Reset();
  const double value = 0.1 + 0.2;
  env.AssertString("(v (x " + ClipsNumber(value) + "))");
  EXPECT_EQ(env.FactsOf("v")[0]["x"].number(), value);
  EXPECT_EQ(ClipsNumber(3.0), "3.0");
  EXPECT_EQ(ClipsString("say \"hi\""), "\"say \\\"hi\\\"\"");
}

}  // namespace
}  // namespace adaptune::engine
