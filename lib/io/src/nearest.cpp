#include "surfmap/io/nearest.hpp"

#include <algorithm>
#include <cctype>

namespace surfmap::io {

std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1] ? 1 : 0)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string nearestNames(const std::string& word, const std::vector<std::string>& names,
                         std::size_t max_distance) {
  const auto lower = [](std::string t) {
    for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return t;
  };
  const auto bare = [](const std::string& t) {
    return t.substr(std::min(t.find_first_not_of('-'), t.size()));
  };
  const std::string w = lower(word), wb = bare(w);
  // The name in other letter case ("controller.m" for controller.M) first; then a beginning of a
  // name, or a name the word begins with ("rec" for reconstruct, "--output" where the option is
  // --out), of two letters or more, which is nearer than any misspelling.
  std::vector<std::string> found;
  for (const std::string& n : names)
    if (lower(n) == w) found.push_back(n);
  if (found.empty())
    for (const std::string& n : names) {
      const std::string nb = bare(lower(n));
      const std::size_t shorter = std::min(wb.size(), nb.size());
      if (shorter >= 2 && wb != nb && (nb.rfind(wb, 0) == 0 || wb.rfind(nb, 0) == 0))
        found.push_back(n);
    }
  if (found.empty()) {
    std::size_t best = max_distance + 1;
    for (const std::string& n : names) {
      const std::size_t d = editDistance(w, lower(n));
      if (d < best) {
        best = d;
        found.assign(1, n);
      } else if (d == best && d <= max_distance) {
        found.push_back(n);
      }
    }
  }
  // A few names help; a whole section's keys would not.
  constexpr std::size_t kMost = 4;
  std::string out;
  for (std::size_t i = 0; i < found.size() && i < kMost; ++i)
    out += (i == 0 ? "" : " or ") + found[i];
  if (found.size() > kMost) out += " (and " + std::to_string(found.size() - kMost) + " more)";
  return out;
}

}  // namespace surfmap::io
