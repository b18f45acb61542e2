#include "report/table.h"

#include <algorithm>
#include <cstdio>

namespace adaptune::report {

namespace {
// Display width: count UTF-8 code points, not bytes, so non-ASCII names line
// up.
size_t Width(const std::string& s) {
  size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}
}  // namespace

std::string OneLine(const std::string& text) {
  std::string out;
  bool space = false;  // the last character written was a space
  for (unsigned char c : text) {
    if (c == '\n' || c == '\r' || c == '\t' || c == ' ') {
      if (!space && !out.empty()) out += ' ';
      space = true;
      continue;
    }
    space = false;
    if (c < 0x20 || c == 0x7f) {
      char escaped[8];
      std::snprintf(escaped, sizeof(escaped), "\\x%02x", c);
      out += escaped;
    } else {
      out += static_cast<char>(c);
    }
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

std::string Table::Render() const {
  std::vector<std::vector<std::string>> rows;
  rows.reserve(rows_.size());
  for (const auto& row : rows_) {
    std::vector<std::string> cells;
    for (const auto& cell : row) cells.push_back(OneLine(cell));
    rows.push_back(std::move(cells));
  }
  std::vector<size_t> width(columns_.size());
  for (size_t c = 0; c < columns_.size(); ++c)
    width[c] = Width(columns_[c].first);
  for (const auto& row : rows) {
    for (size_t c = 0; c < row.size() && c < width.size(); ++c)
      width[c] = std::max(width[c], Width(row[c]));
  }
  auto line = [&](const std::vector<std::string>& cells) {
    std::string out;
    for (size_t c = 0; c < columns_.size(); ++c) {
      const std::string cell = c < cells.size() ? cells[c] : "";
      const std::string pad(width[c] - Width(cell), ' ');
      if (c > 0) out += "  ";
      out += columns_[c].second == Align::kRight
                 ? pad + cell
                 : cell + (c + 1 < columns_.size() ? pad : "");
    }
    return out + "\n";
  };
  std::vector<std::string> header;
  for (const auto& col : columns_) header.push_back(col.first);
  std::string out = line(header);
  for (const auto& row : rows) out += line(row);
  return out;
}

std::string FormatNumber(const std::optional<double>& value, int digits) {
  if (!value) return "-";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.*g", digits, *value);
  return buffer;
}

}  // namespace adaptune::report
