#include "csp/channel.hpp"

#include <doctest/doctest.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "net.hpp"

using csp::In;
using csp::Out;
using csp::Process;

namespace {
Process source(Out<int> out, int* sent) {
  for (int i = 0;; ++i) {
    co_await out.write(i);
    ++*sent;
  }
}
Process relay(In<int> in, Out<int> out) {
  for (;;) co_await out.write(co_await in.read() * 10);
}
Process sink(In<int> in, int n, std::vector<int>* got) {
  for (int i = 0; i < n; ++i) got->push_back(co_await in.read());
  in.poison();
}
}  // namespace

TEST_CASE("poison ends a pipeline cleanly, spreading from channel to channel") {
  test::Net n;
  csp::Channel<int> a("a"), b("b");
  int sent = 0;
  std::vector<int> got;
  n.k.spawn(n.p, source(a.out(), &sent), "source");
  n.k.spawn(n.q, relay(a.in(), b.out()), "relay");
  n.k.spawn(n.p, sink(b.in(), 3, &got), "sink");
  CHECK(n.k.run() == csp::Kernel::Stop::completed);  // no deadlock, nobody left
  CHECK(got == std::vector<int>{0, 10, 20});
  CHECK(a.poisoned());
  CHECK(b.poisoned());
  CHECK(n.k.live_processes() == 0);
}

TEST_CASE("an operation on a poisoned channel throws Poisoned naming it") {
  test::Net n;
  csp::Channel<int> c("cmd");
  std::vector<std::string> seen;
  auto proc = [&]() -> Process {
    c.out().poison();
    try {
      co_await c.out().write(1);
    } catch (const csp::Poisoned& e) {
      seen.push_back(e.what());
    }
    try {
      (void)co_await c.in().read();
    } catch (const csp::Poisoned& e) {
      seen.push_back(e.channel());
    }
    try {
      co_await csp::pri_alt(csp::on(c.in()), csp::skip());
    } catch (const csp::Poisoned& e) {
      seen.push_back("alt " + e.channel());
    }
  };
  n.k.spawn(n.p, proc());
  n.k.run();
  CHECK(seen == std::vector<std::string>{"channel 'cmd' is poisoned", "cmd", "alt cmd"});
}

TEST_CASE("poison wakes a waiting ALT") {
  test::Net n;
  csp::Channel<int> a("a"), b("b");
  std::string caught;
  auto alter = [&]() -> Process {
    try {
      co_await csp::pri_alt(csp::on(a.in()), csp::on(b.in()));
    } catch (const csp::Poisoned& e) {
      caught = e.channel();
    }
  };
  auto poisoner = [&]() -> Process {
    co_await test::pause_for(100);
    b.out().poison();
  };
  n.k.spawn(n.p, alter());
  n.k.spawn(n.p, poisoner());
  n.k.run();
  CHECK(caught == "b");
  CHECK(n.k.now() == 100);
}

TEST_CASE("a PAR whose branch was poisoned rethrows once every branch has finished") {
  test::Net n;
  csp::Channel<int> a("a");
  std::string caught;
  csp::Time at = -1;
  auto poisoned_branch = [](In<int> in) -> Process { (void)co_await in.read(); };
  auto parent = [&]() -> Process {
    try {
      co_await csp::par(poisoned_branch(a.in()), test::pause_for(500));
    } catch (const csp::Poisoned& e) {
      caught = e.channel();
    }
    at = co_await csp::now();
  };
  auto poisoner = [&]() -> Process {
    co_await test::pause_for(100);
    a.out().poison();
  };
  n.k.spawn(n.p, parent());
  n.k.spawn(n.p, poisoner());
  n.k.run();
  CHECK(caught == "a");
  CHECK(at == 500);
}

namespace {
// Two T800s and a channel "wire" over a link of 10 us between them.
struct Linked {
  static csp::LinkParams slow() {
    csp::LinkParams lp;
    lp.latency_ns = 10'000;
    return lp;
  }
  csp::Kernel k{1};
  csp::Processor& a = k.add_processor("A", test::fine_t800());
  csp::Processor& b = k.add_processor("B", test::fine_t800());
  csp::Channel<int> c{"wire", &k.connect(a, 0, b, 0, slow())};
};
}  // namespace

TEST_CASE("poison over a link fails only a write not yet taken: every delivered write completes") {
  Linked n;  // the acknowledgement is still on its way when the reader poisons
  int sent = 0;
  std::vector<int> got;
  n.k.spawn(n.a, source(n.c.out(), &sent), "source");
  n.k.spawn(n.b, sink(n.c.in(), 5, &got), "sink");
  n.k.run();
  CHECK(got == std::vector<int>{0, 1, 2, 3, 4});
  CHECK(sent == 5);  // the fifth write was taken before the poison: it completed
}

TEST_CASE("read_unless_poisoned and write_unless_poisoned answer poison instead of throwing") {
  test::Net n;
  csp::Channel<int> a("a"), b("b");
  std::vector<int> got;
  int refused_at = -1;
  bool sink_told = false, relay_told = false;
  auto source2 = [&](Out<int> out) -> Process {
    for (int i = 0;; ++i) {
      if (!co_await out.write_unless_poisoned(i)) {  // 4: waiting when the relay poisons
        refused_at = i;
        break;
      }
    }
    // Already poisoned: answered at once, again and again.
    CHECK_FALSE(co_await out.write_unless_poisoned(99));
  };
  auto relay2 = [&](In<int> in, Out<int> out) -> Process {
    while (auto v = co_await in.read_unless_poisoned()) {
      if (!co_await out.write_unless_poisoned(*v * 10)) {
        in.poison();  // ending normally poisons nothing by itself: the process chooses
        break;
      }
    }
    relay_told = true;
  };
  auto sink2 = [&](In<int> in) -> Process {
    for (int i = 0; i < 3; ++i) {
      const std::optional<int> v = co_await in.read_unless_poisoned();
      REQUIRE(v);
      got.push_back(*v);
    }
    in.poison();
    sink_told = !(co_await in.read_unless_poisoned());
  };
  n.k.spawn(n.p, source2(a.out()), "source");
  n.k.spawn(n.q, relay2(a.in(), b.out()), "relay");
  n.k.spawn(n.p, sink2(b.in()), "sink");
  CHECK(n.k.run() == csp::Kernel::Stop::completed);
  CHECK(got == std::vector<int>{0, 10, 20});
  // 0-2 reached the sink; 3, taken by the relay, was refused by the poisoned b.
  CHECK(refused_at == 4);
  CHECK(relay_told);
  CHECK(sink_told);
  CHECK(n.k.live_processes() == 0);
}

TEST_CASE("a reader waiting in read_unless_poisoned is woken with nothing by poison, at the poison's time") {
  test::Net n;
  csp::Channel<int> a("a");
  csp::Time woke = -1;
  bool empty = false;
  auto reader = [&](In<int> in) -> Process {
    empty = !(co_await in.read_unless_poisoned());
    woke = co_await csp::now();
  };
  auto poisoner = [&](Out<int> out) -> Process {
    co_await test::pause_for(700);
    out.poison();
  };
  n.k.spawn(n.p, reader(a.in()));
  n.k.spawn(n.q, poisoner(a.out()));
  n.k.run();
  CHECK(empty);
  CHECK(woke == 700);
}

TEST_CASE("a process carries on after a poisoned answer: its next write that is taken is true") {
  test::Net n;
  csp::Channel<int> a("a"), b("b"), c("c"), d("d");
  bool a_empty = false, b_ok = false, c_ok = true, d_ok = false;
  int b_got = -1, d_got = -1;
  // A read woken by poison, then a write that waits and is taken.
  auto r = [&](In<int> ain, Out<int> bout) -> Process {
    a_empty = !(co_await ain.read_unless_poisoned());
    b_ok = co_await bout.write_unless_poisoned(5);
  };
  // A write woken by poison, then a write that waits and is taken.
  auto w = [&](Out<int> cout, Out<int> dout) -> Process {
    c_ok = co_await cout.write_unless_poisoned(1);
    d_ok = co_await dout.write_unless_poisoned(2);
  };
  auto x = [&](Out<int> aout, In<int> bin, In<int> cin, In<int> din) -> Process {
    co_await test::pause_for(100);
    aout.poison();
    cin.poison();
    co_await test::pause_for(100);
    b_got = co_await bin.read();
    d_got = co_await din.read();
  };
  n.k.spawn(n.p, r(a.in(), b.out()), "r");
  n.k.spawn(n.p, w(c.out(), d.out()), "w");
  n.k.spawn(n.q, x(a.out(), b.in(), c.in(), d.in()), "x");
  CHECK(n.k.run() == csp::Kernel::Stop::completed);
  CHECK(a_empty);
  CHECK(b_ok);
  CHECK(b_got == 5);
  CHECK_FALSE(c_ok);
  CHECK(d_ok);
  CHECK(d_got == 2);
}

TEST_CASE("over a link write_unless_poisoned is true for every write delivered, false for the one waiting untaken") {
  Linked n;
  int delivered = 0, refused = 0;
  std::vector<int> got;
  auto writer = [&](Out<int> out) -> Process {
    for (int i = 0;; ++i) {
      if (!co_await out.write_unless_poisoned(i)) break;
      ++delivered;
    }
    ++refused;
  };
  auto reader = [&](In<int> in) -> Process {
    for (int i = 0; i < 5; ++i) got.push_back(*co_await in.read_unless_poisoned());
    co_await test::pause_for(100'000);  // the sixth has arrived and waits, untaken
    in.poison();
    CHECK_FALSE(co_await in.read_unless_poisoned());
  };
  n.k.spawn(n.a, writer(n.c.out()), "writer");
  n.k.spawn(n.b, reader(n.c.in()), "reader");
  n.k.run();
  CHECK(got == std::vector<int>{0, 1, 2, 3, 4});
  CHECK(delivered == 5);
  CHECK(refused == 1);
  CHECK(n.k.live_processes() == 0);
}

TEST_CASE("a ring of 100,000 processes shuts down by poison, every process ending") {
  constexpr int kN = 100'000;  // BM_PoisonShutdownMillion times a million
  test::Net n;
  std::vector<std::unique_ptr<csp::Channel<int>>> ch;
  ch.reserve(kN + 1);
  for (int i = 0; i <= kN; ++i) ch.push_back(std::make_unique<csp::Channel<int>>());
  auto relay1 = [](In<int> in, Out<int> out) -> Process {
    for (;;) co_await out.write(co_await in.read());
  };
  for (int i = 0; i < kN; ++i) n.k.spawn(n.p, relay1(ch[i]->in(), ch[i + 1]->out()));
  int token = 0;
  auto poisoner = [&](Out<int> first, In<int> last) -> Process {
    co_await first.write(1);
    token = co_await last.read();  // round the ring once
    first.poison();                // each relay, woken, poisons the next
  };
  n.k.spawn(n.q, poisoner(ch[0]->out(), ch[kN]->in()), "poisoner");
  n.k.run();
  CHECK(token == 1);
  CHECK(n.k.live_processes() == 0);
}

TEST_CASE("a ring of 100,000 processes taking poison as an answer shuts down, every process ending") {
  constexpr int kN = 100'000;  // BM_PoisonShutdownMillionAnswered times a million
  test::Net n;
  std::vector<std::unique_ptr<csp::Channel<int>>> ch;
  ch.reserve(kN + 1);
  for (int i = 0; i <= kN; ++i) ch.push_back(std::make_unique<csp::Channel<int>>());
  int ended = 0;
  auto relay2 = [&ended](In<int> in, Out<int> out) -> Process {
    while (auto v = co_await in.read_unless_poisoned()) {
      if (!co_await out.write_unless_poisoned(*v)) break;
    }
    out.poison();
    ++ended;
  };
  for (int i = 0; i < kN; ++i) n.k.spawn(n.p, relay2(ch[i]->in(), ch[i + 1]->out()));
  int token = 0;
  auto poisoner = [&](Out<int> first, In<int> last) -> Process {
    co_await first.write(1);
    token = co_await last.read();
    first.poison();
  };
  n.k.spawn(n.q, poisoner(ch[0]->out(), ch[kN]->in()), "poisoner");
  CHECK(n.k.run() == csp::Kernel::Stop::completed);
  CHECK(token == 1);
  CHECK(ended == kN);
  CHECK(n.k.live_processes() == 0);
}
