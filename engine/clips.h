#pragma once
// A small C++ bridge to CLIPS 6.30. clips.h stays inside clips.cc: its macros
// (TRUE, FLOAT, GetValue, ...) and its missing extern "C" must not reach
// ordinary C++.
//
// - ClipsEnvironment owns one CLIPS environment (move-only).
// - Everything CLIPS prints to its error and warning routers is captured; a
// load that reports an error
//   throws RuleError naming the file and the line CLIPS was parsing, a run that
//   reports one throws RuleError naming the rule file, and the environment is
//   made able to run again.
// - Facts are asserted from text or slot by slot (Assert: nothing printed or
// parsed) and read back by template and slot as plain C++ values.
// - User functions are C++ callables; an exception thrown by one is caught at
// the boundary, reported
//   through CLIPS as an evaluation error, and never crosses into C code.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <variant>
#include <vector>

namespace adaptune::engine {

/// A rule file that does not load or a rule that fails at run time; the message
/// names file and line.
class RuleError : public std::runtime_error {
 public:
  explicit RuleError(const std::string& what) : std::runtime_error(what) {}
};

/// A slot value: a symbol or string (std::string), an integer, a float, or a
/// multislot of those.
struct ClipsValue {
  std::variant<std::monostate,
               long long,
               double,
               std::string,
               std::vector<ClipsValue>>
      v;
  bool is_number() const {
    return std::holds_alternative<long long>(v) ||
           std::holds_alternative<double>(v);
  }
  double number() const;  // throws RuleError unless is_number()
  const std::string& text() const;
  const std::vector<ClipsValue>& list() const;
  std::vector<double> numbers() const;  // a multislot of numbers
};

struct ClipsFact {
  long long index = 0;
  std::string template_name;
  std::map<std::string, ClipsValue> slots;
  const ClipsValue& operator[](const std::string& slot) const;
};

class ClipsEnvironment {
 public:
  ClipsEnvironment();
  ~ClipsEnvironment();
  ClipsEnvironment(ClipsEnvironment&&) noexcept;
  ClipsEnvironment& operator=(ClipsEnvironment&&) noexcept;
  ClipsEnvironment(const ClipsEnvironment&) = delete;
  ClipsEnvironment& operator=(const ClipsEnvironment&) = delete;

  /// Loads constructs from a file; `display_name` names it in errors (default:
  /// the path).
  void LoadFile(const std::string& path, const std::string& display_name = "");
  /// Loads constructs from text, named `name` in errors. The text is parsed
  /// first in a child process (a copy of this environment), because
  /// CLIPS 6.30's parser can crash on malformed input. A clean verdict is
  /// kept under a digest of the environment's constructs and functions and
  /// the text, so the same text on the same constructs is not checked again
  /// in this process; a rule file's (LoadFile) is also kept as an empty file
  /// in $ADAPTUNE_CACHE_DIR (else $XDG_CACHE_HOME/adaptune, else
  /// ~/.cache/adaptune) under clips-verified/, for the next process
  /// (ADAPTUNE_CACHE_DIR=off: none on disk). `keep_verdict_on_disk` keeps a
  /// text's verdict there too, for texts that processes load run after run
  /// (a frame's generated rules); not for arbitrary text, whose verdicts
  /// would only fill the folder.
  void LoadString(const std::string& text,
                  const std::string& name,
                  bool keep_verdict_on_disk = false);
  /// Child-process checks run by this process so far (tests, benchmarks).
  static long parser_checks();
  /// Forgets the verdicts kept in this process (tests).
  static void ForgetVerdicts();
  void Reset();
  /// Fires up to `limit` rules (-1: until the agenda is empty). Returns the
  /// number fired.
  long long Run(long long limit = -1);
  /// Asserts a fact written as CLIPS text, e.g. "(result (id 3) (pi 1.5))".
  void AssertString(const std::string& fact);
  /// One slot of a fact for Assert.
  struct Slot {
    enum class Kind { kSymbol, kString, kInteger, kFloat, kFloats };
    const char* name = "";
    Kind kind = Kind::kFloat;
    std::string text;           // kSymbol, kString
    long long integer = 0;      // kInteger
    double real = 0.0;          // kFloat
    std::vector<double> reals;  // kFloats (a multislot)
    static Slot Symbol(const char* name, std::string text);
    static Slot String(const char* name, std::string text);
    static Slot Integer(const char* name, long long value);
    static Slot Float(const char* name, double value);
    static Slot Floats(const char* name, std::vector<double> values);
  };
  /// Asserts a fact of a deftemplate slot by slot through CLIPS's C interface:
  /// the same fact as AssertString of its text (slots not given take their
  /// defaults), without printing and parsing it. A template or slot the rules
  /// do not define, or a value its slot does not allow, throws RuleError.
  void Assert(const std::string& template_name, const std::vector<Slot>& slots);
  /// Every fact of a template, oldest first; with `after_index`, only facts
  /// asserted after that one.
  std::vector<ClipsFact> FactsOf(const std::string& template_name,
                                 long long after_index = 0) const;
  /// The activation that fires next: the rule's name and the indices of the
  /// facts that matched it (not-patterns match none). Empty rule: no agenda.
  struct Activation {
    std::string rule;
    const char* rule_name = "";  // the same, CLIPS's own (valid while defined)
    std::vector<long long> facts;
    std::vector<void*> handles;  // the same facts, for Retain / FactText
  };
  /// Read from the activation's partial match itself (no text printed).
  Activation NextActivation() const;
  /// Told of every firing of RunObserved: Before with the activation about to
  /// fire (what NextActivation gives then; valid only during the call), After
  /// once its right-hand side has run. Neither may throw through CLIPS: an
  /// exception is kept, the run halted (a firing whose Before threw still
  /// runs, unobserved: CLIPS has chosen it) and the exception rethrown by
  /// RunObserved once CLIPS has returned.
  class FiringObserver {
   public:
    virtual ~FiringObserver() = default;
    virtual void Before(const Activation& next) = 0;
    virtual void After() = 0;
  };
  /// Run(limit) in one call of CLIPS's engine, `observer` told of each firing
  /// (CLIPS's before- and after-firing hooks): the same firings as Run(1) that
  /// many times with NextActivation before each, without entering and leaving
  /// the engine once per firing.
  long long RunObserved(long long limit, FiringObserver* observer);
  /// A fact as CLIPS prints it, e.g. "(window (index 3) (rms 0.1) ...)";
  /// empty when no fact has that index any more.
  std::string FactText(long long index) const;
  /// The same by handle (a fact of an Activation still asserted).
  std::string FactText(void* handle) const;
  /// Facts' contents copied out of CLIPS without printing anything, each fact
  /// once by its index, to be rendered later, when asked, exactly as CLIPS
  /// prints it (FactText): an explanation recorded at every firing costs a
  /// copy into flat buffers, not a print, nor an allocation per fact. Text
  /// needs the environment alive (names point into its templates).
  class FactLog {
   public:
    /// Copies the fact `handle` (an Activation's, or any fact still
    /// asserted) under `index`, unless a fact of that index is kept already.
    void Keep(long long index, void* handle);
    bool Has(long long index) const { return where_.count(index) != 0; }
    /// The kept fact as CLIPS prints it; "" when none has that index.
    std::string Text(long long index) const;
    size_t size() const { return facts_.size(); }
    void Clear();

   private:
    enum class Kind : unsigned char {
      kSlot,  // a template's slot: `name`, then `count` values follow
      kSymbol,
      kString,
      kOther,  // text (an address or instance: never in adaptune's facts)
      kInteger,
      kFloat,
    };
    struct Field {
      Kind kind = Kind::kOther;
      uint32_t count = 0;  // kSlot: values; text kinds: characters
      union {
        const char* name;  // kSlot: the deftemplate's own
        size_t offset;     // text kinds: into chars_
        long long integer;
        double real;
      };
    };
    struct Fact {
      const char* head =
          "";                // the template's name (an ordered fact's relation)
      bool ordered = false;  // (head value ...) rather than slots
      size_t begin = 0, end = 0;  // its fields_
    };
    void AddValue(int type, void* value);
    std::vector<Field> fields_;
    std::string chars_;
    std::vector<Fact> facts_;
    std::unordered_map<long long, size_t> where_;  // index -> facts_
  };
  /// Evaluates a CLIPS expression; true when it returns anything but the symbol
  /// FALSE.
  bool EvalTrue(const std::string& expression);
  /// Turns on `watch rules` (and facts, when asked) into transcript().
  void WatchRules(bool facts = false);
  const std::string& transcript() const;
  /// Output printed to the display router (printout t ...).
  const std::string& display() const;

  /// A user function (name number...) -> float. Exceptions are caught and
  /// reported as CLIPS errors.
  void DefineFunction(const std::string& name,
                      std::function<double(const std::vector<double>&)> f);

 private:
  void LoadUnchecked(const std::string& text, const std::string& name);
  void Load(const std::string& text,
            const std::string& name,
            bool keep_on_disk);
  void Check(const std::string& text, const std::string& name);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The text of a rule file; RuleError naming it when it cannot be read.
std::string ReadRuleFile(const std::string& path);

/// Formats a number so that CLIPS reads it back as the same float (shortest
/// round trip; inf as a large sentinel is the caller's business).
std::string ClipsNumber(double value);
/// Quotes a string for CLIPS.
std::string ClipsString(const std::string& text);

/// `format` filled with `values` as CLIPS's `(format nil format values...)`
/// prints them: `%%`, `%n`, `%r`, and directives of an optional `-`, a width
/// and a precision (each up to two digits) and one of `g f e` (a number), `d`
/// (a number, truncated to an integer) or `s` (a symbol or string). A rule can
/// leave a text to adaptune this way instead of building it in CLIPS, where
/// a firing pays for it whether the text is ever read or not. Throws RuleError
/// naming the directive for any other directive, a value of the wrong kind,
/// or more directives than values or values than directives.
std::string FormatLikeClips(const std::string& format,
                            const std::vector<ClipsValue>& values);

}  // namespace adaptune::engine
