// Channels between kernels on different threads (csp/threads.hpp), on the wall clock.
// Named "on the wall clock ..." so that CI runs them under ThreadSanitizer.
#include "csp/threads.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

#include "csp/alt.hpp"
#include "csp/channel.hpp"
#include "csp/link.hpp"

using csp::Process;

// (Coroutine lambdas are named: a temporary closure would die before its coroutine.)

namespace {
struct Pair {
  csp::Kernel a, b;
  csp::Processor& pa = a.add_processor("A");
  csp::Processor& pb = b.add_processor("B");
};
}  // namespace

TEST_CASE("on the wall clock a channel between threads delivers every value, in order") {
  Pair n;
  csp::Channel<std::vector<int>> c("A->B");
  c.set_kernels(&n.a, &n.b);
  REQUIRE(c.crosses_kernels());
  std::vector<int> got;
  auto proc1 = [&]() -> Process {
    for (int i = 0; i < 200; ++i) {
      std::vector<int> v{i, i * i};  // (g++ 12: no braced lists across co_await)
      co_await c.out().write(std::move(v));
    }
  };
  n.a.spawn(n.pa, proc1());
  auto proc2 = [&]() -> Process {
    for (int i = 0; i < 200; ++i) {
      const auto v = co_await c.in().read();
      CHECK(v.size() == 2);
      got.push_back(v[0]);
      CHECK(v[1] == v[0] * v[0]);
    }
  };
  n.b.spawn(n.pb, proc2());
  csp::KernelThreads threads({&n.a, &n.b});
  threads.start(csp::from_seconds(20));
  threads.join();
  REQUIRE(got.size() == 200);
  for (int i = 0; i < 200; ++i) CHECK(got[static_cast<std::size_t>(i)] == i);
  CHECK(n.a.live_processes() == 0);
  CHECK(n.b.live_processes() == 0);
}

TEST_CASE("on the wall clock a channel between threads keeps its link's timing") {
  Pair n;
  csp::LinkParams lp;
  lp.latency_ns = csp::milliseconds(3);  // each way
  csp::Link& link = n.a.connect(n.pa, 0, n.pb, 0, lp);
  csp::Channel<int> c("A->B", &link);
  c.set_kernels(&n.a, &n.b);
  csp::Time sent = 0, arrived = 0, write_returned = 0;
  auto proc3 = [&]() -> Process {
    sent = co_await csp::now();
    co_await c.out().write(7);
    write_returned = co_await csp::now();
  };
  n.a.spawn(n.pa, proc3().at(csp::Priority::high));
  auto proc4 = [&]() -> Process {
    CHECK(co_await c.in().read() == 7);
    arrived = co_await csp::now();
  };
  n.b.spawn(n.pb, proc4().at(csp::Priority::high));
  csp::KernelThreads threads({&n.a, &n.b});
  threads.start(csp::from_seconds(20));
  threads.join();
  // No earlier than the model says (later is the machine's lateness, not checked).
  CHECK(arrived - sent >= csp::milliseconds(3));
  CHECK(write_returned - sent >= csp::milliseconds(6));  // there and the acknowledgement back
  CHECK(link.messages(0) == 1);
}

TEST_CASE("on the wall clock a pipelined link between threads runs its writer ahead by its window, in order") {
  Pair n;
  csp::LinkParams lp;
  lp.latency_ns = csp::milliseconds(5);
  lp.mode = csp::LinkMode::pipelined;
  lp.window = 4;
  csp::Link& link = n.a.connect(n.pa, 0, n.pb, 0, lp);
  csp::Channel<int> c("A->B", &link);
  c.set_kernels(&n.a, &n.b);
  constexpr int kN = 40;
  std::atomic<int> written{0};
  std::vector<int> got;
  int most_ahead = 0;
  csp::Time first_write = -1, last_write = 0, first_read = 0;
  auto writer = [&]() -> Process {
    for (int i = 0; i < kN; ++i) {
      co_await c.out().write(i);
      written.fetch_add(1);
      if (first_write < 0) first_write = co_await csp::now();
    }
    last_write = co_await csp::now();
  };
  auto reader = [&]() -> Process {
    for (int i = 0; i < kN; ++i) {
      got.push_back(co_await c.in().read());
      if (i == 0) first_read = co_await csp::now();
      // The writer is never more than the window ahead of what was taken.
      most_ahead = std::max(most_ahead, written.load() - (i + 1));
    }
  };
  n.a.spawn(n.pa, writer().at(csp::Priority::high));
  n.b.spawn(n.pb, reader().at(csp::Priority::high));
  csp::KernelThreads threads({&n.a, &n.b});
  threads.start(csp::from_seconds(20));
  threads.join();
  REQUIRE(got.size() == kN);
  for (int i = 0; i < kN; ++i) CHECK(got[static_cast<std::size_t>(i)] == i);
  CHECK(most_ahead <= 4);
  // The first write returned when its message had left, not after the 5 ms there and back.
  CHECK(first_write < first_read);
  // Ten windows of four, each no sooner than a latency after the one before.
  CHECK(last_write >= 9 * csp::milliseconds(5));
  CHECK(link.busy_ns(1) == 0);  // no acknowledgement on the line
  CHECK(n.a.live_processes() == 0);
  CHECK(n.b.live_processes() == 0);
}

TEST_CASE("on the wall clock poison on a pipelined link between threads completes what left and fails a writer waiting for room") {
  Pair n;
  csp::LinkParams lp;
  lp.latency_ns = csp::milliseconds(200);
  lp.mode = csp::LinkMode::pipelined;
  lp.window = 2;
  csp::Link& link = n.a.connect(n.pa, 0, n.pb, 0, lp);
  csp::Channel<int> c("A->B", &link);
  c.set_kernels(&n.a, &n.b);
  int written = 0;
  bool writer_poisoned = false, reader_poisoned = false;
  auto writer = [&]() -> Process {
    try {
      for (int i = 0; i < 3; ++i) {
        co_await c.out().write(i);
        ++written;
      }
    } catch (const csp::Poisoned&) {
      writer_poisoned = true;
    }
  };
  auto reader = [&]() -> Process {
    co_await csp::sleep_until(csp::milliseconds(20));  // two on their way, the third waiting for room
    c.in().poison();
    try {
      (void)co_await c.in().read();
    } catch (const csp::Poisoned&) {
      reader_poisoned = true;
    }
  };
  n.a.spawn(n.pa, writer().at(csp::Priority::high));
  n.b.spawn(n.pb, reader().at(csp::Priority::high));
  csp::KernelThreads threads({&n.a, &n.b});
  threads.start(csp::from_seconds(20));
  threads.join();
  CHECK(written == 2);
  CHECK(writer_poisoned);
  CHECK(reader_poisoned);
  CHECK(n.a.live_processes() == 0);
  CHECK(n.b.live_processes() == 0);
}

TEST_CASE("on the wall clock an ALT on one thread takes input from writers on others") {
  Pair n;
  csp::Kernel c3;
  csp::Processor& pc = c3.add_processor("C");
  csp::Channel<int> from_a("A->B"), from_c("C->B");
  from_a.set_kernels(&n.a, &n.b);
  from_c.set_kernels(&c3, &n.b);
  int sum = 0, count = 0;
  auto proc5 = [&]() -> Process {
    for (int i = 0; i < 50; ++i) co_await from_a.out().write(1);
  };
  n.a.spawn(n.pa, proc5());
  auto proc6 = [&]() -> Process {
    for (int i = 0; i < 50; ++i) co_await from_c.out().write(100);
  };
  c3.spawn(pc, proc6());
  auto proc7 = [&]() -> Process {
    while (count < 100) {
      co_await csp::alt(csp::on(from_a.in(), [&](int v) { sum += v; }), csp::on(from_c.in(), [&](int v) { sum += v; }));
      ++count;
    }
  };
  n.b.spawn(n.pb, proc7());
  csp::KernelThreads threads({&n.a, &n.b, &c3});
  threads.start(csp::from_seconds(20));
  threads.join();
  CHECK(count == 100);
  CHECK(sum == 50 * 1 + 50 * 100);
}

TEST_CASE("on the wall clock poison crosses threads and ends both sides") {
  Pair n;
  csp::Channel<int> c("A->B");
  c.set_kernels(&n.a, &n.b);
  bool writer_poisoned = false;
  int read = 0, written = 0;
  auto proc8 = [&]() -> Process {
    try {
      for (;;) {
        co_await c.out().write(1);
        ++written;
      }
    } catch (const csp::Poisoned&) {
      writer_poisoned = true;
    }
  };
  n.a.spawn(n.pa, proc8());
  auto proc9 = [&]() -> Process {
    for (int i = 0; i < 10; ++i) read += co_await c.in().read();
    c.in().poison();
  };
  n.b.spawn(n.pb, proc9());
  csp::KernelThreads threads({&n.a, &n.b});
  threads.start(csp::from_seconds(20));
  threads.join();
  CHECK(read == 10);
  CHECK(written == 10);  // each value read was a completed write; only the next one failed
  CHECK(writer_poisoned);
  CHECK(n.a.live_processes() == 0);
}

TEST_CASE("on the wall clock poison taken as an answer crosses threads: every delivered write is true") {
  Pair n;
  csp::Channel<int> c("A->B");
  c.set_kernels(&n.a, &n.b);
  int read = 0, written = 0, refused = 0;
  auto writer = [&]() -> Process {
    while (co_await c.out().write_unless_poisoned(1)) ++written;
    ++refused;
  };
  n.a.spawn(n.pa, writer());
  auto reader = [&]() -> Process {
    for (int i = 0; i < 10; ++i) read += *co_await c.in().read_unless_poisoned();
    c.in().poison();
    if (!co_await c.in().read_unless_poisoned()) ++read;
  };
  n.b.spawn(n.pb, reader());
  csp::KernelThreads threads({&n.a, &n.b});
  threads.start(csp::from_seconds(20));
  threads.join();
  CHECK(read == 11);
  CHECK(written == 10);
  CHECK(refused == 1);
  CHECK(n.a.live_processes() == 0);
  CHECK(n.b.live_processes() == 0);
}

TEST_CASE("on the wall clock a process failing on one thread stops every thread and is reported") {
  Pair n;
  auto proc10 = []() -> Process {
    co_await csp::sleep_until(csp::milliseconds(5));
    throw std::runtime_error("sensor on fire");
  };
  n.a.spawn(n.pa, proc10(), "failing");
  auto proc11 = []() -> Process {
    for (csp::Time t = 0;; t += csp::milliseconds(1)) co_await csp::sleep_until(t);
  };
  n.b.spawn(n.pb, proc11(), "ticker");
  csp::KernelThreads threads({&n.a, &n.b});
  threads.start(csp::from_seconds(20));
  std::string what;
  try {
    threads.join();
  } catch (const csp::ProcessFailed& e) {
    what = e.what();
  }
  CHECK(what.find("sensor on fire") != std::string::npos);
  CHECK(n.b.now() < csp::from_seconds(20));
}

TEST_CASE("a channel between kernels refuses output guards, naming the channel") {
  Pair n;
  csp::Channel<int> c("A->B");
  c.set_kernels(&n.a, &n.b);
  std::string what;
  auto proc12 = [&]() -> Process {
    try {
      co_await csp::alt(csp::send(c.out(), 1));
    } catch (const std::logic_error& e) {
      what = e.what();
    }
  };
  n.a.spawn(n.pa, proc12());
  n.a.run();
  CHECK(what.find("'A->B'") != std::string::npos);
  CHECK(what.find("different threads") != std::string::npos);
}
