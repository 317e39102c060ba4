#include "core/registry.h"

#include <algorithm>
#include <cctype>

namespace smarl::core {

int edit_distance(const std::string& a, const std::string& b) {
  std::vector<int> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    int diagonal = row[0];
    row[0] = static_cast<int>(i);
    for (size_t j = 1; j <= b.size(); ++j) {
      const int above = row[j];
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string unknown_id_message(const std::string& kind, const std::string& id,
                               const std::vector<std::string>& known) {
  std::string message = "unknown " + kind + " id '" + id + "'";
  if (known.empty()) return message + "; none are registered";
  const std::string* nearest = &known.front();
  int best = edit_distance(id, known.front());
  for (const auto& candidate : known) {
    const int d = edit_distance(id, candidate);
    if (d < best) best = d, nearest = &candidate;
  }
  if (best <= std::max<int>(2, static_cast<int>(id.size()) / 3)) {
    message += "; did you mean '" + *nearest + "'?";
  }
  message += " known: ";
  for (size_t i = 0; i < known.size(); ++i) message += (i ? ", " : "") + known[i];
  return message;
}

}  // namespace smarl::core
