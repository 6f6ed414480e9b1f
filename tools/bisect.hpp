// tools/bisect.hpp: the bisection of `sweep --critical`, apart from the runs it asks for.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

namespace tools {

/// The smallest index in [0, n) at which `success(i)` (a success rate) is below one half,
/// found by bisection, assuming it holds below some index and fails from it on. Each
/// round asks `evaluate` for a batch of indices (run together), then reads `success`.
struct Critical {
  enum class Found { at, holds_throughout, fails_at_start } found = Found::at;
  std::size_t lower = 0, upper = 0;  // success(lower) ≥ 1/2 > success(upper), upper = lower + 1
};
/// Bisects several independent axes together, one batch per round: `n` is each one's
/// length; evaluate(round) gets, per axis, the index it needs next (or none).
std::vector<Critical> bisect(const std::vector<std::size_t>& n,
                             const std::function<void(const std::vector<std::vector<std::size_t>>&)>& evaluate,
                             const std::function<double(std::size_t axis, std::size_t index)>& success);

}  // namespace tools
