#include "csp/kernel.hpp"

#include <doctest/doctest.h>

#include <vector>

#include "net.hpp"

using csp::Priority;
using csp::Process;
using csp::Time;

namespace {
Process work(csp::Time start, csp::Cost cost, std::vector<Time>* done) {
  co_await csp::sleep_until(start);
  co_await csp::compute(cost);
  done->push_back(co_await csp::now());
}
}  // namespace

TEST_CASE("compute takes the modelled time: ns, T800 operations and flops") {
  csp::Kernel k;
  csp::Processor& t = k.add_processor("T", test::fine_t800());
  std::vector<Time> done;
  auto proc = [&]() -> Process {
    co_await csp::compute(csp::milliseconds(1));
    done.push_back(co_await csp::now());
    co_await csp::compute(csp::ops(10));    // 10 MIPS: 1 µs
    done.push_back(co_await csp::now());
    co_await csp::compute(csp::flops(3));   // 1.5 MFLOPS: 2 µs
    done.push_back(co_await csp::now());
  };
  k.spawn(t, proc());
  k.run();
  CHECK(done == std::vector<Time>{1'000'000, 1'001'000, 1'003'000});
  CHECK(t.busy_ns(Priority::low) == 1'003'000);
}

TEST_CASE("computes on one processor take turns; on two they overlap") {
  csp::Kernel k;
  csp::Processor& a = k.add_processor("A", test::fine_t800());
  csp::Processor& b = k.add_processor("B", test::fine_t800());
  std::vector<Time> on_a, on_b;
  k.spawn(a, work(0, csp::cost_ns(1'000), &on_a));
  k.spawn(a, work(0, csp::cost_ns(1'000), &on_a));
  k.spawn(b, work(0, csp::cost_ns(1'000), &on_b));
  k.run();
  CHECK(on_a == std::vector<Time>{1'000, 2'000});
  CHECK(on_b == std::vector<Time>{1'000});
}

TEST_CASE("high priority pre-empts a low priority compute, which then resumes") {
  csp::Kernel k;
  csp::Processor& t = k.add_processor("T", test::fine_t800());
  std::vector<Time> low, high;
  k.spawn(t, work(0, csp::cost_ns(1'000'000), &low).at(Priority::low));
  k.spawn(t, work(300'000, csp::cost_ns(200'000), &high).at(Priority::high));
  k.run();
  CHECK(high == std::vector<Time>{500'000});
  CHECK(low == std::vector<Time>{1'200'000});
  CHECK(t.busy_ns(Priority::high) == 200'000);
  CHECK(t.busy_ns(Priority::low) == 1'000'000);
}

TEST_CASE("a low process made ready during a compute waits for the CPU; a high one does not") {
  csp::Kernel k;
  csp::Processor& t = k.add_processor("T", test::fine_t800());
  std::vector<Time> busy, low_woke, high_woke;
  auto waker = [](Time at, std::vector<Time>* out) -> Process {
    co_await csp::sleep_until(at);
    out->push_back(co_await csp::now());
  };
  k.spawn(t, work(0, csp::cost_ns(1'000), &busy).at(Priority::low));
  k.spawn(t, waker(400, &low_woke).at(Priority::low));
  k.spawn(t, waker(400, &high_woke).at(Priority::high));
  k.run();
  CHECK(high_woke == std::vector<Time>{400});
  CHECK(low_woke == std::vector<Time>{1'000});
  CHECK(busy == std::vector<Time>{1'000});
}
