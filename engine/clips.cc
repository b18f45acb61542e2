#include "engine/clips.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <unordered_set>
#include <utility>

#include "engine/quadratic_model.h"

extern "C" {
#include <clips/clips.h>
#include <clips/tmpltutl.h>
}

namespace adaptune::engine {

double ClipsValue::number() const {
  if (const auto* i = std::get_if<long long>(&v))
    return static_cast<double>(*i);
  if (const auto* d = std::get_if<double>(&v)) return *d;
  throw RuleError("a CLIPS slot holds no number where one was expected");
}

const std::string& ClipsValue::text() const {
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  throw RuleError(
      "a CLIPS slot holds no symbol or string where one was expected");
}

const std::vector<ClipsValue>& ClipsValue::list() const {
  if (const auto* l = std::get_if<std::vector<ClipsValue>>(&v)) return *l;
  throw RuleError("a CLIPS slot holds no multifield where one was expected");
}

std::vector<double> ClipsValue::numbers() const {
  std::vector<double> out;
  for (const auto& e : list()) out.push_back(e.number());
  return out;
}

const ClipsValue& ClipsFact::operator[](const std::string& slot) const {
  auto it = slots.find(slot);
  if (it == slots.end())
    throw RuleError("fact (" + template_name + ") has no slot '" + slot + "'");
  return it->second;
}

std::string ClipsNumber(double value) {
  // The shortest text that reads back as the same double.
  char buffer[40];
  const auto end = std::to_chars(buffer, buffer + sizeof(buffer), value).ptr;
  std::string s(buffer, end);
  if (s.find_first_of(".eEn") == std::string::npos)
    s += ".0";  // a float, not an integer
  return s;
}

std::string ClipsString(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

namespace {

// One directive printed with snprintf (sized first: %f of a large number is
// long).
template <typename T>
void AppendPrinted(std::string* out, const std::string& spec, T value) {
  const int n = std::snprintf(nullptr, 0, spec.c_str(), value);
  if (n <= 0) return;
  const size_t at = out->size();
  out->resize(at + static_cast<size_t>(n) + 1);
  std::snprintf(out->data() + at, static_cast<size_t>(n) + 1, spec.c_str(),
                value);
  out->resize(at + static_cast<size_t>(n));
}

}  // namespace

std::string FormatLikeClips(const std::string& format,
                            const std::vector<ClipsValue>& values) {
  auto fail = [&](const std::string& why) {
    return RuleError("the text \"" + format + "\" with " +
                     std::to_string(values.size()) + " value(s): " + why);
  };
  auto is_digit = [](char c) {
    return std::isdigit(static_cast<unsigned char>(c)) != 0;
  };
  std::string out;
  size_t next = 0;
  for (size_t i = 0; i < format.size(); ++i) {
    if (format[i] != '%') {
      out += format[i];
      continue;
    }
    if (i + 1 < format.size() && format[i + 1] == '%') {
      out += '%';
      ++i;
      continue;
    }
    if (i + 1 < format.size() &&
        (format[i + 1] == 'n' || format[i + 1] == 'r')) {
      out += format[i + 1] == 'n' ? '\n' : '\r';
      ++i;
      continue;
    }
    // %[-][width][.precision]conversion, CLIPS's form
    size_t j = i + 1;
    if (j < format.size() && format[j] == '-') ++j;
    size_t from = j;
    while (j < format.size() && is_digit(format[j])) ++j;
    bool short_enough = j - from <= 2;
    if (j < format.size() && format[j] == '.') {
      from = ++j;
      while (j < format.size() && is_digit(format[j])) ++j;
      short_enough = short_enough && j - from <= 2;
    }
    if (j >= format.size()) throw fail("it ends inside a directive");
    std::string spec = format.substr(i, j - i + 1);
    if (!short_enough)
      throw fail("the directive " + spec +
                 " has a width or precision of over two digits");
    const char conversion = format[j];
    if (std::strchr("gfeds", conversion) == nullptr || conversion == '\0')
      throw fail("the directive " + spec + " is not one of %g %f %e %d %s");
    if (next >= values.size())
      throw fail("the directive " + spec + " has no value left");
    const ClipsValue& v = values[next++];
    if (conversion == 's') {
      if (!std::holds_alternative<std::string>(v.v))
        throw fail(spec + " takes a symbol or string");
      AppendPrinted(&out, spec, v.text().c_str());
    } else if (!v.is_number()) {
      throw fail(spec + " takes a number");
    } else if (conversion == 'd') {
      spec.replace(spec.size() - 1, 1, "lld");
      long long integer = 0;
      if (const auto* i_value = std::get_if<long long>(&v.v)) {
        integer = *i_value;
      } else {
        const double x = std::get<double>(v.v);
        if (!(std::abs(x) < 9.2e18))  // NaN too
          throw fail(spec + " takes a number within the integers' range");
        integer = static_cast<long long>(x);
      }
      AppendPrinted(&out, spec, integer);
    } else {
      AppendPrinted(&out, spec, v.number());
    }
    i = j;
  }
  if (next != values.size()) throw fail("more values than directives");
  return out;
}

namespace {

// ---- The verdicts of the crash-safe check, kept (issue 19, item 6).
//
// A text that loaded cleanly in the child of one environment loads cleanly
// in any environment holding the same constructs and functions, so the
// verdict is kept under a digest of what the environment held and the text:
// in this process for every text, and as an empty file in a cache folder for
// rule files (a session's kb/*.clp) and the texts a caller asks for (a
// frame's generated rules), so the next process skips the fork and the
// second parse too. Only clean verdicts are kept; a text that failed or
// crashed is checked again every time.

// 128 bits from two FNV-1a passes with different bases, each finished by
// SplitMix64: no collision between the few texts a user has is credible.
std::string Digest(const std::string& data) {
  auto pass = [&data](uint64_t h) {
    for (unsigned char c : data) {
      h ^= c;
      h *= 0x100000001b3ULL;
    }
    h ^= data.size();
    h += 0x9e3779b97f4a7c15ULL;
    h = (h ^ (h >> 30)) * 0xbf58476d1ce4e5b9ULL;
    h = (h ^ (h >> 27)) * 0x94d049bb133111ebULL;
    return h ^ (h >> 31);
  };
  char out[33];
  std::snprintf(out, sizeof(out), "%016llx%016llx",
                static_cast<unsigned long long>(pass(0xcbf29ce484222325ULL)),
                static_cast<unsigned long long>(pass(0x84222325cbf29ce4ULL)));
  return out;
}

std::mutex verdicts_mutex;
std::unordered_set<std::string>& Verdicts() {
  static auto* verdicts = new std::unordered_set<std::string>();
  return *verdicts;
}
std::atomic<long> checks_run{0};

bool KnownClean(const std::string& key) {
  std::lock_guard<std::mutex> lock(verdicts_mutex);
  return Verdicts().count(key) != 0;
}

void RememberClean(const std::string& key) {
  std::lock_guard<std::mutex> lock(verdicts_mutex);
  if (Verdicts().size() >= 4096) Verdicts().clear();  // a fuzzer's millions
  Verdicts().insert(key);
}

// $ADAPTUNE_CACHE_DIR, else $XDG_CACHE_HOME/adaptune, else
// $HOME/.cache/adaptune, with /clips-verified; "" when ADAPTUNE_CACHE_DIR is
// "off" or no folder can be named.
std::string VerdictFolder() {
  std::string base;
  if (const char* dir = std::getenv("ADAPTUNE_CACHE_DIR")) {
    if (std::string(dir) == "off") return "";
    base = dir;
  } else if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) {
    base = std::string(xdg) + "/adaptune";
  } else if (const char* home = std::getenv("HOME"); home && *home) {
    base = std::string(home) + "/.cache/adaptune";
  }
  return base.empty() ? "" : base + "/clips-verified";
}

bool OnDisk(const std::string& key) {
  const std::string folder = VerdictFolder();
  struct stat st {};
  return !folder.empty() && stat((folder + "/" + key).c_str(), &st) == 0 &&
         S_ISREG(st.st_mode);
}

// Best effort: a folder that cannot be written only costs the next process
// the check.
void StoreOnDisk(const std::string& key) {
  const std::string folder = VerdictFolder();
  if (folder.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  const int fd =
      open((folder + "/" + key).c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (fd >= 0) close(fd);
}

}  // namespace

long ClipsEnvironment::parser_checks() { return checks_run.load(); }

void ClipsEnvironment::ForgetVerdicts() {
  std::lock_guard<std::mutex> lock(verdicts_mutex);
  Verdicts().clear();
}

namespace {

// An activation's rule and matched facts, into `out` (its buffers reused).
void ReadActivation(void* env, void* act, ClipsEnvironment::Activation* out) {
  out->rule_name = EnvGetActivationName(env, act);
  out->rule = out->rule_name;
  out->facts.clear();
  out->handles.clear();
  // The partial match holds one entry per pattern: the matched fact, or none
  // for a not-pattern (what EnvGetActivationBasisPPForm prints as f-N and *).
  const struct partialMatch* basis = static_cast<ACTIVATION*>(act)->basis;
  for (unsigned short i = 0; basis != nullptr && i < basis->bcount; ++i) {
    const struct alphaMatch* match = basis->binds[i].gm.theMatch;
    if (match == nullptr || match->matchingItem == nullptr) continue;
    if (match->matchingItem->theInfo->base.type != FACT_ADDRESS) continue;
    auto* fact = reinterpret_cast<struct fact*>(match->matchingItem);
    out->facts.push_back(fact->factIndex);
    out->handles.push_back(fact);
  }
}

}  // namespace

struct ClipsEnvironment::Impl {
  // The environment dies with its Impl, so that a ClipsEnvironment moved
  // onto another destroys the one it replaces (a defaulted move assignment).
  ~Impl() {
    if (env != nullptr) DestroyEnvironment(env);
  }
  void* env = nullptr;
  // What the environment holds, as a digest of the texts loaded and the
  // functions defined in order ("" once something else may have changed it).
  std::string contents = "clips-6.30";
  std::string errors;      // werror + wwarning since the last check
  std::string transcript;  // wtrace (watch output)
  std::string display;     // wdisplay / t
  std::string source;      // the file being loaded, for messages
  long error_line = 0;     // the line CLIPS was parsing at the first error
  bool loading = false;
  std::vector<
      std::unique_ptr<std::function<double(const std::vector<double>&)>>>
      functions;

  static Impl* Of(void* env) {
    return static_cast<Impl*>(GetEnvironmentRouterContext(env));
  }

  static int Query(void* env, const char* name) {
    (void)env;
    const std::string n = name;
    return n == WERROR || n == WWARNING || n == WTRACE || n == WDISPLAY ||
           n == "t" || n == "stdout";
  }
  static int Print(void* env, const char* name, const char* text) {
    Impl* self = Of(env);
    const std::string n = name;
    if (n == WERROR || n == WWARNING) {
      if (self->errors.empty() && self->loading)
        self->error_line = GetLineCount(env);
      self->errors += text;
    } else if (n == WTRACE) {
      self->transcript += text;
    } else {
      self->display += text;
    }
    return 1;
  }
  static int Exit(void* /*env*/, int /*code*/) { return 1; }

  // Deftemplates by name, as found (a session asks for the same few at
  // every firing); forgotten whenever constructs may have changed.
  std::vector<std::pair<std::string, void*>> templates;
  void* Template(const std::string& name) {
    for (const auto& [n, t] : templates)
      if (n == name) return t;
    void* t = EnvFindDeftemplate(env, name.c_str());
    if (t != nullptr) templates.emplace_back(name, t);
    return t;
  }

  // RunObserved's observer and what it threw (CLIPS's hooks cannot throw).
  bool hooks_added = false;
  FiringObserver* observer = nullptr;
  std::exception_ptr observer_error;
  Activation next;  // reused: its buffers keep their capacity

  template <typename Call>
  void Tell(void* env, Call call) {
    if (observer == nullptr || observer_error) return;
    try {
      call();
    } catch (...) {
      observer_error = std::current_exception();
      EnvHalt(env);
    }
  }
  bool firing = false;  // between a Before and its After
  static void BeforeFiring(void* env, void* activation) {
    auto* self = static_cast<Impl*>(GetEnvironmentContext(env));
    self->Tell(env, [&] {
      ReadActivation(env, activation, &self->next);
      self->firing = true;
      self->observer->Before(self->next);
    });
  }
  // CLIPS also calls its run functions where no rule fired (as a run ends).
  static void AfterFiring(void* env) {
    auto* self = static_cast<Impl*>(GetEnvironmentContext(env));
    if (!self->firing) return;
    self->firing = false;
    self->Tell(env, [&] { self->observer->After(); });
  }

  // Throws RuleError with what CLIPS reported, and makes the environment able
  // to run again.
  void ThrowIfErrors(const std::string& where) {
    const bool failed = !errors.empty() || GetEvaluationError(env) != 0;
    if (!failed) return;
    std::string message = errors;
    while (!message.empty() &&
           (message.back() == '\n' || message.back() == ' '))
      message.pop_back();
    errors.clear();
    SetHaltExecution(env, FALSE);
    SetEvaluationError(env, FALSE);
    throw RuleError(where + ": " +
                    (message.empty() ? "evaluation error" : message));
  }

  static double CallDouble(void* env) {
    auto* f = static_cast<std::function<double(const std::vector<double>&)>*>(
        GetEnvironmentFunctionContext(env));
    try {
      std::vector<double> args;
      const int n = EnvRtnArgCount(env);
      for (int i = 1; i <= n; ++i) args.push_back(EnvRtnDouble(env, i));
      return (*f)(args);
    } catch (const std::exception& e) {
      EnvPrintRouter(env, WERROR, "[ADAPTUNE] user function failed: ");
      EnvPrintRouter(env, WERROR, e.what());
      EnvPrintRouter(env, WERROR, "\n");
    } catch (...) {
      EnvPrintRouter(env, WERROR, "[ADAPTUNE] user function failed\n");
    }
    SetEvaluationError(env, TRUE);
    SetHaltExecution(env, TRUE);
    return 0.0;
  }

  // Every argument's numbers in order, a multifield's spread out.
  static std::vector<double> NumberArguments(void* env, const char* function) {
    std::vector<double> out;
    const int n = EnvRtnArgCount(env);
    auto number = [function](int type, void* value) {
      if (type == FLOAT) return ValueToDouble(value);
      if (type == INTEGER) return static_cast<double>(ValueToLong(value));
      throw std::invalid_argument(std::string(function) +
                                  ": every argument must be a number");
    };
    for (int i = 1; i <= n; ++i) {
      DATA_OBJECT arg;
      EnvRtnUnknown(env, i, &arg);
      if (GetType(arg) == MULTIFIELD) {
        for (long j = GetDOBegin(arg); j <= GetDOEnd(arg); ++j)
          out.push_back(number(GetMFType(GetValue(arg), j),
                               GetMFValue(GetValue(arg), j)));
      } else {
        out.push_back(number(GetType(arg), GetValue(arg)));
      }
    }
    return out;
  }

  // ---- The rules' vector arithmetic (kb/README.md, "Numerical helpers").
  // Each is what its deffunction in CLIPS computed, operation for operation,
  // so a session's decisions are the same to the bit; in C++ they cost a
  // fraction of the interpreted loops. A wrong argument is an evaluation
  // error naming the function, as CLIPS's own functions report.

  // Argument i as numbers: a multifield's fields, or one number.
  static bool Numbers(void* env,
                      int i,
                      const char* function,
                      std::vector<double>* out) {
    DATA_OBJECT arg;
    EnvRtnUnknown(env, i, &arg);
    out->clear();
    auto add = [&](int type, void* value) {
      if (type == FLOAT) {
        out->push_back(ValueToDouble(value));
      } else if (type == INTEGER) {
        out->push_back(static_cast<double>(ValueToLong(value)));
      } else {
        return false;
      }
      return true;
    };
    bool ok = true;
    if (GetType(arg) == MULTIFIELD) {
      for (long j = GetDOBegin(arg); ok && j <= GetDOEnd(arg); ++j)
        ok = add(GetMFType(GetValue(arg), j), GetMFValue(GetValue(arg), j));
    } else {
      ok = add(GetType(arg), GetValue(arg));
    }
    if (!ok) {
      Fail(env, std::string(function) + ": argument " + std::to_string(i) +
                    " must be numbers");
    }
    return ok;
  }

  static bool SameLength(void* env,
                         const char* function,
                         const std::vector<double>& a,
                         const std::vector<double>& b) {
    if (a.size() == b.size()) return true;
    Fail(env, std::string(function) + ": the vectors differ in length (" +
                  std::to_string(a.size()) + " and " +
                  std::to_string(b.size()) + ")");
    return false;
  }

  static void Fail(void* env, const std::string& why) {
    EnvPrintRouter(env, WERROR, "[ADAPTUNE] ");
    EnvPrintRouter(env, WERROR, why.c_str());
    EnvPrintRouter(env, WERROR, "\n");
    SetEvaluationError(env, TRUE);
    SetHaltExecution(env, TRUE);
  }

  // The multifield `mf` of `n` fields as a function's value.
  static void ReturnMultifield(DATA_OBJECT_PTR ret, void* mf, long n) {
    SetpType(ret, MULTIFIELD);
    SetpValue(ret, mf);
    SetpDOBegin(ret, 1);
    SetpDOEnd(ret, n);
  }

  static void ReturnNumbers(void* env,
                            DATA_OBJECT_PTR ret,
                            const std::vector<double>& values) {
    void* mf = EnvCreateMultifield(env, static_cast<long>(values.size()));
    for (size_t i = 0; i < values.size(); ++i) {
      SetMFType(mf, static_cast<long>(i + 1), FLOAT);
      SetMFValue(mf, static_cast<long>(i + 1), EnvAddDouble(env, values[i]));
    }
    ReturnMultifield(ret, mf, static_cast<long>(values.size()));
  }

  // Scratch vectors: CLIPS runs one function at a time per environment, and
  // these functions call no CLIPS code that could re-enter them.
  struct Scratch {
    std::vector<double> a, b, c, d, e;
  };
  static Scratch& Work() {
    thread_local Scratch s;
    return s;
  }

  // (vec-point-at ORIGIN$ DIRECTION$ LAMBDA) -> ORIGIN + LAMBDA DIRECTION
  static void PointAt(void* env, DATA_OBJECT_PTR ret) {
    Scratch& w = Work();
    if (!Numbers(env, 1, "vec-point-at", &w.a) ||
        !Numbers(env, 2, "vec-point-at", &w.b) ||
        !Numbers(env, 3, "vec-point-at", &w.c) ||
        !SameLength(env, "vec-point-at", w.a, w.b) || w.c.size() != 1) {
      if (!GetEvaluationError(env))
        Fail(env, "vec-point-at: LAMBDA is one number");
      EnvSetMultifieldErrorValue(env, ret);
      return;
    }
    const double lambda = w.c[0];
    // CLIPS's + sums from 0, so -0.0 + -0.0 is 0.0 there: 0.0 + o first.
    for (size_t i = 0; i < w.a.size(); ++i)
      w.a[i] = (0.0 + w.a[i]) + lambda * w.b[i];
    ReturnNumbers(env, ret, w.a);
  }

  // A number field's value as a double.
  static double Real(int type, void* value) {
    return type == INTEGER ? static_cast<double>(ValueToLong(value))
                           : ValueToDouble(value);
  }

  // A field-by-field function of two multifields of numbers of one length,
  // taken as they are (each field keeps its type): `field(mf, i, ta, va, tb,
  // vb)` sets field i of the result from field i of each. Other arguments
  // are an evaluation error naming `function`.
  template <typename Field>
  static void FieldByField(void* env,
                           const char* function,
                           DATA_OBJECT_PTR ret,
                           Field field) {
    DATA_OBJECT a, b;
    EnvRtnUnknown(env, 1, &a);
    EnvRtnUnknown(env, 2, &b);
    auto numeric = [](int type) { return type == FLOAT || type == INTEGER; };
    const long n = GetType(a) == MULTIFIELD ? GetDOLength(a) : -1;
    bool ok = n >= 0 && GetType(b) == MULTIFIELD && GetDOLength(b) == n;
    for (long i = 0; ok && i < n; ++i)
      ok = numeric(GetMFType(GetValue(a), GetDOBegin(a) + i)) &&
           numeric(GetMFType(GetValue(b), GetDOBegin(b) + i));
    if (!ok) {
      Fail(env, std::string(function) +
                    ": expects two multifields of numbers, of one length");
      EnvSetMultifieldErrorValue(env, ret);
      return;
    }
    void* mf = EnvCreateMultifield(env, n);
    for (long i = 0; i < n; ++i)
      field(mf, i + 1, GetMFType(GetValue(a), GetDOBegin(a) + i),
            GetMFValue(GetValue(a), GetDOBegin(a) + i),
            GetMFType(GetValue(b), GetDOBegin(b) + i),
            GetMFValue(GetValue(b), GetDOBegin(b) + i));
    ReturnMultifield(ret, mf, n);
  }

  // (vec-difference A$ B$) -> A - B, field by field; an integer where both
  // fields are (CLIPS's (- int int)), else a float.
  static void Difference(void* env, DATA_OBJECT_PTR ret) {
    FieldByField(
        env, "vec-difference", ret,
        [env](void* mf, long i, int ta, void* va, int tb, void* vb) {
          if (ta == INTEGER && tb == INTEGER) {
            SetMFType(mf, i, INTEGER);
            SetMFValue(mf, i,
                       EnvAddLong(env, ValueToLong(va) - ValueToLong(vb)));
          } else {
            SetMFType(mf, i, FLOAT);
            SetMFValue(mf, i, EnvAddDouble(env, Real(ta, va) - Real(tb, vb)));
          }
        });
  }

  // (vec-max-abs X$ FLOOR$) -> field by field the larger of |X_i| and
  // FLOOR_i, as CLIPS's (max FLOOR_i (abs X_i)) gives it: FLOOR_i where the
  // two are equal, each value keeping its type, and |-0.0| is -0.0 (CLIPS's
  // abs negates only what is below 0).
  static void MaxAbs(void* env, DATA_OBJECT_PTR ret) {
    FieldByField(env, "vec-max-abs", ret,
                 [env](void* mf, long i, int tx, void* vx, int tf, void* vf) {
                   const double value = Real(tx, vx);
                   const bool negative = value < 0.0;
                   if ((negative ? -value : value) > Real(tf, vf)) {
                     SetMFType(mf, i, tx);
                     if (!negative)
                       SetMFValue(mf, i, vx);
                     else if (tx == INTEGER)
                       SetMFValue(mf, i, EnvAddLong(env, -ValueToLong(vx)));
                     else
                       SetMFValue(mf, i, EnvAddDouble(env, -value));
                   } else {
                     SetMFType(mf, i, tf);
                     SetMFValue(mf, i, vf);
                   }
                 });
  }

  // (vec-all-zero V$) -> TRUE when every field is 0
  static int AllZero(void* env) {
    Scratch& w = Work();
    if (!Numbers(env, 1, "vec-all-zero", &w.a)) return FALSE;
    for (double x : w.a)
      if (x != 0.0) return FALSE;
    return TRUE;
  }

  // (vec-relative-change DLAMBDA DIRECTION$ SCALE$) -> max_i |DLAMBDA d_i| /
  // s_i
  static double RelativeChange(void* env) {
    Scratch& w = Work();
    if (!Numbers(env, 1, "vec-relative-change", &w.c) ||
        !Numbers(env, 2, "vec-relative-change", &w.a) ||
        !Numbers(env, 3, "vec-relative-change", &w.b))
      return 0.0;
    if (w.c.size() != 1 || w.b.size() < w.a.size()) {
      Fail(env,
           "vec-relative-change: expects DLAMBDA and a scale per direction");
      return 0.0;
    }
    const double dlambda = w.c[0];
    double m = 0.0;
    for (size_t i = 0; i < w.a.size(); ++i)
      m = std::max(m, std::abs(dlambda * w.a[i]) / w.b[i]);
    return m;
  }

  // (vec-clamp-lambda ORIGIN$ DIRECTION$ FROM TO LOWER$ UPPER$) -> the lambda
  // tried when TO is asked for: cut back so that no coordinate leaves the
  // bounds (the rule's guard, kb/hooke_jeeves.clp).
  static double ClampLambda(void* env) {
    Scratch& w = Work();
    if (!Numbers(env, 1, "vec-clamp-lambda", &w.a) ||
        !Numbers(env, 2, "vec-clamp-lambda", &w.b) ||
        !Numbers(env, 4, "vec-clamp-lambda", &w.c) ||
        !Numbers(env, 5, "vec-clamp-lambda", &w.d) ||
        !Numbers(env, 6, "vec-clamp-lambda", &w.e))
      return 0.0;
    if (w.c.size() != 1 || w.b.size() < w.a.size() || w.d.size() < w.a.size() ||
        w.e.size() < w.a.size()) {
      Fail(env,
           "vec-clamp-lambda: expects ORIGIN, DIRECTION, FROM, TO, LOWER and "
           "UPPER, the vectors of one length");
      return 0.0;
    }
    double lambda = w.c[0];
    for (size_t i = 0; i < w.a.size(); ++i) {
      const double d = w.b[i], x = (0.0 + w.a[i]) + lambda * d;
      if (x < w.d[i] && d != 0.0) lambda = (w.d[i] - w.a[i]) / d;
      if (x > w.e[i] && d != 0.0) lambda = (w.e[i] - w.a[i]) / d;
    }
    return lambda;
  }

  // (relative-sensitivity M0 M1 DP) -> ((M1 - M0) / M0) / DP, the relative
  // change of a metric per relative change DP of a parameter, or the symbol
  // none when M0 is 0 or the quotient is not below 1e300 in magnitude
  // (kb/hooke_jeeves.clp's sensitivity samples).
  static void RelativeSensitivity(void* env, DATA_OBJECT_PTR ret) {
    Scratch& w = Work();
    const bool numbers = Numbers(env, 1, "relative-sensitivity", &w.a) &&
                         Numbers(env, 2, "relative-sensitivity", &w.b) &&
                         Numbers(env, 3, "relative-sensitivity", &w.c) &&
                         w.a.size() == 1 && w.b.size() == 1 && w.c.size() == 1;
    if (!numbers && !GetEvaluationError(env))
      Fail(env, "relative-sensitivity: expects three numbers");
    double v;
    if (!numbers || !Sample(w.a[0], w.b[0], w.c[0], &v)) {
      SetpType(ret, SYMBOL);
      SetpValue(ret, EnvAddSymbol(env, "none"));
      return;
    }
    SetpType(ret, FLOAT);
    SetpValue(ret, EnvAddDouble(env, v));
  }

  // One metric's sample: false (no sample) when M0 is 0 or the quotient
  // ((M1 - M0) / M0) / DP is not below 1e300 in magnitude.
  static bool Sample(double m0, double m1, double dp, double* v) {
    if (m0 == 0.0) return false;
    *v = ((m1 - m0) / m0) / dp;
    return std::abs(*v) < 1.0e300;
  }

  // (coordinate-sensitivity N OLD$ NEW$ SCALE$ R0 R1 M0 M1 T0 T1)
  //   -> (RMS ME ST): a coordinate step of parameter N from OLD to NEW, its
  // relative change DP = (NEW_N - OLD_N) / OLD_N (SCALE_N in place of OLD_N
  // where that is 0), and each metric's (relative-sensitivity M0 M1 DP);
  // (none none none) when the parameter did not move.
  static void CoordinateSensitivity(void* env, DATA_OBJECT_PTR ret) {
    Scratch& w = Work();
    double x[6];
    bool ok = EnvRtnArgCount(env) == 10 &&
              Numbers(env, 1, "coordinate-sensitivity", &w.c) &&
              Numbers(env, 2, "coordinate-sensitivity", &w.a) &&
              Numbers(env, 3, "coordinate-sensitivity", &w.b) &&
              Numbers(env, 4, "coordinate-sensitivity", &w.d);
    for (int i = 0; ok && i < 6; ++i) {
      ok = Numbers(env, 5 + i, "coordinate-sensitivity", &w.e) &&
           w.e.size() == 1;
      if (ok) x[i] = w.e[0];
    }
    const bool index_ok = ok && w.c.size() == 1 && w.c[0] >= 1.0 &&
                          w.c[0] == std::floor(w.c[0]) &&
                          w.c[0] <= static_cast<double>(w.a.size()) &&
                          w.a.size() == w.b.size() && w.d.size() >= w.a.size();
    if (!index_ok) {
      if (!GetEvaluationError(env))
        Fail(env,
             "coordinate-sensitivity: expects a parameter index N, the "
             "points before and after the step and the scales (vectors of "
             "one length, N within them), then six numbers");
      EnvSetMultifieldErrorValue(env, ret);
      return;
    }
    const auto n = static_cast<size_t>(w.c[0]) - 1;
    const double p0 = w.a[n];
    const double dp = (w.b[n] - p0) / (p0 == 0.0 ? w.d[n] : p0);
    void* mf = EnvCreateMultifield(env, 3);
    for (int m = 0; m < 3; ++m) {
      double v;
      if (dp != 0.0 && Sample(x[2 * m], x[2 * m + 1], dp, &v)) {
        SetMFType(mf, m + 1, FLOAT);
        SetMFValue(mf, m + 1, EnvAddDouble(env, v));
      } else {
        SetMFType(mf, m + 1, SYMBOL);
        SetMFValue(mf, m + 1, EnvAddSymbol(env, "none"));
      }
    }
    ReturnMultifield(ret, mf, 3);
  }

  // (sensitivity-sums P) -> (N-RMS SUM-RMS ABS-RMS N-ME SUM-ME ABS-ME N-ST
  // SUM-ST ABS-ST): over the sensitivity-sample facts whose parameter is P,
  // in the order (do-for-all-facts) walks them, for each metric slot the
  // count of its numbers (an integer), their sum and the sum of their
  // magnitudes, as CLIPS's (+ SUM V) and (+ ABS (abs V)) would accumulate
  // them from 0.0; a slot that is not a number (none) is no sample
  // (kb/hooke_jeeves.clp's sensitivity table).
  static void SensitivitySums(void* env, DATA_OBJECT_PTR ret) {
    DATA_OBJECT p;
    EnvRtnUnknown(env, 1, &p);
    void* tmpl = EnvFindDeftemplate(env, "sensitivity-sample");
    if (GetType(p) != SYMBOL || tmpl == nullptr) {
      Fail(env,
           GetType(p) != SYMBOL
               ? "sensitivity-sums: expects a parameter's name"
               : "sensitivity-sums: no sensitivity-sample template is defined");
      EnvSetMultifieldErrorValue(env, ret);
      return;
    }
    long long n[3] = {0, 0, 0};
    double sum[3] = {0.0, 0.0, 0.0}, mag[3] = {0.0, 0.0, 0.0};
    static const char* const kSlots[3] = {"rms", "me", "st"};
    for (void* f = EnvGetNextFactInTemplate(env, tmpl, nullptr); f != nullptr;
         f = EnvGetNextFactInTemplate(env, tmpl, f)) {
      DATA_OBJECT v;
      if (!EnvGetFactSlot(env, f, const_cast<char*>("parameter"), &v) ||
          GetType(v) != SYMBOL || GetValue(v) != GetValue(p))
        continue;
      for (int m = 0; m < 3; ++m) {
        if (!EnvGetFactSlot(env, f, const_cast<char*>(kSlots[m]), &v)) continue;
        double x;
        if (GetType(v) == FLOAT) {
          x = ValueToDouble(GetValue(v));
        } else if (GetType(v) == INTEGER) {
          x = static_cast<double>(ValueToLong(GetValue(v)));
        } else {
          continue;
        }
        ++n[m];
        sum[m] = (0.0 + sum[m]) + x;
        mag[m] = (0.0 + mag[m]) + std::abs(x);
      }
    }
    void* mf = EnvCreateMultifield(env, 9);
    for (int m = 0; m < 3; ++m) {
      SetMFType(mf, 3 * m + 1, INTEGER);
      SetMFValue(mf, 3 * m + 1, EnvAddLong(env, n[m]));
      SetMFType(mf, 3 * m + 2, FLOAT);
      SetMFValue(mf, 3 * m + 2, EnvAddDouble(env, sum[m]));
      SetMFType(mf, 3 * m + 3, FLOAT);
      SetMFValue(mf, 3 * m + 3, EnvAddDouble(env, mag[m]));
    }
    ReturnMultifield(ret, mf, 9);
  }

  // The session's successful experiments as quadratic-model-step's DATA
  // when it is given none: every (evaluation) fact whose ok slot is TRUE, its
  // N values and then its pi, in fact order, read from the facts' fields.
  // Kept between its calls, with the index of every evaluation fact read, so
  // that a fit reads only the facts asserted since the one before (reading
  // all of them at every fit was a tenth of a long session's instructions in
  // CLIPS). A fact is never changed in place (a modify is a new fact with a
  // new index), so the facts read are those whose indices are still there
  // in the same order; from the first that is not, the rest is read again.
  // (reset) and (clear) forget it all (fact indices start again at a reset).
  struct Evaluations {
    const void* tmpl = nullptr;
    size_t n = 0;
    int ok_at = -1, values_at = -1, pi_at = -1;
    std::vector<long long> facts;  // index of each fact read, in list order
    std::vector<size_t> ends;      // data.size() once each was read
    std::vector<double> data;      // N values and PI per successful one
  } evaluations;

  static void ForgetEvaluations(void* env) {
    static_cast<Impl*>(GetEnvironmentContext(env))->evaluations = Evaluations{};
  }

  static const std::vector<double>& ReadEvaluations(void* env, size_t n) {
    Evaluations& e =
        static_cast<Impl*>(GetEnvironmentContext(env))->evaluations;
    void* tmpl = EnvFindDeftemplate(env, "evaluation");
    if (tmpl == nullptr)
      throw std::invalid_argument(
          "quadratic-model-step: without DATA it reads the evaluation facts, "
          "and no evaluation template is defined");
    if (tmpl != e.tmpl || n != e.n) {
      e = Evaluations{};
      int i = 0;
      for (const templateSlot* slot =
               static_cast<const deftemplate*>(tmpl)->slotList;
           slot != nullptr; slot = slot->next, ++i) {
        const std::string name = ValueToString(slot->slotName);
        if (name == "ok") e.ok_at = i;
        if (name == "values" && slot->multislot) e.values_at = i;
        if (name == "pi") e.pi_at = i;
      }
      if (e.ok_at < 0 || e.values_at < 0 || e.pi_at < 0)
        throw std::invalid_argument(
            "quadratic-model-step: the evaluation template needs the slots "
            "ok, pi and the multislot values");
      e.tmpl = tmpl;
      e.n = n;
    }
    // The facts read before that are still there, in order.
    size_t kept = 0;
    void* f = EnvGetNextFactInTemplate(env, tmpl, nullptr);
    while (f != nullptr && kept < e.facts.size() &&
           static_cast<const fact*>(f)->factIndex == e.facts[kept]) {
      ++kept;
      f = EnvGetNextFactInTemplate(env, tmpl, f);
    }
    e.facts.resize(kept);
    e.ends.resize(kept);
    e.data.resize(kept == 0 ? 0 : e.ends.back());
    auto number = [](const field& v) {
      if (v.type == FLOAT) return ValueToDouble(v.value);
      if (v.type == INTEGER) return static_cast<double>(ValueToLong(v.value));
      throw std::invalid_argument(
          "quadratic-model-step: an evaluation holds a value that is not a "
          "number");
    };
    void* true_symbol = EnvTrueSymbol(env);
    try {
      for (; f != nullptr; f = EnvGetNextFactInTemplate(env, tmpl, f)) {
        const fact* ef = static_cast<const fact*>(f);
        const field* fields = ef->theProposition.theFields;
        if (fields[e.ok_at].value == true_symbol) {
          const auto* values =
              static_cast<const multifield*>(fields[e.values_at].value);
          if (static_cast<size_t>(values->multifieldLength) != n)
            throw std::invalid_argument(
                "quadratic-model-step: an evaluation's values are not N "
                "numbers");
          for (size_t j = 0; j < n; ++j)
            e.data.push_back(number(values->theFields[j]));
          e.data.push_back(number(fields[e.pi_at]));
        }
        e.facts.push_back(ef->factIndex);
        e.ends.push_back(e.data.size());
      }
    } catch (...) {
      e = Evaluations{};  // a fact half read is not kept
      throw;
    }
    return e.data;
  }

  // (quadratic-model-step N RADIUS CENTER$ SCALE$ LOWER$ UPPER$ [DATA$])
  //   -> (POINT$ PREDICTED LENGTH POINTS NEAR COVERAGE THINNEST$)
  // The model strategy's numerical step (engine/quadratic_model.h): DATA is
  // the successful experiments, each N values and its PI; without it, the
  // session's successful evaluations (ReadEvaluations).
  static void CallModelStep(void* env, DATA_OBJECT_PTR ret) {
    try {
      std::vector<double> a = NumberArguments(env, "quadratic-model-step");
      const bool from_evaluations = EnvRtnArgCount(env) == 6;
      if (a.empty() || !(a[0] >= 1.0) || a[0] != std::floor(a[0]))
        throw std::invalid_argument(
            "quadratic-model-step: the first argument is the number of "
            "parameters");
      const auto n = static_cast<size_t>(a[0]);
      if (a.size() < 2 + 4 * n)
        throw std::invalid_argument(
            "quadratic-model-step: expects N, the radius, then the center, "
            "scales, lower and upper bounds (N values each) and the data");
      if (from_evaluations && a.size() != 2 + 4 * n)
        throw std::invalid_argument(
            "quadratic-model-step: the center, scales, lower and upper "
            "bounds are N values each");
      const std::vector<double> given =
          from_evaluations
              ? std::vector<double>()
              : std::vector<double>(a.begin() + 2 + 4 * n, a.end());
      const std::vector<double>& data =
          from_evaluations ? ReadEvaluations(env, n) : given;
      auto part = [&a, n](size_t k) {
        return std::vector<double>(a.begin() + 2 + k * n,
                                   a.begin() + 2 + (k + 1) * n);
      };
      const ModelStep s =
          QuadraticModelStep(part(0), a[1], part(1), part(2), part(3), data);
      std::vector<double> values = s.point;
      values.insert(values.end(),
                    {s.predicted, s.length, static_cast<double>(s.points),
                     static_cast<double>(s.near), s.coverage});
      values.insert(values.end(), s.thinnest.begin(), s.thinnest.end());
      ReturnNumbers(env, ret, values);
      return;
    } catch (const std::exception& e) {
      EnvPrintRouter(env, WERROR, "[ADAPTUNE] quadratic-model-step failed: ");
      EnvPrintRouter(env, WERROR, e.what());
      EnvPrintRouter(env, WERROR, "\n");
    }
    EnvSetMultifieldErrorValue(env, ret);
    SetEvaluationError(env, TRUE);
    SetHaltExecution(env, TRUE);
  }
};

ClipsEnvironment::ClipsEnvironment() : impl_(std::make_unique<Impl>()) {
  impl_->env = CreateEnvironment();
  if (impl_->env == nullptr)
    throw RuleError("CLIPS: cannot create an environment");
  SetEnvironmentContext(impl_->env, impl_.get());  // for the firing hooks
  if (!EnvAddResetFunction(impl_->env, "adaptune-evaluations",
                           &Impl::ForgetEvaluations, 0) ||
      !EnvAddClearFunction(impl_->env, "adaptune-evaluations",
                           &Impl::ForgetEvaluations, 0))
    throw RuleError("CLIPS: cannot register the model step's reset");
  EnvAddRouterWithContext(impl_->env, "adaptune", 40, &Impl::Query,
                          &Impl::Print, nullptr, nullptr, &Impl::Exit,
                          impl_.get());
  // adaptune's own numerical helpers, in every environment (so that a rule
  // file using one loads, is checked and is tested as it runs in a session).
  if (!EnvDefineFunction2(impl_->env, "quadratic-model-step", 'm',
                          PTIEF & Impl::CallModelStep, "adaptune_model_step",
                          nullptr))
    throw RuleError("CLIPS: cannot define quadratic-model-step");
  const bool vectors =
      EnvDefineFunction2(impl_->env, "vec-point-at", 'm', PTIEF & Impl::PointAt,
                         "adaptune_point_at", "33") &&
      EnvDefineFunction2(impl_->env, "vec-difference", 'm',
                         PTIEF & Impl::Difference, "adaptune_difference",
                         "22") &&
      EnvDefineFunction2(impl_->env, "vec-max-abs", 'm', PTIEF & Impl::MaxAbs,
                         "adaptune_max_abs", "22") &&
      EnvDefineFunction2(impl_->env, "vec-all-zero", 'b', PTIEF & Impl::AllZero,
                         "adaptune_all_zero", "11") &&
      EnvDefineFunction2(impl_->env, "vec-relative-change", 'd',
                         PTIEF & Impl::RelativeChange,
                         "adaptune_relative_change", "33") &&
      EnvDefineFunction2(impl_->env, "vec-clamp-lambda", 'd',
                         PTIEF & Impl::ClampLambda, "adaptune_clamp_lambda",
                         "66") &&
      EnvDefineFunction2(impl_->env, "relative-sensitivity", 'u',
                         PTIEF & Impl::RelativeSensitivity,
                         "adaptune_relative_sensitivity", "33n") &&
      EnvDefineFunction2(impl_->env, "coordinate-sensitivity", 'm',
                         PTIEF & Impl::CoordinateSensitivity,
                         "adaptune_coordinate_sensitivity", nullptr) &&
      EnvDefineFunction2(impl_->env, "sensitivity-sums", 'm',
                         PTIEF & Impl::SensitivitySums,
                         "adaptune_sensitivity_sums", "11w");
  if (!vectors) throw RuleError("CLIPS: cannot define the vector helpers");
}

ClipsEnvironment::~ClipsEnvironment() = default;

ClipsEnvironment::ClipsEnvironment(ClipsEnvironment&&) noexcept = default;
ClipsEnvironment& ClipsEnvironment::operator=(ClipsEnvironment&&) noexcept =
    default;

std::string ReadRuleFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw RuleError(path + ": cannot open the rule file");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void ClipsEnvironment::LoadFile(const std::string& path,
                                const std::string& display_name) {
  Load(ReadRuleFile(path), display_name.empty() ? path : display_name, true);
}

void ClipsEnvironment::LoadString(const std::string& text,
                                  const std::string& name,
                                  bool keep_verdict_on_disk) {
  Load(text, name, keep_verdict_on_disk);
}

void ClipsEnvironment::Load(const std::string& text,
                            const std::string& name,
                            bool keep_on_disk) {
  const std::string key = impl_->contents.empty()
                              ? std::string()
                              : Digest(impl_->contents + "\ntext\n" + text);
  if (!key.empty() && (KnownClean(key) || (keep_on_disk && OnDisk(key)))) {
    impl_->contents.clear();  // unknown, should the load throw
    LoadUnchecked(text, name);
    RememberClean(key);
    impl_->contents = key;
    return;
  }
  Check(text, name);
  if (!key.empty()) {
    RememberClean(key);
    if (keep_on_disk) StoreOnDisk(key);
  }
  impl_->contents.clear();
  LoadUnchecked(text, name);
  impl_->contents = key;
}

void ClipsEnvironment::Check(const std::string& text, const std::string& name) {
  ++checks_run;
  // CLIPS 6.30's parser crashes (SIGSEGV) on some malformed text (found by
  // fuzz/rule_file_fuzz; kept as
  // fuzz/corpus/rule_file/regression-clips-parser-segv.clp). So the text is
  // first parsed by a child process, in its copy of this very environment (fork
  // copies it, earlier constructs included); only text the child loaded cleanly
  // is loaded here, and a crash there is a RuleError here.
  int fds[2];
  if (pipe(fds) != 0)
    throw RuleError(name + ": cannot check the rules (pipe failed)");
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    throw RuleError(name + ": cannot check the rules (fork failed)");
  }
  if (pid == 0) {
    close(fds[0]);
    int code = 0;
    try {
      LoadUnchecked(text, name);
    } catch (const std::exception& e) {
      const std::string message = e.what();
      ssize_t ignored = write(fds[1], message.data(), message.size());
      (void)ignored;
      code = 1;
    } catch (...) {
      code = 2;
    }
    _exit(code);
  }
  close(fds[1]);
  std::string message;
  char buffer[4096];
  for (ssize_t n; (n = read(fds[0], buffer, sizeof(buffer))) != 0;) {
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    message.append(buffer, static_cast<size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status)) {
    throw RuleError(name + ": the CLIPS 6.30 parser crashed on this text (" +
                    strsignal(WTERMSIG(status)) +
                    "); check its syntax: unbalanced parentheses or a "
                    "malformed pattern are the usual cause");
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw RuleError(message.empty() ? name + ": the rules did not load"
                                    : message);
  }
}

void ClipsEnvironment::LoadUnchecked(const std::string& text,
                                     const std::string& name) {
  Impl& s = *impl_;
  s.templates.clear();
  s.errors.clear();
  s.error_line = 0;
  s.loading = true;
  // No EnvLoadFromString in 6.30: read the text through a string router.
  const std::string router = "adaptune-load";
  OpenStringSource(s.env, router.c_str(), text.c_str(), 0);
  SetLineCount(s.env, 1);
  EnvSetParsingFileName(s.env, name.c_str());
  const int ok = LoadConstructsFromLogicalName(s.env, router.c_str());
  CloseStringSource(s.env, router.c_str());
  s.loading = false;
  if (!s.errors.empty() || ok == 0) {
    const long line = s.error_line;
    s.error_line = 0;
    std::string where = name;
    if (line > 0) where += ':' + std::to_string(line);
    s.ThrowIfErrors(where);
    throw RuleError(name + ": the rules did not load");
  }
}

void ClipsEnvironment::Reset() {
  EnvReset(impl_->env);
  impl_->ThrowIfErrors("reset");
}

long long ClipsEnvironment::Run(long long limit) {
  const long long fired = EnvRun(impl_->env, limit);
  impl_->ThrowIfErrors("while running the rules");
  return fired;
}

ClipsEnvironment::Activation ClipsEnvironment::NextActivation() const {
  Activation out;
  void* act = EnvGetNextActivation(impl_->env, nullptr);
  if (act == nullptr) return out;
  ReadActivation(impl_->env, act, &out);
  return out;
}

long long ClipsEnvironment::RunObserved(long long limit,
                                        FiringObserver* observer) {
  void* env = impl_->env;
  if (!impl_->hooks_added) {
    // Registered once; they do nothing outside RunObserved.
    EnvAddBeforeRunFunctionWithContext(env, "adaptune-before-firing",
                                       &Impl::BeforeFiring, 0, impl_.get());
    EnvAddRunFunctionWithContext(env, "adaptune-after-firing",
                                 &Impl::AfterFiring, 0, impl_.get());
    impl_->hooks_added = true;
  }
  impl_->observer = observer;
  impl_->observer_error = nullptr;
  impl_->firing = false;
  const long long fired = EnvRun(env, limit);
  impl_->observer = nullptr;
  if (impl_->observer_error) {
    SetHaltExecution(env, FALSE);
    SetEvaluationError(env, FALSE);
    impl_->errors.clear();
    std::rethrow_exception(std::exchange(impl_->observer_error, nullptr));
  }
  impl_->ThrowIfErrors("while running the rules");
  return fired;
}

std::string ClipsEnvironment::FactText(void* handle) const {
  char buffer[4096];
  EnvGetFactPPForm(impl_->env, buffer, sizeof(buffer), handle);
  const char* open = std::strchr(buffer, '(');  // after the "f-N" prefix
  return open == nullptr ? std::string(buffer) : std::string(open);
}

namespace {

// CLIPS 6.30's FloatToString: %.15g, and ".0" when that shows no '.' or 'e'.
std::string ClipsFloatText(double x) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.15g", x);
  std::string text = buffer;
  if (text.find_first_of(".e") == std::string::npos) text += ".0";
  return text;
}

}  // namespace

void ClipsEnvironment::FactLog::AddValue(int type, void* value) {
  Field& f = fields_.emplace_back();
  auto text = [&](Kind kind, const char* t) {
    f.kind = kind;
    f.offset = chars_.size();
    chars_ += t;
    f.count = static_cast<uint32_t>(chars_.size() - f.offset);
  };
  switch (type) {
    case SYMBOL:
      text(Kind::kSymbol, ValueToString(value));
      break;
    case STRING:
      text(Kind::kString, ValueToString(value));
      break;
    case INTEGER:
      f.kind = Kind::kInteger;
      f.integer = ValueToLong(value);
      break;
    case FLOAT:
      f.kind = Kind::kFloat;
      f.real = ValueToDouble(value);
      break;
    default:
      text(Kind::kOther, ("<type " + std::to_string(type) + ">").c_str());
  }
}

void ClipsEnvironment::FactLog::Keep(long long index, void* handle) {
  if (!where_.emplace(index, facts_.size()).second) return;
  auto* fact = static_cast<struct fact*>(handle);
  const struct deftemplate* t = fact->whichDeftemplate;
  Fact& kept = facts_.emplace_back();
  kept.head = ValueToString(t->header.name);
  kept.ordered = t->implied;
  kept.begin = fields_.size();
  auto add_all = [this](void* multifield) {
    const long n = GetMFLength(multifield);
    for (long i = 1; i <= n; ++i)
      AddValue(GetMFType(multifield, i), GetMFValue(multifield, i));
  };
  void* proposition = &fact->theProposition;
  if (kept.ordered) {
    add_all(GetMFValue(proposition, 1));
  } else {
    long i = 1;
    for (const struct templateSlot* slot = t->slotList; slot != nullptr;
         slot = slot->next, ++i) {
      const size_t at = fields_.size();
      Field& head = fields_.emplace_back();
      head.kind = Kind::kSlot;
      head.name = ValueToString(slot->slotName);
      if (slot->multislot) {
        add_all(GetMFValue(proposition, i));
      } else {
        AddValue(GetMFType(proposition, i), GetMFValue(proposition, i));
      }
      fields_[at].count = static_cast<uint32_t>(fields_.size() - at - 1);
    }
  }
  facts_.back().end = fields_.size();
}

std::string ClipsEnvironment::FactLog::Text(long long index) const {
  const auto at = where_.find(index);
  if (at == where_.end()) return "";
  const Fact& fact = facts_[at->second];
  std::string out = "(";
  out += fact.head;
  bool in_slot = false;
  uint32_t left = 0;  // values of the open slot not yet written
  for (size_t k = fact.begin; k < fact.end; ++k) {
    const Field& f = fields_[k];
    if (f.kind == Kind::kSlot) {
      out += " (";
      out += f.name;
      in_slot = true;
      left = f.count;
    } else {
      out += ' ';
      switch (f.kind) {
        case Kind::kString:
          out += '"';  // += piecewise: GCC 12 warns on '"' + s
          out.append(chars_, f.offset, f.count);
          out += '"';
          break;
        case Kind::kInteger:
          out += std::to_string(f.integer);
          break;
        case Kind::kFloat:
          out += ClipsFloatText(f.real);
          break;
        default:
          out.append(chars_, f.offset, f.count);
      }
      if (in_slot) --left;
    }
    if (in_slot && left == 0) {
      out += ')';
      in_slot = false;
    }
  }
  return out + ")";
}

void ClipsEnvironment::FactLog::Clear() {
  fields_.clear();
  chars_.clear();
  facts_.clear();
  where_.clear();
}

std::string ClipsEnvironment::FactText(long long index) const {
  void* f = FindIndexedFact(impl_->env, index);
  return f == nullptr ? "" : FactText(f);
}

void ClipsEnvironment::AssertString(const std::string& fact) {
  void* f = EnvAssertString(impl_->env, fact.c_str());
  if (f == nullptr) {
    impl_->ThrowIfErrors("asserting " + fact);
    throw RuleError("CLIPS refused the fact " + fact);
  }
  impl_->ThrowIfErrors("asserting " + fact);
}

ClipsEnvironment::Slot ClipsEnvironment::Slot::Symbol(const char* name,
                                                      std::string text) {
  Slot s;
  s.name = name;
  s.kind = Kind::kSymbol;
  s.text = std::move(text);
  return s;
}
ClipsEnvironment::Slot ClipsEnvironment::Slot::String(const char* name,
                                                      std::string text) {
  Slot s = Symbol(name, std::move(text));
  s.kind = Kind::kString;
  return s;
}
ClipsEnvironment::Slot ClipsEnvironment::Slot::Integer(const char* name,
                                                       long long value) {
  Slot s;
  s.name = name;
  s.kind = Kind::kInteger;
  s.integer = value;
  return s;
}
ClipsEnvironment::Slot ClipsEnvironment::Slot::Float(const char* name,
                                                     double value) {
  Slot s;
  s.name = name;
  s.kind = Kind::kFloat;
  s.real = value;
  return s;
}
ClipsEnvironment::Slot ClipsEnvironment::Slot::Floats(
    const char* name, std::vector<double> values) {
  Slot s;
  s.name = name;
  s.kind = Kind::kFloats;
  s.reals = std::move(values);
  return s;
}

void ClipsEnvironment::Assert(const std::string& template_name,
                              const std::vector<Slot>& slots) {
  void* env = impl_->env;
  const std::string what = "asserting a " + template_name + " fact";
  void* tmpl = impl_->Template(template_name);
  if (tmpl == nullptr)
    throw RuleError(what + ": the rules define no such template");
  for (const Slot& slot : slots) {  // as their text would be: a symbol
    bool finite = std::isfinite(slot.real);
    for (double x : slot.reals) finite = finite && std::isfinite(x);
    if (!finite)
      throw RuleError(what + ": slot '" + slot.name +
                      "' holds a value that is not a finite number");
  }
  void* fact = EnvCreateFact(env, tmpl);
  if (fact == nullptr) throw RuleError(what + ": CLIPS could not make it");
  // The unasserted fact goes back to CLIPS; what CLIPS reported, else `why`.
  auto refuse = [&](const std::string& why) {
    ReturnFact(env, static_cast<struct fact*>(fact));
    impl_->ThrowIfErrors(what);
    throw RuleError(what + ": " + why);
  };
  for (const Slot& slot : slots) {
    DATA_OBJECT value;
    switch (slot.kind) {
      case Slot::Kind::kSymbol:
      case Slot::Kind::kString:
        SetType(value, slot.kind == Slot::Kind::kSymbol ? SYMBOL : STRING);
        SetValue(value, EnvAddSymbol(env, slot.text.c_str()));
        break;
      case Slot::Kind::kInteger:
        SetType(value, INTEGER);
        SetValue(value, EnvAddLong(env, slot.integer));
        break;
      case Slot::Kind::kFloat:
        SetType(value, FLOAT);
        SetValue(value, EnvAddDouble(env, slot.real));
        break;
      case Slot::Kind::kFloats: {
        const long n = static_cast<long>(slot.reals.size());
        void* multifield = EnvCreateMultifield(env, n);
        for (long i = 0; i < n; ++i) {
          SetMFType(multifield, i + 1, FLOAT);
          SetMFValue(multifield, i + 1,
                     EnvAddDouble(env, slot.reals[static_cast<size_t>(i)]));
        }
        SetType(value, MULTIFIELD);
        SetValue(value, multifield);
        SetDOBegin(value, 1);
        SetDOEnd(value, n);
        break;
      }
    }
    // CLIPS checks the slot's name (and a multifield for a single slot); the
    // types and allowed values are checked below.
    if (!EnvPutFactSlot(env, fact, slot.name, &value))
      refuse(std::string("CLIPS refused its slot '") + slot.name + "'");
  }
  if (!EnvAssignFactSlotDefaults(env, fact))
    refuse("CLIPS could not give its other slots defaults");
  // The slots' types and allowed values, as the parser checks a fact's text.
  const int dynamic = EnvSetDynamicConstraintChecking(env, TRUE);
  CheckTemplateFact(env, static_cast<struct fact*>(fact));
  EnvSetDynamicConstraintChecking(env, dynamic);
  if (!impl_->errors.empty() || GetEvaluationError(env) != 0)
    refuse("a slot's value is not allowed");
  if (EnvAssert(env, fact) == nullptr) {
    impl_->ThrowIfErrors(what);
    throw RuleError(what + ": CLIPS refused it");
  }
  impl_->ThrowIfErrors(what);
}

namespace {

ClipsValue FromField(int type, void* value) {
  ClipsValue out;
  switch (type) {
    case INTEGER:
      out.v = static_cast<long long>(ValueToLong(value));
      break;
    case FLOAT:
      out.v = ValueToDouble(value);
      break;
    case SYMBOL:
    case STRING:
    case INSTANCE_NAME:
      out.v = std::string(ValueToString(value));
      break;
    default:
      break;
  }
  return out;
}

}  // namespace

std::vector<ClipsFact> ClipsEnvironment::FactsOf(
    const std::string& template_name, long long after_index) const {
  void* tmpl = impl_->Template(template_name);
  if (tmpl == nullptr)
    throw RuleError("the rules define no template '" + template_name + "'");
  // A template's facts are listed in the order asserted, so indices only grow
  // along the list: the facts after `after_index` are its tail, found from the
  // end (a session reads each new request once; walking from the start made
  // that quadratic in the session's length). Most calls find none.
  const struct fact* first = static_cast<struct deftemplate*>(tmpl)->lastFact;
  if (first == nullptr || first->factIndex <= after_index) return {};
  while (first->previousTemplateFact != nullptr &&
         first->previousTemplateFact->factIndex > after_index)
    first = first->previousTemplateFact;
  // Slot by slot in the template's order, read from the fact's own fields
  // (no lookup of each slot by its name).
  const auto* t = static_cast<const struct deftemplate*>(tmpl);
  auto list = [](void* multifield) {
    std::vector<ClipsValue> values;
    const long n = GetMFLength(multifield);
    for (long i = 1; i <= n; ++i)
      values.push_back(
          FromField(GetMFType(multifield, i), GetMFValue(multifield, i)));
    ClipsValue v;
    v.v = std::move(values);
    return v;
  };
  std::vector<ClipsFact> out;
  for (const struct fact* f = first; f != nullptr; f = f->nextTemplateFact) {
    ClipsFact fact;
    fact.index = f->factIndex;
    fact.template_name = template_name;
    void* proposition = const_cast<struct multifield*>(&f->theProposition);
    if (t->implied) {
      fact.slots["implied"] = list(GetMFValue(proposition, 1));
    } else {
      long i = 1;
      for (const struct templateSlot* slot = t->slotList; slot != nullptr;
           slot = slot->next, ++i) {
        fact.slots[ValueToString(slot->slotName)] =
            slot->multislot ? list(GetMFValue(proposition, i))
                            : FromField(GetMFType(proposition, i),
                                        GetMFValue(proposition, i));
      }
    }
    out.push_back(std::move(fact));
  }
  return out;
}

bool ClipsEnvironment::EvalTrue(const std::string& expression) {
  impl_->contents.clear();  // an expression may build constructs
  impl_->templates.clear();
  DATA_OBJECT result;
  const int ok = EnvEval(impl_->env, expression.c_str(), &result);
  impl_->ThrowIfErrors("evaluating " + expression);
  if (!ok) throw RuleError("cannot evaluate " + expression);
  return !(GetType(result) == SYMBOL &&
           std::string(ValueToString(GetValue(result))) == "FALSE");
}

void ClipsEnvironment::WatchRules(bool facts) {
  EnvWatch(impl_->env, "rules");
  if (facts) EnvWatch(impl_->env, "facts");
}

const std::string& ClipsEnvironment::transcript() const {
  return impl_->transcript;
}
const std::string& ClipsEnvironment::display() const { return impl_->display; }

void ClipsEnvironment::DefineFunction(
    const std::string& name,
    std::function<double(const std::vector<double>&)> f) {
  impl_->functions.push_back(
      std::make_unique<std::function<double(const std::vector<double>&)>>(
          std::move(f)));
  // 'd': returns a double; "0*n": any number of numeric arguments.
  const int ok = EnvDefineFunction2WithContext(
      impl_->env, name.c_str(), 'd', PTIEF & Impl::CallDouble,
      "adaptune_user_function", "0*n", impl_->functions.back().get());
  if (!ok) throw RuleError("cannot define the CLIPS function " + name);
  if (!impl_->contents.empty())
    impl_->contents = Digest(impl_->contents + "\nfunction " + name);
}

}  // namespace adaptune::engine
