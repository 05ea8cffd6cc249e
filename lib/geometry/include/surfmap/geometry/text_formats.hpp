// What every reader of a text or PLY file shares: one rule for a number in a text cell (files and
// options alike), and the sizes of PLY's scalar types (the mesh and the point readers both check a
// PLY's declared counts against its bytes).
#pragma once

#include <charconv>
#include <cstdlib>
#include <string>
#include <string_view>
#include <system_error>

namespace surfmap {

// The whole of `s` as a decimal number ("-1.5", "+2", "1e-3", ".5", "inf", "nan"). False for
// anything else: a word, an empty cell, a blank around the number, trailing characters ("1.5m"),
// or a hexadecimal number ("0x10", which strtod reads as 16 and a spreadsheet never means).
// std::from_chars rather than strtod: it takes no locale, no
// leading blanks and no hexadecimal without being asked.
inline bool parseDecimal(std::string_view s, double& v) {
  // from_chars refuses the plus sign that C's and spreadsheets' decimal numbers allow.
  if (!s.empty() && s.front() == '+') {
    s.remove_prefix(1);
    if (!s.empty() && (s.front() == '-' || s.front() == '+')) return false;
  }
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (end != s.data() + s.size()) return false;
  // A decimal beyond a double's range is still a number: rounded as strtod rounds it (1e999 to
  // inf, 1e-400 to 0), for the caller's range rule to judge; from_chars leaves it unset.
  if (ec == std::errc::result_out_of_range) v = std::strtod(std::string(s).c_str(), nullptr);
  return ec == std::errc() || ec == std::errc::result_out_of_range;
}

// Bytes of a PLY scalar type, by either of its names ("uchar" or "uint8"); 0 for an unknown one.
inline int plyTypeSize(std::string_view type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "int32" || type == "uint32" || type == "float" ||
      type == "float32")
    return 4;
  if (type == "double" || type == "float64") return 8;
  return 0;
}

}  // namespace surfmap
