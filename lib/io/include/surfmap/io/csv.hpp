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
  std::string str() const;

 private:
  std::vector<std::string> columns_;
  std::vector<std::vector<double>> rows_;
};

// One number as written in every surfmap CSV: up to 10 significant digits, "nan" for no value.
std::string formatNumber(double v);

}  // namespace surfmap::io
