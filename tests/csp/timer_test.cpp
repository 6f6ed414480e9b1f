#include "csp/kernel.hpp"

#include <doctest/doctest.h>

#include <vector>

#include "net.hpp"

using csp::Process;
using csp::Time;

TEST_CASE("a sleeping process wakes at exactly its time") {
  test::Net n;
  std::vector<Time> woke;
  auto sleeper = [&]() -> Process {
    for (Time t : {Time{1'234}, Time{1'234}, Time{99'999}}) {
      co_await csp::sleep_until(t);
      woke.push_back(co_await csp::now());
    }
  };
  n.k.spawn(n.p, sleeper());
  n.k.run();
  CHECK(woke == std::vector<Time>{1'234, 1'234, 99'999});  // a time already past does not wait
}

TEST_CASE("a T800 TIMER ticks every microsecond at high priority and every 64 at low") {
  csp::Kernel k;
  csp::Processor& t = k.add_processor("T", csp::ProcessorKind::t800());
  std::vector<Time> high, low;
  auto sleeper = [](std::vector<Time>* out) -> Process {
    co_await csp::sleep_until(100'500);
    out->push_back(co_await csp::now());
    co_await csp::sleep_until(130'000);
    out->push_back(co_await csp::now());
  };
  k.spawn(t, sleeper(&high).at(csp::Priority::high));
  k.spawn(t, sleeper(&low).at(csp::Priority::low));
  k.run();
  CHECK(high == std::vector<Time>{101'000, 130'000});
  CHECK(low == std::vector<Time>{128'000, 192'000});
}

TEST_CASE("run_until stops at its time with processes still running") {
  test::Net n;
  int ticks = 0;
  auto ticker = [&]() -> Process {
    for (Time t = 0;; t += 100) {
      co_await csp::sleep_until(t);
      ++ticks;
    }
  };
  n.k.spawn(n.p, ticker());
  CHECK(n.k.run_until(1'050) == csp::Kernel::Stop::time_limit);
  CHECK(n.k.now() == 1'050);
  CHECK(ticks == 11);
  CHECK(n.k.run_until(2'000) == csp::Kernel::Stop::time_limit);
  CHECK(ticks == 21);
}

TEST_CASE("each process has its own random stream, fixed by the seed and its name") {
  auto draw = [](std::uint64_t seed, bool reversed) {
    csp::Kernel k(seed);
    csp::Processor& p = k.add_processor("P", csp::ProcessorKind::host());
    std::vector<std::uint64_t> a, b;
    auto proc = [](std::vector<std::uint64_t>* out) -> Process {
      for (int i = 0; i < 3; ++i) out->push_back(csp::rng()());
      co_return;
    };
    if (reversed) {
      k.spawn(p, proc(&b), "b");
      k.spawn(p, proc(&a), "a");
    } else {
      k.spawn(p, proc(&a), "a");
      k.spawn(p, proc(&b), "b");
    }
    k.run();
    return std::pair{a, b};
  };
  const auto one = draw(7, false);
  CHECK(one == draw(7, true));   // start order does not matter
  CHECK(one.first != one.second);
  CHECK(one != draw(8, false));
}
