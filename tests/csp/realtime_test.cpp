#include "csp/realtime.hpp"

#include <doctest/doctest.h>

#include <chrono>
#include <thread>

#include "net.hpp"

using csp::Process;

// These check behaviour on the wall clock, not its precision: bounds are generous,
// and speed is measured by benchmarks (docs/benchmarks.md), never here.

TEST_CASE("on the wall clock a sleeping process wakes no earlier than asked") {
  test::Net n;
  const auto start = std::chrono::steady_clock::now();  // before the clock: its time 0
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  csp::Time woke = -1;
  auto sleeper = [&]() -> Process {
    co_await csp::sleep_until(csp::milliseconds(20));
    woke = co_await csp::now();
  };
  n.k.spawn(n.p, sleeper());
  CHECK(n.k.run() == csp::Kernel::Stop::completed);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  CHECK(woke >= csp::milliseconds(20));
  CHECK(elapsed >= std::chrono::milliseconds(20));
  CHECK(elapsed < std::chrono::seconds(5));
  CHECK(clock.waits() >= 1);
}

TEST_CASE("on the wall clock work posted from another thread wakes a waiting network") {
  test::Net n;
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  csp::Channel<int> c("from outside");
  bool ended_by_poison = false;
  auto reader = [&]() -> Process {
    try {
      (void)co_await c.in().read();
    } catch (const csp::Poisoned&) {
      ended_by_poison = true;
    }
  };
  n.k.spawn(n.p, reader(), "reader");
  std::thread other([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    n.k.post([&] { c.out().poison(); });  // runs on the kernel's thread
  });
  // Nothing is scheduled: the kernel sleeps until the post wakes it (no deadlock
  // report on the wall clock, since another thread may still post).
  CHECK(n.k.run_until(csp::from_seconds(10)) == csp::Kernel::Stop::completed);
  other.join();
  CHECK(ended_by_poison);
}

TEST_CASE("on the wall clock request_stop from another thread ends the run") {
  test::Net n;
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  auto ticker = [&]() -> Process {
    for (csp::Time t = 0;; t += csp::milliseconds(1)) co_await csp::sleep_until(t);
  };
  n.k.spawn(n.p, ticker());
  std::thread other([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    n.k.request_stop();
  });
  CHECK(n.k.run_until(csp::from_seconds(10)) == csp::Kernel::Stop::stopped);
  other.join();
  CHECK(n.k.now() >= csp::milliseconds(50));
  CHECK(n.k.now() < csp::from_seconds(10));
}
