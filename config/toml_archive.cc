#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <tuple>

#include "config/archive.h"
#include "config/toml.h"

namespace adaptune::config {
namespace {

std::string Join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

// Strict reader: every key of a table must be one the struct visits.
class TomlReader final : public Archive {
 public:
  TomlReader(const toml::table& root, std::string source)
      : source_(std::move(source)) {
    frames_.push_back({&root, "", {}});
  }
  bool is_reader() const override { return true; }

  void Visit(const char* key, double* value, const char* /*doc*/) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    if (auto f = node->value<double>();
        f && (node->is_floating_point() || node->is_integer())) {
      *value = *f;
    } else {
      TypeError(key, *node, "a number");
    }
  }
  void Visit(const char* key, int* value, const char* /*doc*/) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    if (!node->is_integer()) TypeError(key, *node, "an integer");
    const int64_t v = *node->value<int64_t>();
    if (v < INT32_MIN || v > INT32_MAX)
      Fail(key, "is out of the integer range");
    *value = static_cast<int>(v);
  }
  void Visit(const char* key, bool* value, const char* /*doc*/) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    if (!node->is_boolean()) TypeError(key, *node, "true or false");
    *value = *node->value<bool>();
  }
  void Visit(const char* key,
             std::string* value,
             const char* /*doc*/) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    if (!node->is_string()) TypeError(key, *node, "a string");
    *value = *node->value<std::string>();
  }
  void Visit(const char* key,
             std::vector<double>* value,
             const char* /*doc*/) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    const toml::array* array = node->as_array();
    if (array == nullptr) TypeError(key, *node, "an array of numbers");
    std::vector<double> out;
    for (const auto& element : *array) {
      if (!(element.is_floating_point() || element.is_integer())) {
        TypeError(key, element, "an array of numbers");
      }
      out.push_back(*element.value<double>());
    }
    *value = std::move(out);
  }
  void Visit(const char* key,
             std::vector<std::string>* value,
             const char* /*doc*/) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    const toml::array* array = node->as_array();
    if (array == nullptr) TypeError(key, *node, "an array of strings");
    std::vector<std::string> out;
    for (const auto& element : *array) {
      if (!element.is_string()) TypeError(key, element, "an array of strings");
      out.push_back(*element.value<std::string>());
    }
    *value = std::move(out);
  }

  NodeKind KindOf(const char* key) const override {
    const Frame& f = frames_.back();
    const toml::node* node = f.table != nullptr ? f.table->get(key) : nullptr;
    if (node == nullptr) return NodeKind::kAbsent;
    if (node->is_floating_point() || node->is_integer())
      return NodeKind::kNumber;
    if (node->is_string()) return NodeKind::kString;
    if (node->is_boolean()) return NodeKind::kBoolean;
    if (node->is_table()) return NodeKind::kTable;
    if (const toml::array* a = node->as_array()) {
      if (!a->empty() && a->is_array_of_tables())
        return NodeKind::kArrayOfTables;
      if (!a->empty() && (*a)[0].is_array()) return NodeKind::kArrayOfArrays;
      return NodeKind::kArray;
    }
    return NodeKind::kOther;
  }

  void Visit(const char* key,
             std::vector<std::vector<double>>* rows,
             const char* /*doc*/) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    const toml::array* array = node->as_array();
    if (array == nullptr)
      TypeError(key, *node, "an array of rows, each an array of numbers");
    std::vector<std::vector<double>> out;
    for (const auto& row : *array) {
      const toml::array* r = row.as_array();
      if (r == nullptr)
        TypeError(key, row, "an array of rows, each an array of numbers");
      std::vector<double> values;
      for (const auto& element : *r) {
        if (!(element.is_floating_point() || element.is_integer()))
          TypeError(key, element, "an array of rows of numbers");
        values.push_back(*element.value<double>());
      }
      out.push_back(std::move(values));
    }
    *rows = std::move(out);
  }

  void VisitParameter(const char* key,
                      double* initial,
                      ParameterLimits* limits,
                      const char* /*doc*/) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    ReadParameter(*node, Join(frames_.back().path, key), initial, limits);
  }

  void VisitParameters(const char* key,
                       std::vector<TunedParameter>* value,
                       const char* /*doc*/) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    const toml::table* table = node->as_table();
    if (table == nullptr) TypeError(key, *node, "a table of parameters");
    // toml++ iterates keys in sorted order; the file's order is the order of
    // their lines.
    std::vector<std::tuple<uint32_t, uint32_t, TunedParameter>> entries;
    for (const auto& [k, v] : *table) {
      TunedParameter p;
      p.name = std::string(k.str());
      ReadParameter(v, Join(Join(frames_.back().path, key), p.name), &p.initial,
                    &p.limits);
      entries.emplace_back(v.source().begin.line, v.source().begin.column,
                           std::move(p));
    }
    std::sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) {
      return std::tie(std::get<0>(a), std::get<1>(a)) <
             std::tie(std::get<0>(b), std::get<1>(b));
    });
    value->clear();
    for (auto& entry : entries) value->push_back(std::move(std::get<2>(entry)));
  }

  // A value out of range is reported after an unknown key of the same table:
  // `comand = ".."` is a misspelt key, not a missing command. Serialize
  // functions visit a table's plain keys before they check any value; its
  // sub-tables may come after the checks, so they are left to EndTable.
  [[noreturn]] void Fail(const std::string& key,
                         const std::string& message) const override {
    CheckUnknownKeys(/*plain_keys_only=*/true);
    const Frame& f = frames_.back();
    // A dotted key ("controller.sample_period") names a value in a sub-table.
    const toml::node* node = f.table == nullptr ? nullptr
                             : key.find('.') == std::string::npos
                                 ? f.table->get(key)
                                 : f.table->at_path(key).node();
    throw ConfigError(Where(node != nullptr      ? node->source()
                            : f.table != nullptr ? f.table->source()
                                                 : toml::source_region{}) +
                      "key '" + Join(f.path, key) + "' " + message);
  }

  void CheckUnknownKeys(bool plain_keys_only = false) const {
    const Frame& f = frames_.back();
    if (f.table == nullptr) return;
    for (const auto& [k, v] : *f.table) {
      const std::string key(k.str());
      if (f.known.count(key) != 0) continue;
      if (plain_keys_only &&
          (v.is_table() ||
           (v.is_array() && v.as_array()->is_array_of_tables())))
        continue;
      std::string known;
      for (const auto& name : f.known)
        known += (known.empty() ? "" : ", ") + name;
      throw ConfigError(Where(v.source()) + "unknown key '" +
                        Join(f.path, key) + "'" +
                        (known.empty() ? std::string()
                                       : " (expected one of: " + known + ")"));
    }
  }

 protected:
  bool BeginTable(const char* key, const char* /*doc*/) override {
    const toml::node* node = Find(key);
    const toml::table* table = nullptr;
    if (node != nullptr) {
      table = node->as_table();
      if (table == nullptr) TypeError(key, *node, "a table");
    }
    frames_.push_back({table, Join(frames_.back().path, key), {}});
    return table != nullptr;
  }
  void EndTable() override {
    CheckUnknownKeys();
    frames_.pop_back();
  }
  int BeginArray(const char* key, int /*size*/, const char* /*doc*/) override {
    const toml::node* node = Find(key);
    array_ = nullptr;
    array_path_ = Join(frames_.back().path, key);
    if (node == nullptr) return -1;
    array_ = node->as_array();
    if (array_ == nullptr || !array_->is_array_of_tables()) {
      TypeError(key, *node, "an array of tables ([[" + array_path_ + "]])");
    }
    arrays_.emplace_back(array_, array_path_);
    return static_cast<int>(array_->size());
  }
  void BeginElement(int index) override {
    const auto& [array, path] = arrays_.back();
    frames_.push_back({array->get(static_cast<size_t>(index))->as_table(),
                       path + "[" + std::to_string(index + 1) + "]",
                       {}});
  }
  void EndElement() override { EndTable(); }
  void EndArray() override {
    if (array_ != nullptr && !arrays_.empty()) arrays_.pop_back();
    array_ = nullptr;
  }

 private:
  struct Frame {
    const toml::table* table;  // null: the table is absent, keep defaults
    std::string path;
    std::set<std::string> known;
  };

  // A parameter as a number (its start) or an inline table with initial and
  // optional lower, upper and scale; `path` is its dotted key for messages.
  void ReadParameter(const toml::node& node,
                     const std::string& path,
                     double* initial,
                     ParameterLimits* limits) const {
    auto number = [&](const toml::node& n, const std::string& where) {
      if (!(n.is_floating_point() || n.is_integer())) {
        std::ostringstream found;
        found << n.type();
        throw ConfigError(Where(n.source()) + "key '" + where +
                          "' must be a number, found " + found.str());
      }
      return *n.value<double>();
    };
    double start = *initial;
    ParameterLimits declared = *limits;
    if (const toml::table* t = node.as_table()) {
      const toml::node* init = nullptr;
      for (const auto& [k, v] : *t) {
        const std::string sub(k.str());
        if (sub == "initial") {
          init = &v;
          start = number(v, path + ".initial");
        } else if (sub == "lower") {
          declared.lower = number(v, path + ".lower");
        } else if (sub == "upper") {
          declared.upper = number(v, path + ".upper");
        } else if (sub == "scale") {
          declared.scale = number(v, path + ".scale");
          if (!(declared.scale > 0.0) || !std::isfinite(declared.scale))
            throw ConfigError(Where(v.source()) + "key '" + path +
                              ".scale' must be a positive number");
        } else {
          throw ConfigError(Where(v.source()) + "unknown key '" + path + "." +
                            sub +
                            "' (expected one of: initial, lower, upper, "
                            "scale)");
        }
      }
      if (init == nullptr) {
        throw ConfigError(Where(node.source()) + "key '" + path +
                          ".initial' is missing (a parameter table needs "
                          "its starting value)");
      }
    } else {
      start = number(node, path);
    }
    const std::string why = CheckParameter(start, declared);
    if (!why.empty())
      throw ConfigError(Where(node.source()) + "key '" + path + "': " + why);
    *initial = start;
    *limits = declared;
  }

  const toml::node* Find(const char* key) {
    Frame& f = frames_.back();
    f.known.insert(key);
    return f.table != nullptr ? f.table->get(key) : nullptr;
  }
  std::string Where(const toml::source_region& region) const {
    std::ostringstream out;
    out << source_;
    if (region.begin.line > 0)
      out << ":" << region.begin.line << ":" << region.begin.column;
    out << ": ";
    return out.str();
  }
  [[noreturn]] void TypeError(const char* key,
                              const toml::node& node,
                              const std::string& expected) const {
    std::ostringstream found;
    found << node.type();
    throw ConfigError(Where(node.source()) + "key '" +
                      Join(frames_.back().path, key) + "' must be " + expected +
                      ", found " + found.str());
  }

  std::string source_;
  std::vector<Frame> frames_;
  std::vector<std::pair<const toml::array*, std::string>> arrays_;
  const toml::array* array_ = nullptr;
  std::string array_path_;
};

std::string FormatDouble(double v) {
  char buffer[64];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), v);
  std::string text(buffer, end);
  if (text.find_first_of(".eEn") == std::string::npos)
    text += ".0";  // keep it a TOML float
  return text;
}

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// `V`, or `{initial = V, lower = L, upper = U, scale = S}` with the finite
// bounds and a declared scale only.
std::string ParameterText(double initial, const ParameterLimits& limits) {
  if (!std::isfinite(limits.lower) && !std::isfinite(limits.upper) &&
      limits.scale == 0.0)
    return FormatDouble(initial);
  std::string text = "{initial = " + FormatDouble(initial);
  if (std::isfinite(limits.lower))
    text += ", lower = " + FormatDouble(limits.lower);
  if (std::isfinite(limits.upper))
    text += ", upper = " + FormatDouble(limits.upper);
  if (limits.scale != 0.0) text += ", scale = " + FormatDouble(limits.scale);
  return text + "}";
}

// Commented writer: keeps the visit order; a table's scalars are printed before
// its sub-tables, as TOML requires.
class TomlWriter final : public Archive {
 public:
  struct Node {
    std::string path;
    std::string doc;
    bool is_array_element = false;
    std::vector<std::string> lines;
    std::vector<std::unique_ptr<Node>> children;
  };

  explicit TomlWriter(std::set<std::string> omit) : omit_(std::move(omit)) {
    stack_.push_back(&root_);
  }
  bool is_reader() const override { return false; }

  void Visit(const char* key, double* value, const char* doc) override {
    Line(key, FormatDouble(*value), doc);
  }
  void Visit(const char* key, int* value, const char* doc) override {
    Line(key, std::to_string(*value), doc);
  }
  void Visit(const char* key, bool* value, const char* doc) override {
    Line(key, *value ? "true" : "false", doc);
  }
  void Visit(const char* key, std::string* value, const char* doc) override {
    Line(key, Quote(*value), doc);
  }
  void Visit(const char* key,
             std::vector<double>* value,
             const char* doc) override {
    std::string text = "[";
    for (size_t i = 0; i < value->size(); ++i)
      text += (i ? ", " : "") + FormatDouble((*value)[i]);
    Line(key, text + "]", doc);
  }
  void Visit(const char* key,
             std::vector<std::string>* value,
             const char* doc) override {
    std::string text = "[";
    for (size_t i = 0; i < value->size(); ++i) {
      if (i > 0) text += ", ";
      text += Quote((*value)[i]);
    }
    Line(key, text + "]", doc);
  }
  NodeKind KindOf(const char* /*key*/) const override {
    return NodeKind::kAbsent;
  }
  void Visit(const char* key,
             std::vector<std::vector<double>>* rows,
             const char* doc) override {
    std::string text = "[";
    for (size_t i = 0; i < rows->size(); ++i) {
      text += i ? ", [" : "[";
      for (size_t j = 0; j < (*rows)[i].size(); ++j)
        text += (j ? ", " : "") + FormatDouble((*rows)[i][j]);
      text += "]";
    }
    Line(key, text + "]", doc);
  }
  void VisitParameter(const char* key,
                      double* initial,
                      ParameterLimits* limits,
                      const char* doc) override {
    Line(key, ParameterText(*initial, *limits), doc);
  }
  void VisitParameters(const char* key,
                       std::vector<TunedParameter>* value,
                       const char* doc) override {
    if (Omitted(key)) return;
    Push(key, doc, false);
    for (const auto& p : *value)
      Line(p.name.c_str(), ParameterText(p.initial, p.limits), "");
    stack_.pop_back();
  }
  [[noreturn]] void Fail(const std::string& key,
                         const std::string& message) const override {
    throw ConfigError("key '" + Join(stack_.back()->path, key) + "' " +
                      message);
  }

  std::string Text() const {
    std::string out;
    Print(root_, &out);
    return out;
  }

 protected:
  bool BeginTable(const char* key, const char* doc) override {
    if (Omitted(key)) {
      stack_.push_back(
          &discarded_);  // popped by EndTable; nothing is visited inside
      return false;
    }
    Push(key, doc, false);
    return true;
  }
  void EndTable() override { stack_.pop_back(); }
  int BeginArray(const char* key, int size, const char* doc) override {
    // A stack: an element may hold arrays of its own ([[a.b]] inside [[a]]).
    arrays_.emplace_back(Join(stack_.back()->path, key), doc);
    return size;
  }
  void BeginElement(int index) override {
    auto node = std::make_unique<Node>();
    node->path = arrays_.back().first;
    node->doc = index == 0 ? arrays_.back().second : "";
    node->is_array_element = true;
    Node* raw = node.get();
    stack_.back()->children.push_back(std::move(node));
    stack_.push_back(raw);
  }
  void EndElement() override { stack_.pop_back(); }
  void EndArray() override { arrays_.pop_back(); }

 private:
  void Line(const char* key, const std::string& value, const char* doc) {
    std::string line = std::string(key) + " = " + value;
    if (doc != nullptr && *doc != '\0') {
      if (line.size() < 28) line.resize(28, ' ');
      line += "  # " + std::string(doc);
    }
    stack_.back()->lines.push_back(line);
  }
  void Push(const char* key, const char* doc, bool element) {
    auto node = std::make_unique<Node>();
    node->path = Join(stack_.back()->path, key);
    node->doc = doc != nullptr ? doc : "";
    node->is_array_element = element;
    Node* raw = node.get();
    stack_.back()->children.push_back(std::move(node));
    stack_.push_back(raw);
  }
  static void Print(const Node& node, std::string* out) {
    if (!node.path.empty()) {
      *out += "\n";
      if (!node.doc.empty()) *out += "# " + node.doc + "\n";
      *out += node.is_array_element ? "[[" + node.path + "]]\n"
                                    : "[" + node.path + "]\n";
    }
    for (const auto& line : node.lines) *out += line + "\n";
    for (const auto& child : node.children) Print(*child, out);
  }

  bool Omitted(const char* key) const {
    return omit_.count(Join(stack_.back()->path, key)) != 0;
  }

  std::set<std::string> omit_;  // tables (by dotted path) left out of the text
  Node root_;
  Node discarded_;
  std::vector<Node*> stack_;
  std::vector<std::pair<std::string, const char*>> arrays_;  // path, doc
};

}  // namespace

void ReadToml(const std::string& text,
              const std::string& source,
              const std::function<void(Archive*)>& serialize) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream out;
    out << source << ":" << e.source().begin.line << ":"
        << e.source().begin.column << ": " << e.description();
    throw ConfigError(out.str());
  }
  TomlReader reader(root, source);
  serialize(&reader);
  reader.CheckUnknownKeys();
}

void ReadTomlFile(const std::string& path,
                  const std::function<void(Archive*)>& serialize) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ConfigError(path + ": is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open the file for reading");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": read error");
  ReadToml(text.str(), path, serialize);
}

bool HasTopLevelKey(const std::string& text,
                    const std::string& source,
                    const std::string& key) {
  try {
    const toml::table root = toml::parse(text, source);
    return root.contains(key);
  } catch (const toml::parse_error&) {
    return false;
  }
}

std::string WriteToml(const std::function<void(Archive*)>& serialize,
                      const std::set<std::string>& omit) {
  TomlWriter writer(omit);
  serialize(&writer);
  return writer.Text();
}

}  // namespace adaptune::config
