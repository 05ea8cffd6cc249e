#include "surfmap/io/csv.hpp"

#include <fmt/format.h>

#include <cassert>
#include <cmath>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string_view>

#include "surfmap/geometry/text_formats.hpp"

namespace surfmap::io {

CsvTable::CsvTable(std::vector<std::string> columns) : columns_(std::move(columns)) {}

void CsvTable::addRow(const std::vector<double>& values) {
  assert(values.size() == columns_.size());
  rows_.push_back(values);
}

int CsvTable::columnIndex(const std::string& name) const {
  for (size_t i = 0; i < columns_.size(); ++i)
    if (columns_[i] == name) return static_cast<int>(i);
  return -1;
}

namespace {

std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> fields(1);
  for (char c : line) {
    if (c == ',')
      fields.emplace_back();
    else if (c != '\r')
      fields.back() += c;
  }
  return fields;
}

// The header line's column names, as the columns are looked up by.
std::vector<std::string> headerNames(std::string line) {
  // A spreadsheet's UTF-8 export starts with a byte order mark, which would be the first
  // column's name ("\xEF\xBB\xBFt_s", shown as "has no column t_s").
  if (line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
  std::vector<std::string> names = splitFields(line);
  // Without the spaces a hand-made header puts around them.
  for (std::string& name : names) {
    const auto first = name.find_first_not_of(" \t");
    const auto last = name.find_last_not_of(" \t");
    name = first == std::string::npos ? std::string() : name.substr(first, last - first + 1);
  }
  return names;
}

bool blankHeader(const std::string& line) {
  return line.find_first_not_of(" \r") == std::string::npos;
}

}  // namespace

std::vector<std::string> readCsvHeader(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!in || !std::getline(in, line) || blankHeader(line)) return {};
  return headerNames(line);
}

CsvTable readCsv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read '" + path + "': no such file or not readable");
  std::string line;
  if (!std::getline(in, line) || blankHeader(line))
    throw std::runtime_error("'" + path + "' is empty: a CSV needs a header row");
  std::vector<std::string> names = headerNames(line);
  for (size_t i = 0; i < names.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (!names[i].empty() && names[i] == names[j])
        throw std::runtime_error("'" + path + "': the header names column '" + names[i] +
                                 "' twice (columns " + std::to_string(j + 1) + " and " +
                                 std::to_string(i + 1) + "): keep one");
  CsvTable table(std::move(names));
  const size_t n = table.columns().size();
  std::vector<double> row(n);
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> fields = splitFields(line);
    const auto where = [&] { return "'" + path + "' line " + std::to_string(number); };
    if (fields.size() != n)
      throw std::runtime_error(where() + ": " + std::to_string(fields.size()) +
                               " fields, the header has " + std::to_string(n));
    for (size_t i = 0; i < n; ++i) {
      // Blanks around a cell ("1, 2, 3") are a writer's layout, not part of the number.
      std::string_view f = fields[i];
      while (!f.empty() && (f.front() == ' ' || f.front() == '\t')) f.remove_prefix(1);
      while (!f.empty() && (f.back() == ' ' || f.back() == '\t')) f.remove_suffix(1);
      if (f.empty() || f == "nan" || f == "NaN") {
        row[i] = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      if (!parseDecimal(f, row[i]))
        throw std::runtime_error(where() + ": column " + table.columns()[i] + ": '" +
                                 std::string(f) + "' is not a number");
    }
    table.addRow(row);
  }
  return table;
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
