// csp/internal.hpp: small helpers shared by the runtime's own .cpp files (not installed API).
#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <string>
#include <string_view>

#include "csp/kernel.hpp"

namespace csp {

#define CSP_CHECK(cond) \
  do {                  \
    if (!(cond)) [[unlikely]] ::csp::detail::broken_invariant(__FILE__, __LINE__, #cond); \
  } while (0)

inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

inline std::uint64_t fnv1a(std::string_view s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

/// Trace lanes of links start here, above every process id.
inline constexpr std::uint64_t kLinkLaneBase = 1ull << 40;

inline std::string format_time(Time t) { return fmt::format("{:.9f} s", seconds(t)); }

inline const char* priority_name(Priority p) { return p == Priority::high ? "high" : "low"; }

}  // namespace csp
