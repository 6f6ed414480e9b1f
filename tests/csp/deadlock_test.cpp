#include "csp/kernel.hpp"

#include <doctest/doctest.h>
#include <fmt/format.h>

#include <algorithm>
#include <memory>
#include <vector>

#include "net.hpp"

using csp::In;
using csp::Out;
using csp::Process;

namespace {
Process read_then_write(In<int> in, Out<int> out) {
  const int v = co_await in.read();
  co_await out.write(v);
}
std::string deadlock_report(csp::Kernel& k) {
  try {
    k.run();
  } catch (const csp::Deadlock& d) {
    return d.what();
  }
  return "no deadlock";
}
}  // namespace

TEST_CASE("a cycle of readers is reported with every process, its channel and the cycle") {
  test::Net n;
  csp::Channel<int> ab("ab"), ba("ba");
  n.k.spawn(n.p, read_then_write(ba.in(), ab.out()), "a");
  n.k.spawn(n.q, read_then_write(ab.in(), ba.out()).at(csp::Priority::high), "b");
  CHECK(deadlock_report(n.k) ==
        "deadlock at t=0.000000000 s: 2 processes blocked, none can run\n"
        "  process 'a' on processor 'P' (low priority): reading channel 'ba'\n"
        "  process 'b' on processor 'Q' (high priority): reading channel 'ab'\n"
        "  cycle: 'a' -> 'b' -> 'a'");
}

TEST_CASE("a process waiting on a channel nobody writes is reported, with no cycle") {
  test::Net n;
  csp::Channel<int> lonely("lonely"), x("x");
  auto proc = [&]() -> Process {
    co_await test::pause_for(2'500);
    co_await csp::pri_alt(csp::on(lonely.in()), csp::on(x.in()).when(false));
  };
  auto parent = [&]() -> Process { co_await csp::par(proc()); };
  n.k.spawn(n.p, parent(), "parent");
  CHECK(deadlock_report(n.k) ==
        "deadlock at t=0.000002500 s: 1 process blocked, none can run\n"
        "  process 'parent.0' on processor 'P' (low priority): ALT over input 'lonely'\n"
        "  (1 more waiting for their PAR branches or calls)");
}

TEST_CASE("a cycle through a process waiting on its PAR goes on through the branch") {
  // 'a' waits for its branch 'a.0', which writes to 'b'; 'b' writes to 'a' first.
  test::Net n;
  csp::Channel<int> ab("ab"), ba("ba");
  auto send = [](Out<int> out) -> Process { co_await out.write(1); };
  auto a = [&](In<int> in, Out<int> out) -> Process {
    co_await csp::par(send(out));
    (void)co_await in.read();
  };
  auto b = [&](In<int> in, Out<int> out) -> Process {
    co_await out.write(2);
    (void)co_await in.read();
  };
  n.k.spawn(n.p, a(ba.in(), ab.out()), "a");
  n.k.spawn(n.q, b(ab.in(), ba.out()), "b");
  CHECK(deadlock_report(n.k) ==
        "deadlock at t=0.000000000 s: 2 processes blocked, none can run\n"
        "  process 'b' on processor 'Q' (low priority): writing channel 'ba'\n"
        "  process 'a.0' on processor 'P' (low priority): writing channel 'ab'\n"
        "  (1 more waiting for their PAR branches or calls)\n"
        "  cycle: 'b' -> 'a' -> 'a.0' -> 'b'");
}

TEST_CASE("an ALT with no enabled guard is reported as STOP") {
  test::Net n;
  csp::Channel<int> c("c");
  auto proc = [&]() -> Process { co_await csp::pri_alt(csp::on(c.in()).when(false)); };
  n.k.spawn(n.p, proc(), "stopper");
  CHECK(deadlock_report(n.k) ==
        "deadlock at t=0.000000000 s: 1 process blocked, none can run\n"
        "  process 'stopper' on processor 'P' (low priority): ALT with no enabled guard (STOP)");
}

TEST_CASE("a deadlock of many processes lists the first 50 and counts the rest, and its cycle is capped") {
  constexpr int kN = 200'000;  // deep enough to overflow a recursive search's stack
  test::Net n;
  std::vector<std::unique_ptr<csp::Channel<int>>> ch;
  for (int i = 0; i < kN; ++i) ch.push_back(std::make_unique<csp::Channel<int>>(fmt::format("c{}", i)));
  for (int i = 0; i < kN; ++i) {
    n.k.spawn(n.p, read_then_write(ch[static_cast<std::size_t>(i)]->in(), ch[static_cast<std::size_t>((i + 1) % kN)]->out()),
              fmt::format("p{}", i));
  }
  const std::string r = deadlock_report(n.k);
  const auto lines = std::count(r.begin(), r.end(), '\n');
  CHECK(lines == 52);  // the header is line 0; 50 processes, the count, the cycle
  CHECK(r.find("\n  process 'p49' on processor 'P' (low priority): reading channel 'c49'\n  ... and 199950 more blocked\n") !=
        std::string::npos);
  CHECK(r.find("\n  cycle: 'p0' -> 'p199999' -> 'p199998' -> ") != std::string::npos);
  CHECK(r.ends_with("... (200000 processes in all) -> 'p0'"));
}

TEST_CASE("an unknown processor is named with a capped list of the known ones") {
  csp::Kernel k;
  for (int i = 0; i < 30; ++i) k.add_processor(fmt::format("n{}", i));
  CHECK(&k.processor("n29") == k.processors().back().get());
  CHECK_THROWS_WITH_AS(k.processor("x"),
                       "unknown processor 'x'; known: n0, n1, n2, n3, n4, n5, n6, n7, n8, n9, n10, n11, n12, n13, "
                       "n14, n15, n16, n17, n18, n19 and 10 more",
                       std::invalid_argument);
  CHECK_THROWS_WITH_AS(k.add_processor("n3"), "add_processor: processor 'n3' already exists", std::invalid_argument);
}

TEST_CASE("a process stuck while timers tick is followed along its waits to the cycle, in one line") {
  // 'w' writes to 'a', which reads from 'b' first, which reads from 'w' first: stuck for
  // good, while 'ticker' wakes every microsecond, so the kernel sees no deadlock.
  test::Net n;
  csp::Channel<int> wa("wa"), ba("ba"), wb("wb");
  auto w = [](Out<int> first, Out<int> then) -> Process {
    co_await first.write(1);
    co_await then.write(2);
  };
  auto a = [](In<int> first, In<int> then) -> Process {
    (void)co_await first.read();
    (void)co_await then.read();
  };
  auto ticker = []() -> Process {
    for (csp::Time t = 1'000;; t += 1'000) co_await csp::sleep_until(t);
  };
  n.k.spawn(n.p, w(wa.out(), wb.out()), "w");
  n.k.spawn(n.q, a(ba.in(), wa.in()), "a");
  n.k.spawn(n.q, read_then_write(wb.in(), ba.out()), "b");
  n.k.spawn(n.p, ticker(), "ticker");
  n.k.run_until(50'000);
  CHECK(n.k.wait_chain("w") ==
        "'w' on processor 'P' writing channel 'wa'; at its other end 'a' on processor 'Q' reading channel 'ba'; "
        "at its other end 'b' on processor 'Q' reading channel 'wb' (back on the chain: a cycle)");
  CHECK(n.k.wait_chain("ticker") == "'ticker' on processor 'P' waiting for a timer");
  CHECK(n.k.wait_chain("nobody") == "process 'nobody' has ended");
}
