#include "csp/buffer.hpp"

#include <doctest/doctest.h>

#include <vector>

#include "net.hpp"

using csp::Process;
using csp::Time;

TEST_CASE("a FIFO of N lets the writer run N values ahead, in order") {
  for (const std::size_t capacity : {std::size_t{1}, std::size_t{3}, std::size_t{50}}) {
    CAPTURE(capacity);
    test::Net n;
    csp::Channel<int> in("in"), out("out");
    std::vector<Time> write_done;
    std::vector<int> got;
    auto writer = [&]() -> Process {
      for (int i = 0; i < 10; ++i) {
        co_await in.out().write(i);
        write_done.push_back(co_await csp::now());
      }
    };
    auto reader = [&]() -> Process {
      for (int i = 0; i < 10; ++i) {
        co_await csp::sleep_until(100 * (i + 1));
        got.push_back(co_await out.in().read());
      }
      in.in().poison();  // the buffer waits on its input: end it there
    };
    n.k.spawn(n.p, writer());
    n.k.spawn(n.p, csp::fifo_buffer(in.in(), out.out(), capacity), "buffer");
    n.k.spawn(n.p, reader());
    n.k.run();
    CHECK(got == std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9});
    REQUIRE(write_done.size() == 10);
    for (std::size_t k = 0; k < 10; ++k) {
      // The buffer holds `capacity` values; value k waits for the reader's (k - capacity)th read.
      const Time expected = k < capacity ? 0 : 100 * static_cast<Time>(k - capacity + 1);
      CHECK(write_done[k] == expected);
    }
  }
}

TEST_CASE("an overwriting buffer never holds its writer up and offers the newest value") {
  for (const auto after : {csp::AfterTaken::wait, csp::AfterTaken::repeat}) {
    CAPTURE(static_cast<int>(after));
    test::Net n;
    csp::Channel<int> in("in"), out("out");
    std::vector<Time> write_done;
    std::vector<std::pair<Time, int>> got;
    auto writer = [&]() -> Process {
      for (int i = 1; i <= 5; ++i) {
        co_await in.out().write(i);
        write_done.push_back(co_await csp::now());
      }
      co_await csp::sleep_until(200);
      co_await in.out().write(6);
      co_await csp::sleep_until(300);
      co_await in.out().write(7);
    };
    auto reader = [&]() -> Process {
      for (Time t : {Time{100}, Time{150}, Time{250}}) {
        co_await csp::sleep_until(t);
        const int v = co_await out.in().read();
        got.emplace_back(co_await csp::now(), v);
      }
      out.in().poison();
      in.in().poison();
    };
    n.k.spawn(n.p, writer());
    n.k.spawn(n.p, csp::overwriting_buffer(in.in(), out.out(), after), "latest");
    n.k.spawn(n.p, reader());
    n.k.run();
    CHECK(write_done == std::vector<Time>{0, 0, 0, 0, 0});
    if (after == csp::AfterTaken::wait) {
      CHECK(got == std::vector<std::pair<Time, int>>{{100, 5}, {200, 6}, {300, 7}});
    } else {
      CHECK(got == std::vector<std::pair<Time, int>>{{100, 5}, {150, 5}, {250, 6}});
    }
  }
}

TEST_CASE("a reader that polls an overwriting buffer sees each new value") {
  test::Net n;
  csp::Channel<int> in("in"), out("out");
  std::vector<int> seen;
  auto writer = [&]() -> Process {
    for (int i = 0; i < 5; ++i) {
      co_await csp::sleep_until(1'000 * i);
      co_await in.out().write(i);
    }
  };
  auto poller = [&]() -> Process {
    std::optional<int> latest;
    for (int i = 0; i < 5; ++i) {
      co_await csp::sleep_until(1'000 * i + 500);
      co_await csp::pri_alt(csp::on(out.in(), [&](int v) { latest = v; }), csp::skip());
      seen.push_back(latest.value_or(-1));
    }
    out.in().poison();
    in.in().poison();
  };
  n.k.spawn(n.p, writer());
  n.k.spawn(n.q, csp::overwriting_buffer(in.in(), out.out()), "latest");
  n.k.spawn(n.p, poller());
  n.k.run();
  CHECK(seen == std::vector<int>{0, 1, 2, 3, 4});
}
