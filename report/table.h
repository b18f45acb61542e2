#pragma once
// Aligned text tables for people (numbers right-aligned, text left-aligned).

#include <optional>
#include <string>
#include <vector>

namespace adaptune::report {

class Table {
 public:
  enum class Align { kLeft, kRight };
  explicit Table(std::vector<std::pair<std::string, Align>> columns)
      : columns_(std::move(columns)) {}
  void AddRow(std::vector<std::string> cells) {
    rows_.push_back(std::move(cells));
  }
  size_t size() const { return rows_.size(); }
  std::string Render() const;

 private:
  std::vector<std::pair<std::string, Align>> columns_;
  std::vector<std::vector<std::string>> rows_;
};

/// `text` as one line a terminal shows as it is: line breaks and tabs become
/// single spaces, other control characters (escape sequences included) are
/// written as \xNN. Every table cell goes through it.
std::string OneLine(const std::string& text);

/// A number with `digits` significant digits, or "-" when absent.
std::string FormatNumber(const std::optional<double>& value, int digits = 4);

}  // namespace adaptune::report
