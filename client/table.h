// The one table helper of the commands' text output (runs, summary, compare, ...): columns
// aligned to their widest cell, numbers right-aligned, and the same table as CSV (RFC 4180) for
// --csv. Cells are text the caller made printable (client/printable.h); CSV quotes what needs it.
#pragma once

#include <algorithm>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/dataset/eval_json.h"

namespace cdkf::client {

// A CSV cell that a spreadsheet would run as a formula (it starts with =, +, -, @, a tab or a
// carriage return: a run name or tag such as "=HYPERLINK(...)") gets a leading apostrophe, which
// spreadsheets show as text (OWASP's advice); a number such as -1.5 or +7.36, and a lone "-"
// (no value), stay as they are.
inline std::string NeutralizedCsvCell(const std::string& cell) {
  if (cell.size() < 2 ||
      std::string_view("=+-@\t\r").find(cell.front()) == std::string_view::npos) {
    return cell;
  }
  char* end = nullptr;
  (void)std::strtod(cell.c_str(), &end);
  if (end == cell.c_str() + cell.size() && cell.find_first_of("\t\r") == std::string::npos) {
    return cell;  // a number
  }
  return "'" + cell;
}

class Table {
 public:
  struct Column {
    std::string heading;
    bool left = false;  // text columns; numbers are right-aligned
  };
  explicit Table(std::vector<Column> columns) : columns_(std::move(columns)) {}

  // A row of as many cells as columns (missing cells print empty).
  void Add(std::vector<std::string> cells) { rows_.push_back(std::move(cells)); }
  bool empty() const { return rows_.empty(); }

  void Print(std::ostream& out, const std::string& indent = "") const {
    std::vector<size_t> width(columns_.size());
    for (size_t c = 0; c < columns_.size(); ++c) {
      width[c] = columns_[c].heading.size();
      for (const auto& row : rows_)
        if (c < row.size()) width[c] = std::max(width[c], row[c].size());
    }
    auto line = [&](auto cell_of) {
      std::string text = indent;
      for (size_t c = 0; c < columns_.size(); ++c) {
        const std::string cell = cell_of(c);
        const std::string pad(width[c] - std::min(width[c], cell.size()), ' ');
        if (c > 0) text += "  ";
        text += columns_[c].left ? cell + (c + 1 < columns_.size() ? pad : "") : pad + cell;
      }
      out << text << "\n";
    };
    line([&](size_t c) { return columns_[c].heading; });
    for (const auto& row : rows_) line([&](size_t c) { return c < row.size() ? row[c] : ""; });
  }

  void PrintCsv(std::ostream& out) const {
    auto field = [](const std::string& cell) {
      const std::string v = NeutralizedCsvCell(cell);
      if (v.find_first_of(",\"\r\n") == std::string::npos) return v;
      std::string q = "\"";
      for (const char ch : v) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
      return q + "\"";
    };
    for (size_t c = 0; c < columns_.size(); ++c)
      out << (c > 0 ? "," : "") << field(columns_[c].heading);
    out << "\r\n";
    for (const auto& row : rows_) {
      for (size_t c = 0; c < columns_.size(); ++c)
        out << (c > 0 ? "," : "") << field(c < row.size() ? row[c] : "");
      out << "\r\n";
    }
  }

  void Print(std::ostream& out, bool csv) const {
    if (csv) {
      PrintCsv(out);
    } else {
      Print(out);
    }
  }

 private:
  std::vector<Column> columns_;
  std::vector<std::vector<std::string>> rows_;
};

// A metric as every table prints it: a percentage with two decimals, a count as an integer,
// "n/a" for null or missing.
inline std::string FormatMetric(const nlohmann::json& v, const dataset::MetricInfo& m) {
  if (!v.is_number()) return "n/a";
  if (!m.percent) return std::to_string(v.get<int64_t>());
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v.get<double>());
  return buf;
}

// The metrics columns of a table (kSummaryMetrics' labels), and a block's cells under them.
inline std::vector<Table::Column> MetricColumns() {
  std::vector<Table::Column> c;
  for (const dataset::MetricInfo& m : dataset::kSummaryMetrics) c.push_back({m.label});
  return c;
}
inline std::vector<std::string> MetricCells(const nlohmann::json& block) {
  std::vector<std::string> cells;
  for (const dataset::MetricInfo& m : dataset::kSummaryMetrics) {
    const auto it = block.is_object() ? block.find(m.key) : block.end();
    cells.push_back(block.is_object() && it != block.end() ? FormatMetric(*it, m) : "n/a");
  }
  return cells;
}

}  // namespace cdkf::client
