// Suggestions for a mistyped name (a subcommand, a preset): the nearest of the known names.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

namespace cdkf::client {

// The Levenshtein distance between a and b (insertions, deletions, substitutions).
inline size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

// The known name nearest to `typed`: within 2 edits (1 for names of up to 4 characters), or one
// that `typed` is a prefix of; "" when none is near (the first of equals wins).
inline std::string Nearest(const std::string& typed, const std::vector<std::string>& known) {
  std::string best;
  size_t best_distance = typed.size() <= 4 ? 2 : 3;
  for (const std::string& k : known) {
    size_t d = EditDistance(typed, k);
    if (d >= best_distance && !typed.empty() && k.rfind(typed, 0) == 0) d = best_distance - 1;
    if (d < best_distance) {
      best = k;
      best_distance = d;
    }
  }
  return best;
}

}  // namespace cdkf::client
