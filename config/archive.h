#pragma once
// One visitor per config struct (Drake's Serialize(Archive*)): a struct lists
// its fields once, with a line of documentation each, and every archive (strict
// TOML reader, commented TOML writer, ...) walks it.
//
//   struct Reference {
//     double omega = 2.0;
//     void Serialize(Archive* a) { a->Visit("omega", &omega, "natural
//     frequency, rad/s"); }
//   };

#include <functional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "config/tuning.h"

namespace adaptune::config {

/// Bad user input in a config file: names the file, line and key. The CLI exits
/// with status 2.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& what) : std::runtime_error(what) {}
};

/// What a key holds in the file being read (a reader's answer; a writer says
/// kAbsent): lets a Serialize accept a number or an array for the same key,
/// or tell an old file's form from the current one.
enum class NodeKind {
  kAbsent,
  kNumber,
  kString,
  kBoolean,
  kTable,
  kArray,          // of numbers (or empty)
  kArrayOfArrays,  // of arrays (a matrix as rows)
  kArrayOfTables,
  kOther,
};

class Archive {
 public:
  virtual ~Archive() = default;
  virtual bool is_reader() const = 0;
  /// The kind of `key` in the current table of the file being read.
  virtual NodeKind KindOf(const char* key) const = 0;

  virtual void Visit(const char* key, double* value, const char* doc) = 0;
  virtual void Visit(const char* key, int* value, const char* doc) = 0;
  virtual void Visit(const char* key, bool* value, const char* doc) = 0;
  virtual void Visit(const char* key, std::string* value, const char* doc) = 0;
  virtual void Visit(const char* key,
                     std::vector<double>* value,
                     const char* doc) = 0;
  virtual void Visit(const char* key,
                     std::vector<std::string>* value,
                     const char* doc) = 0;
  /// A matrix written as an array of rows, each an array of numbers (rows may
  /// differ in length here; the Serialize checks the shape it needs).
  virtual void Visit(const char* key,
                     std::vector<std::vector<double>>* rows,
                     const char* doc) = 0;
  /// One tuned parameter: `key = VALUE` (its starting value) or `key =
  /// {initial = V, lower = L, upper = U, scale = S}` (config/tuning.h). Keys
  /// absent in a file keep their values; the declaration is checked
  /// (CheckParameter) and an error names the key.
  virtual void VisitParameter(const char* key,
                              double* initial,
                              ParameterLimits* limits,
                              const char* doc) = 0;
  /// A table [key] of user-named tuned parameters (an external evaluator's),
  /// in file order, each read as VisitParameter reads one, from no limits.
  /// Absent in a file, the value is kept.
  virtual void VisitParameters(const char* key,
                               std::vector<TunedParameter>* value,
                               const char* doc) = 0;

  /// A nested table [key]; absent in a file, the struct keeps its defaults.
  template <class S>
  void VisitTable(const char* key, S* value, const char* doc) {
    if (BeginTable(key, doc)) value->Serialize(this);
    EndTable();
  }

  /// An array of tables [[key]]; present in a file, it replaces the default
  /// elements.
  template <class S>
  void VisitArray(const char* key,
                  std::vector<S>* values,
                  const std::function<void(Archive*, S*)>& visit,
                  const char* doc) {
    const int n = BeginArray(key, static_cast<int>(values->size()), doc);
    if (n >= 0) {
      if (is_reader()) values->assign(n, S{});
      for (int i = 0; i < n; ++i) {
        BeginElement(i);
        visit(this, &(*values)[i]);
        EndElement();
      }
    }
    EndArray();
  }

  /// Throws ConfigError naming the key (and its file and line, where the
  /// archive knows them).
  [[noreturn]] virtual void Fail(const std::string& key,
                                 const std::string& message) const = 0;

 protected:
  virtual bool BeginTable(const char* key,
                          const char* doc) = 0;  // false: nothing to visit
  virtual void EndTable() = 0;
  virtual int BeginArray(const char* key,
                         int size,
                         const char* doc) = 0;  // -1: absent
  virtual void BeginElement(int index) = 0;
  virtual void EndElement() = 0;
  virtual void EndArray() = 0;
};

/// Reads `text` (named `source` in messages) strictly into `value`: unknown
/// keys, wrong types and malformed TOML throw ConfigError with
/// source:line:column and the key.
void ReadToml(const std::string& text,
              const std::string& source,
              const std::function<void(Archive*)>& serialize);
/// Reads the file at `path`; a missing or unreadable file throws ConfigError
/// naming it.
void ReadTomlFile(const std::string& path,
                  const std::function<void(Archive*)>& serialize);
/// True when `text` is TOML with `key` at its top level (a table, an inline
/// table or a value); false for anything else, malformed TOML included.
bool HasTopLevelKey(const std::string& text,
                    const std::string& source,
                    const std::string& key);
/// Writes the struct as commented TOML (fields in visit order, docs as
/// comments).
/// `omit` names tables (dotted paths, e.g. "parameters") to leave out of the
/// text.
std::string WriteToml(const std::function<void(Archive*)>& serialize,
                      const std::set<std::string>& omit = {});

}  // namespace adaptune::config
