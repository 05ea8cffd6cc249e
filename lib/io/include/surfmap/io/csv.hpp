// Plain CSV tables with a header row; numbers are written with a fixed format so that the same
// run gives the same bytes.
#pragma once

#include <string>
#include <vector>

namespace surfmap::io {

class CsvTable {
 public:
  explicit CsvTable(std::vector<std::string> columns);
  // Appends a row; its size must match the header (checked).
  void addRow(const std::vector<double>& values);
  const std::vector<std::string>& columns() const { return columns_; }
  size_t rows() const { return rows_.size(); }
  const std::vector<double>& row(size_t i) const { return rows_[i]; }
  // Index of the named column, or -1.
  int columnIndex(const std::string& name) const;
  std::string str() const;

 private:
  std::vector<std::string> columns_;
  std::vector<std::vector<double>> rows_;
};

// Reads a table written by str() (or any CSV of numbers with one header row; "nan", empty fields
// and "inf" are read as such). Throws std::runtime_error naming the file and line for a missing
// or unreadable file, no header, a row with the wrong number of fields, or a field that is not a
// number.
CsvTable readCsv(const std::string& path);
// The column names of the file's header row, as readCsv reads them (a byte order mark and the
// blanks around each name dropped), without reading on; empty for a file without one.
std::vector<std::string> readCsvHeader(const std::string& path);

// One number as written in every surfmap CSV: up to 10 significant digits, "nan" for no value.
std::string formatNumber(double v);

}  // namespace surfmap::io
