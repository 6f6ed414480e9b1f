// csp/time.hpp: virtual and wall time as integer nanoseconds, and the conversions.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

namespace csp {

/// A point in a processor's time, or a duration, in integer nanoseconds.
using Time = std::int64_t;

/// A time later than every event: "no deadline".
inline constexpr Time kNever = std::numeric_limits<Time>::max();

/// Nanoseconds in `n` microseconds.
constexpr Time microseconds(std::int64_t n) { return n * 1'000; }
/// Nanoseconds in `n` milliseconds.
constexpr Time milliseconds(std::int64_t n) { return n * 1'000'000; }
/// `ns` rounded to the nearest integer, halves away from zero, as std::llround does;
/// inline, because time conversions sit on the kernel's hot paths.
constexpr Time round_ns(double ns) { return static_cast<Time>(ns < 0 ? ns - 0.5 : ns + 0.5); }
/// Nanoseconds in `s` seconds, rounded to the nearest nanosecond.
constexpr Time from_seconds(double s) { return round_ns(s * 1e9); }
/// The time `t` in seconds.
constexpr double seconds(Time t) { return static_cast<double>(t) * 1e-9; }

}  // namespace csp
