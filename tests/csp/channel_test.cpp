#include "csp/channel.hpp"

#include <doctest/doctest.h>

#include <vector>

#include "net.hpp"

using csp::Process;
using csp::Time;

TEST_CASE("a writer blocks until its value is read") {
  test::Net n;
  csp::Channel<int> c("c");
  Time written_at = -1, read_at = -1;
  int got = 0;
  auto writer = [&]() -> Process {
    co_await c.out().write(7);
    written_at = co_await csp::now();
  };
  auto reader = [&]() -> Process {
    co_await csp::sleep_until(5'000);
    got = co_await c.in().read();
    read_at = co_await csp::now();
  };
  n.k.spawn(n.p, writer(), "writer");
  n.k.spawn(n.p, reader(), "reader");
  CHECK(n.k.run() == csp::Kernel::Stop::completed);
  CHECK(got == 7);
  CHECK(read_at == 5'000);
  CHECK(written_at == 5'000);
}

TEST_CASE("a reader blocks until a writer comes, whichever arrives first") {
  for (const Time writer_delay : {Time{0}, Time{3'000}}) {
    CAPTURE(writer_delay);
    test::Net n;
    csp::Channel<std::vector<int>> c("c");
    Time read_at = -1;
    std::vector<int> got;
    auto writer = [&](Time delay) -> Process {
      co_await csp::sleep_until(delay);
      // (g++ 12 cannot keep a braced list alive across co_await: name the value.)
      std::vector<int> v(3);
      v = {1, 2, 3};
      co_await c.out().write(v);
    };
    auto reader = [&]() -> Process {
      co_await csp::sleep_until(1'000);
      got = co_await c.in().read();
      read_at = co_await csp::now();
    };
    n.k.spawn(n.p, writer(writer_delay));
    n.k.spawn(n.p, reader());
    n.k.run();
    CHECK(got == std::vector<int>{1, 2, 3});
    CHECK(read_at == std::max<Time>(writer_delay, 1'000));
  }
}

TEST_CASE("values arrive intact and in order") {
  test::Net n;
  csp::Channel<int> c("c");
  std::vector<int> got;
  auto writer = [&]() -> Process {
    for (int i = 0; i < 1000; ++i) co_await c.out().write(i);
  };
  auto reader = [&]() -> Process {
    for (int i = 0; i < 1000; ++i) got.push_back(co_await c.in().read());
  };
  n.k.spawn(n.p, reader());
  n.k.spawn(n.q, writer());  // a channel between processors with no link is instantaneous
  n.k.run();
  REQUIRE(got.size() == 1000);
  for (int i = 0; i < 1000; ++i) CHECK(got[static_cast<std::size_t>(i)] == i);
}

TEST_CASE("two writers on one channel is an error naming the channel") {
  test::Net n;
  csp::Channel<int> c("shared");
  auto writer = [&]() -> Process { co_await c.out().write(1); };
  n.k.spawn(n.p, writer(), "first");
  n.k.spawn(n.p, writer(), "second");
  try {
    n.k.run();
    FAIL("expected ProcessFailed");
  } catch (const csp::ProcessFailed& e) {
    CHECK(std::string(e.what()) ==
          "process 'second' on processor 'P' failed at t=0.000000000 s: write on channel 'shared': "
          "processes 'first' and 'second' both write it (channels are one-to-one)");
    CHECK(e.process() == "second");
    CHECK(e.processor() == "P");
  }
}

TEST_CASE("two readers on one channel is an error naming the channel") {
  test::Net n;
  csp::Channel<int> c("shared");
  auto reader = [&]() -> Process { (void)co_await c.in().read(); };
  n.k.spawn(n.p, reader(), "first");
  n.k.spawn(n.q, reader(), "second");
  CHECK_THROWS_WITH_AS(n.k.run(),
                       doctest::Contains("read on channel 'shared': processes 'first' and 'second' both read it"),
                       csp::ProcessFailed);
}

TEST_CASE("PAR finishes when every branch has finished") {
  test::Net n;
  std::vector<Time> done;
  Time par_done = -1;
  auto branch = [&](Time d) -> Process {
    co_await test::pause_for(d);
    done.push_back(co_await csp::now());
  };
  auto parent = [&]() -> Process {
    co_await csp::par(branch(300), branch(100), branch(200));
    par_done = co_await csp::now();
  };
  n.k.spawn(n.p, parent(), "parent");
  n.k.run();
  CHECK(done == std::vector<Time>{100, 200, 300});
  CHECK(par_done == 300);
}

TEST_CASE("a sequential call runs to completion and passes its exception to the caller") {
  test::Net n;
  std::string caught;
  Time after = -1;
  auto failing = []() -> Process {
    co_await test::pause_for(10);
    throw std::runtime_error("inner");
  };
  auto caller = [&]() -> Process {
    co_await test::pause_for(5);
    try {
      co_await failing();
    } catch (const std::runtime_error& e) {
      caught = e.what();
    }
    after = co_await csp::now();
  };
  n.k.spawn(n.p, caller());
  n.k.run();
  CHECK(caught == "inner");
  CHECK(after == 15);
}

TEST_CASE("a process that throws stops the run with its name and processor") {
  test::Net n;
  auto bad = []() -> Process {
    co_await test::pause_for(1'000);
    throw std::runtime_error("sensor unplugged");
  };
  auto forever = []() -> Process {
    for (;;) co_await test::pause_for(100);
  };
  n.k.spawn(n.p, forever(), "ticker");
  n.k.spawn(n.q, bad(), "camera");
  CHECK_THROWS_WITH_AS(n.k.run(),
                       "process 'camera' on processor 'Q' failed at t=0.000001000 s: sensor unplugged",
                       csp::ProcessFailed);
}
