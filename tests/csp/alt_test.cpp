#include "csp/alt.hpp"

#include <doctest/doctest.h>

#include <vector>

#include "net.hpp"

using csp::Process;
using csp::Time;

namespace {
Process write_at(csp::Out<int> out, Time at, int v) {
  co_await csp::sleep_until(at);
  co_await out.write(v);
}
Process write_forever(csp::Out<int> out, int v) {
  for (;;) co_await out.write(v);
}
}  // namespace

TEST_CASE("PRI ALT takes the first ready guard in the order written") {
  test::Net n;
  csp::Channel<int> a("a"), b("b"), c("c");
  std::vector<std::size_t> order;
  auto alter = [&]() -> Process {
    co_await csp::sleep_until(10);  // let all three writers arrive first
    for (int i = 0; i < 3; ++i) {
      order.push_back(co_await csp::pri_alt(csp::on(c.in()), csp::on(b.in()), csp::on(a.in())));
    }
  };
  n.k.spawn(n.p, write_at(a.out(), 0, 1));
  n.k.spawn(n.p, write_at(b.out(), 0, 2));
  n.k.spawn(n.p, write_at(c.out(), 0, 3));
  n.k.spawn(n.p, alter());
  n.k.run();
  CHECK(order == std::vector<std::size_t>{0, 1, 2});
}

TEST_CASE("a fair ALT does not let a ready guard starve, a PRI ALT does") {
  for (const bool fair : {true, false}) {
    CAPTURE(fair);
    test::Net n;
    csp::Channel<int> a("a"), b("b");
    int from_a = 0, from_b = 0;
    auto count = [&](int v) { (v == 1 ? from_a : from_b)++; };
    auto alter = [&](bool is_fair) -> Process {
      for (int i = 0; i < 100; ++i) {
        co_await csp::sleep_until(10 * i);  // both writers are back and waiting
        if (is_fair) {
          co_await csp::alt(csp::on(a.in(), count), csp::on(b.in(), count));
        } else {
          co_await csp::pri_alt(csp::on(a.in(), count), csp::on(b.in(), count));
        }
      }
      a.in().poison();
      b.in().poison();
    };
    n.k.spawn(n.p, write_forever(a.out(), 1));
    n.k.spawn(n.p, write_forever(b.out(), 2));
    n.k.spawn(n.p, alter(fair));
    n.k.run();
    if (fair) {
      CHECK(from_a == 50);
      CHECK(from_b == 50);
    } else {
      CHECK(from_a == 100);
      CHECK(from_b == 0);
    }
  }
}

TEST_CASE("a timer guard fires at exactly its time") {
  test::Net n;
  csp::Channel<int> a("a");
  std::size_t chosen = 99;
  Time at = -1;
  bool body_ran = false;
  auto alter = [&]() -> Process {
    chosen = co_await csp::pri_alt(csp::on(a.in()), csp::after(1'234, [&] { body_ran = true; }));
    at = co_await csp::now();
  };
  n.k.spawn(n.p, alter());
  n.k.run();
  CHECK(chosen == 1);
  CHECK(body_ran);
  CHECK(at == 1'234);
}

TEST_CASE("an input that arrives before the timer wins, and the timer is withdrawn") {
  test::Net n;
  csp::Channel<int> a("a");
  int got = 0;
  std::vector<Time> times;
  auto alter = [&]() -> Process {
    const std::size_t i = co_await csp::pri_alt(csp::on(a.in(), [&](int v) { got = v; }), csp::after(1'000));
    CHECK(i == 0);
    times.push_back(co_await csp::now());
    co_await csp::sleep_until(2'000);  // a stale timer wake-up would end this early
    times.push_back(co_await csp::now());
  };
  n.k.spawn(n.p, alter());
  n.k.spawn(n.p, write_at(a.out(), 500, 5));
  n.k.run();
  CHECK(got == 5);
  CHECK(times == std::vector<Time>{500, 2'000});
}

TEST_CASE("SKIP is always ready, and PRI ALT prefers a ready input written before it") {
  test::Net n;
  csp::Channel<int> a("a");
  std::vector<std::size_t> chosen;
  auto alter = [&]() -> Process {
    chosen.push_back(co_await csp::pri_alt(csp::on(a.in()), csp::skip()));  // nobody there yet
    co_await csp::sleep_until(10);
    chosen.push_back(co_await csp::pri_alt(csp::on(a.in()), csp::skip()));  // writer waiting
    chosen.push_back(co_await csp::now() == 10 ? 7 : 8);
  };
  n.k.spawn(n.p, alter());
  n.k.spawn(n.p, write_at(a.out(), 5, 1));
  n.k.run();
  CHECK(chosen == std::vector<std::size_t>{1, 0, 7});
}

TEST_CASE("a false pre-condition disables its guard") {
  test::Net n;
  csp::Channel<int> a("a"), b("b");
  std::vector<std::size_t> chosen;
  auto alter = [&]() -> Process {
    co_await csp::sleep_until(10);
    chosen.push_back(co_await csp::pri_alt(csp::on(a.in()).when(false), csp::on(b.in())));
    chosen.push_back(co_await csp::pri_alt(csp::on(a.in()).when(false), csp::skip().when(false),
                                           csp::after(50)));
    chosen.push_back(co_await csp::pri_alt(csp::on(a.in()).when(true), csp::skip()));
  };
  n.k.spawn(n.p, write_at(a.out(), 0, 1));
  n.k.spawn(n.p, write_at(b.out(), 0, 2));
  n.k.spawn(n.p, alter());
  n.k.run();
  CHECK(chosen == std::vector<std::size_t>{1, 2, 0});
}

TEST_CASE("an output guard completes when its reader comes") {
  test::Net n;
  csp::Channel<int> a("a");
  Time sent_at = -1;
  int got = 0;
  auto alter = [&]() -> Process {
    co_await csp::pri_alt(csp::send(a.out(), 9, [&] {}), csp::after(10'000));
    sent_at = co_await csp::now();
  };
  auto reader = [&]() -> Process {
    co_await csp::sleep_until(300);
    got = co_await a.in().read();
  };
  n.k.spawn(n.p, alter());
  n.k.spawn(n.p, reader());
  n.k.run();
  CHECK(got == 9);
  CHECK(sent_at == 300);
}

TEST_CASE("an ALT output meets an ALT input") {
  test::Net n;
  csp::Channel<int> a("a");
  int got = 0;
  auto sender = [&]() -> Process { co_await csp::pri_alt(csp::send(a.out(), 4)); };
  auto receiver = [&]() -> Process {
    co_await csp::sleep_until(20);
    co_await csp::pri_alt(csp::on(a.in(), [&](int v) { got = v; }), csp::after(1'000));
  };
  n.k.spawn(n.p, sender());
  n.k.spawn(n.p, receiver());
  n.k.run();
  CHECK(got == 4);
  CHECK(n.k.now() == 20);
}

TEST_CASE("a replicated ALT reads from whichever input is ready") {
  test::Net n;
  std::vector<std::unique_ptr<csp::Channel<int>>> chans;
  std::vector<csp::In<int>> ins;
  for (int i = 0; i < 8; ++i) {
    chans.push_back(std::make_unique<csp::Channel<int>>("c" + std::to_string(i)));
    ins.push_back(chans.back()->in());
  }
  std::vector<std::pair<std::size_t, int>> got;
  auto alter = [&]() -> Process {
    for (int i = 0; i < 3; ++i) got.push_back(co_await csp::pri_alt_read(ins));
  };
  n.k.spawn(n.p, alter());
  n.k.spawn(n.p, write_at(chans[5]->out(), 100, 50));
  n.k.spawn(n.p, write_at(chans[2]->out(), 200, 20));
  n.k.spawn(n.p, write_at(chans[7]->out(), 300, 70));
  n.k.run();
  CHECK(got == std::vector<std::pair<std::size_t, int>>{{5, 50}, {2, 20}, {7, 70}});
}
