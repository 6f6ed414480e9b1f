// tests/csp/net.hpp: a kernel with named processors, for the runtime's tests.
#pragma once

#include "csp/csp.hpp"

namespace test {

/// A kernel with processor "P" (1 ns ticks) and, for tests that need two, "Q".
struct Net {
  csp::Kernel k{42};
  csp::Processor& p = k.add_processor("P", csp::ProcessorKind::host());
  csp::Processor& q = k.add_processor("Q", csp::ProcessorKind::host());
};

/// A T800's speed and links with TIMERs that tick every nanosecond, so that times read back exactly.
inline csp::ProcessorKind fine_t800() {
  csp::ProcessorKind k = csp::ProcessorKind::t800();
  k.tick_high_ns = k.tick_low_ns = 1;
  return k;
}

/// Sleeps for `d` of the running process's time.
inline csp::Process pause_for(csp::Time d) {
  const csp::Time t = co_await csp::now();
  co_await csp::sleep_until(t + d);
}

}  // namespace test
