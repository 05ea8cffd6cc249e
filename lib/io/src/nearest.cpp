#include "surfmap/io/nearest.hpp"

#include <algorithm>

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
  std::string best;
  std::size_t best_distance = max_distance + 1;
  for (const std::string& n : names) {
    const std::size_t d = editDistance(word, n);
    if (d < best_distance) {
      best_distance = d;
      best = n;
    } else if (d == best_distance && d <= max_distance) {
      best += " or " + n;
    }
  }
  return best;
}

}  // namespace surfmap::io
