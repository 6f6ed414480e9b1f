// tools/bisect.cpp: several bisections at once, one batch of evaluations per round, so
// that a sweep runs every combination's next point together (--jobs of them at a time).
#include "bisect.hpp"

namespace tools {

std::vector<Critical> bisect(const std::vector<std::size_t>& n,
                             const std::function<void(const std::vector<std::vector<std::size_t>>&)>& evaluate,
                             const std::function<double(std::size_t, std::size_t)>& success) {
  std::vector<Critical> out(n.size());
  std::vector<bool> open(n.size(), true);
  // Round one: both ends of every axis.
  std::vector<std::vector<std::size_t>> need(n.size());
  for (std::size_t a = 0; a < n.size(); ++a) {
    need[a] = n[a] > 1 ? std::vector<std::size_t>{0, n[a] - 1} : std::vector<std::size_t>{0};
  }
  evaluate(need);
  for (std::size_t a = 0; a < n.size(); ++a) {
    out[a].upper = n[a] - 1;
    if (success(a, 0) < 0.5) {
      out[a] = {Critical::Found::fails_at_start, 0, 0};
      open[a] = false;
    } else if (success(a, n[a] - 1) >= 0.5) {
      out[a] = {Critical::Found::holds_throughout, n[a] - 1, n[a] - 1};
      open[a] = false;
    }
  }
  for (;;) {
    bool any = false;
    for (std::size_t a = 0; a < n.size(); ++a) {
      need[a].clear();
      if (open[a] && out[a].upper - out[a].lower > 1) {
        need[a].push_back((out[a].lower + out[a].upper) / 2);
        any = true;
      }
    }
    if (!any) break;
    evaluate(need);
    for (std::size_t a = 0; a < n.size(); ++a) {
      if (need[a].empty()) continue;
      (success(a, need[a][0]) >= 0.5 ? out[a].lower : out[a].upper) = need[a][0];
    }
  }
  return out;
}

}  // namespace tools
