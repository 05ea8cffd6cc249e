// Reading a decimal number from a text cell: one rule for every file and option surfmap reads.
#pragma once

#include <charconv>
#include <string_view>
#include <system_error>

namespace surfmap {

// The whole of `s` as a decimal number ("-1.5", "+2", "1e-3", ".5", "inf", "nan"). False for
// anything else: a word, an empty cell, a blank around the number, trailing characters ("1.5m"),
// a hexadecimal number ("0x10", which strtod reads as 16 and a spreadsheet never means), or a
// value beyond a double's range. std::from_chars rather than strtod: it takes no locale, no
// leading blanks and no hexadecimal without being asked.
inline bool parseDecimal(std::string_view s, double& v) {
  // from_chars refuses the plus sign that C's and spreadsheets' decimal numbers allow.
  if (!s.empty() && s.front() == '+') {
    s.remove_prefix(1);
    if (!s.empty() && (s.front() == '-' || s.front() == '+')) return false;
  }
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size();
}

}  // namespace surfmap
