#include "csp/kernel.hpp"

#include <doctest/doctest.h>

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

TEST_CASE("an ALT with no enabled guard is reported as STOP") {
  test::Net n;
  csp::Channel<int> c("c");
  auto proc = [&]() -> Process { co_await csp::pri_alt(csp::on(c.in()).when(false)); };
  n.k.spawn(n.p, proc(), "stopper");
  CHECK(deadlock_report(n.k) ==
        "deadlock at t=0.000000000 s: 1 process blocked, none can run\n"
        "  process 'stopper' on processor 'P' (low priority): ALT with no enabled guard (STOP)");
}
