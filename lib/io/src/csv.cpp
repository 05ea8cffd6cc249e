#include "surfmap/io/csv.hpp"

#include <fmt/format.h>

#include <cassert>
#include <cmath>

namespace surfmap::io {

CsvTable::CsvTable(std::vector<std::string> columns) : columns_(std::move(columns)) {}

void CsvTable::addRow(const std::vector<double>& values) {
  assert(values.size() == columns_.size());
  rows_.push_back(values);
}

std::string formatNumber(double v) {
  if (std::isnan(v)) return "nan";
  return fmt::format("{:.10g}", v);
}

std::string CsvTable::str() const {
  std::string out;
  for (size_t i = 0; i < columns_.size(); ++i) out += (i ? "," : "") + columns_[i];
  out += "\n";
  for (const auto& row : rows_) {
    for (size_t i = 0; i < row.size(); ++i) {
      if (i) out += ',';
      out += formatNumber(row[i]);
    }
    out += '\n';
  }
  return out;
}

}  // namespace surfmap::io
