// The names nearest to a mistyped one, for "did you mean" hints in error messages.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace surfmap::io {

// Levenshtein distance: how many letters to change, add or drop to turn a into b.
std::size_t editDistance(const std::string& a, const std::string& b);

// The names `word` may have meant, joined as "a or b" (in the order given, at most four named):
// those it begins or that begin it (two letters or more, leading dashes aside), else those at
// the least edit distance if that is at most max_distance; "" when none is that near. Letter case
// is ignored.
std::string nearestNames(const std::string& word, const std::vector<std::string>& names,
                         std::size_t max_distance);

}  // namespace surfmap::io
