#include "csp/link.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "csp/csp.hpp"
#include "net.hpp"

using csp::Process;
using csp::Time;

namespace {
using Block = std::array<std::uint8_t, 100>;  // encodes to exactly 100 bytes

struct TwoT800 {
  csp::Kernel k{3};
  csp::Processor& a = k.add_processor("A", test::fine_t800());
  csp::Processor& b = k.add_processor("B", test::fine_t800());
};
}  // namespace

TEST_CASE("a message crosses a link in overhead + bytes x 11 bits / bitrate + latency") {
  for (const Time reader_at : {Time{0}, Time{200'000}}) {
    CAPTURE(reader_at);
    TwoT800 n;
    csp::LinkParams lp;
    lp.latency_ns = 10'000;
    lp.overhead_ns = 1'000;
    csp::Link& link = n.k.connect(n.a, 2, n.b, 0, lp);
    csp::Channel<Block> c("c", &link);
    Time written = -1, read = -1;
    auto writer = [&]() -> Process {
      Block blk{};
      blk[99] = 7;
      co_await c.out().write(blk);
      written = co_await csp::now();
    };
    auto reader = [&](Time at) -> Process {
      co_await csp::sleep_until(at);
      const Block got = co_await c.in().read();
      CHECK(got[99] == 7);
      read = co_await csp::now();
    };
    n.k.spawn(n.a, writer().at(csp::Priority::high));
    n.k.spawn(n.b, reader(reader_at).at(csp::Priority::high));
    n.k.run();
    // 100 bytes x 11 bits at 20 Mbit/s = 55 µs on the line.
    const Time arrival = 1'000 + 55'000 + 10'000;
    CHECK(link.transmission_ns(100) == 56'000);
    CHECK(read == std::max(arrival, reader_at));
    // The acknowledgement: 2 bits (100 ns) back, plus the latency.
    CHECK(written == std::max(arrival, reader_at) + 100 + 10'000);
    CHECK(link.messages(0) == 1);
    CHECK(link.bytes(0) == 100);
  }
}

TEST_CASE("two channels on one link take turns on the line") {
  TwoT800 n;
  csp::Link& link = n.k.connect(n.a, 0, n.b, 0, {});
  csp::Channel<Block> c1("c1", &link), c2("c2", &link);
  std::vector<Time> arrivals;
  auto writer = [](csp::Out<Block> out) -> Process { co_await out.write(Block{}); };
  auto reader = [&](csp::In<Block> in) -> Process {
    (void)co_await in.read();
    arrivals.push_back(co_await csp::now());
  };
  n.k.spawn(n.a, writer(c1.out()).at(csp::Priority::high));
  n.k.spawn(n.a, writer(c2.out()).at(csp::Priority::high));
  n.k.spawn(n.b, reader(c1.in()).at(csp::Priority::high));
  n.k.spawn(n.b, reader(c2.in()).at(csp::Priority::high));
  n.k.run();
  CHECK(arrivals == std::vector<Time>{55'000, 110'000});
}

TEST_CASE("jitter is seeded, bounded, and never reorders a direction") {
  auto arrivals = [](std::uint64_t seed) {
    csp::Kernel k(seed);
    csp::Processor& a = k.add_processor("A", csp::ProcessorKind::host());
    csp::Processor& b = k.add_processor("B", csp::ProcessorKind::host());
    csp::LinkParams lp;
    lp.latency_ns = 1'000;
    lp.jitter_ns = 5'000;
    csp::Link& link = k.connect(a, 0, b, 0, lp);
    csp::Channel<std::uint8_t> c("c", &link);
    std::vector<Time> out;
    auto writer = [&]() -> Process {
      for (int i = 0; i < 50; ++i) co_await c.out().write(static_cast<std::uint8_t>(i));
    };
    auto reader = [&]() -> Process {
      for (int i = 0; i < 50; ++i) {
        CHECK(co_await c.in().read() == i);
        out.push_back(co_await csp::now());
      }
    };
    k.spawn(a, writer());
    k.spawn(b, reader());
    k.run();
    return out;
  };
  const auto one = arrivals(1);
  CHECK(one == arrivals(1));
  CHECK(one != arrivals(2));
  Time previous_written = 0;
  for (std::size_t i = 0; i < one.size(); ++i) {
    // Each message leaves once the previous one is acknowledged.
    const Time gap = one[i] - previous_written;
    CHECK(gap >= 550 + 1'000);
    CHECK(gap <= 550 + 1'000 + 2 * 5'000);  // message and ack jitter
    previous_written = one[i] + 100 + 1'000;  // the ack: 100 ns + latency, + its jitter
    if (i + 1 < one.size()) CHECK(one[i + 1] > one[i]);
  }
}

TEST_CASE("a T800 has four links and refuses a fifth or a reused one") {
  csp::Kernel k;
  csp::Processor& hub = k.add_processor("12", csp::ProcessorKind::t800());
  std::vector<csp::Processor*> others;
  for (int i = 0; i < 5; ++i) others.push_back(&k.add_processor("n" + std::to_string(i), csp::ProcessorKind::t800()));
  for (int i = 0; i < 4; ++i) k.connect(hub, i, *others[static_cast<std::size_t>(i)], 0, {});
  CHECK_THROWS_WITH_AS(k.connect(hub, 4, *others[4], 0, {}),
                       "connect: processor '12' (t800) has 4 links, numbered 0 to 3; link 4 requested",
                       std::invalid_argument);
  CHECK_THROWS_WITH_AS(k.connect(*others[4], 0, *others[0], 0, {}),
                       "connect: link 0 of processor 'n0' is already used by 12:0-n0:0", std::invalid_argument);
  csp::LinkParams bad;
  bad.bitrate_bps = 0;
  CHECK_THROWS_WITH_AS(k.connect(*others[4], 0, *others[0], 1, bad),
                       "link parameter bitrate_bps = 0 is out of range; valid: > 0", std::invalid_argument);
}

TEST_CASE("a process at neither end of a link cannot use its channel") {
  csp::Kernel k;
  csp::Processor& a = k.add_processor("A", csp::ProcessorKind::t800());
  csp::Processor& b = k.add_processor("B", csp::ProcessorKind::t800());
  csp::Processor& c = k.add_processor("C", csp::ProcessorKind::t800());
  csp::Link& link = k.connect(a, 0, b, 0, {});
  csp::Channel<int> ch("x", &link);
  auto writer = [&]() -> Process { co_await ch.out().write(1); };
  k.spawn(c, writer(), "stray");
  CHECK_THROWS_WITH_AS(k.run(), doctest::Contains("write on channel 'x': writer on processor 'C' is at neither end of link A:0-B:0"),
                       csp::ProcessFailed);
}

TEST_CASE("a link channel's two ends on one processor are refused, whoever comes first") {
  for (const bool reader_first : {true, false}) {
    CAPTURE(reader_first);
    csp::Kernel k;
    csp::Processor& a = k.add_processor("A", csp::ProcessorKind::t800());
    csp::Processor& b = k.add_processor("B", csp::ProcessorKind::t800());
    csp::Link& link = k.connect(a, 0, b, 0, {});
    csp::Channel<int> ch("x", &link);
    auto writer = [&]() -> Process {
      if (reader_first) co_await csp::sleep_until(1000);
      co_await ch.out().write(1);
    };
    auto reader = [&]() -> Process {
      if (!reader_first) co_await csp::sleep_until(1000);
      (void)co_await ch.in().read();
    };
    k.spawn(a, writer(), "w");
    k.spawn(a, reader(), "r");
    CHECK_THROWS_WITH_AS(k.run(), doctest::Contains("reader and writer are both on processor 'A'"), csp::ProcessFailed);
  }
}

TEST_CASE("after many good messages, a writer at neither end of the link is still caught") {
  csp::Kernel k;
  csp::Processor& a = k.add_processor("A", csp::ProcessorKind::t800());
  csp::Processor& b = k.add_processor("B", csp::ProcessorKind::t800());
  csp::Processor& c = k.add_processor("C", csp::ProcessorKind::t800());
  csp::Link& link = k.connect(a, 0, b, 0, {});
  csp::Channel<int> ch("x", &link);
  int got = 0;
  auto writer = [&]() -> Process {
    for (int i = 0; i < 100; ++i) co_await ch.out().write(i);
  };
  auto stray = [&]() -> Process {
    co_await csp::sleep_until(csp::milliseconds(10));
    co_await ch.out().write(-1);
  };
  auto reader = [&]() -> Process {
    for (;;) {
      (void)co_await ch.in().read();
      ++got;
    }
  };
  k.spawn(a, writer(), "w");
  k.spawn(c, stray(), "stray");
  k.spawn(b, reader(), "r");
  CHECK_THROWS_WITH_AS(k.run(), doctest::Contains("writer on processor 'C' is at neither end of link A:0-B:0"),
                       csp::ProcessFailed);
  CHECK(got == 100);
}

TEST_CASE("an ALT can wait for a message from a link") {
  TwoT800 n;
  csp::Link& link = n.k.connect(n.a, 1, n.b, 3, {});
  csp::Channel<std::uint32_t> c("c", &link);
  std::size_t chosen = 9;
  Time at = -1;
  auto writer = [&]() -> Process { co_await c.out().write(5u); };
  auto alter = [&]() -> Process {
    chosen = co_await csp::pri_alt(csp::on(c.in()), csp::after(1'000'000));
    at = co_await csp::now();
  };
  n.k.spawn(n.a, writer().at(csp::Priority::high));
  n.k.spawn(n.b, alter().at(csp::Priority::high));
  n.k.run();
  CHECK(chosen == 0);
  CHECK(at == 2'200);  // 4 bytes x 11 bits at 20 Mbit/s
}

// ---- pipelined links ----------------------------------------------------------------------

TEST_CASE("on a pipelined link the writer resumes when its message has left the line") {
  TwoT800 n;
  csp::LinkParams lp;
  lp.latency_ns = 10'000;
  lp.overhead_ns = 1'000;
  lp.mode = csp::LinkMode::pipelined;
  csp::Link& link = n.k.connect(n.a, 0, n.b, 0, lp);
  csp::Channel<Block> c("c", &link);
  Time written = -1, read = -1;
  auto writer = [&]() -> Process {
    co_await c.out().write(Block{});
    written = co_await csp::now();
  };
  auto reader = [&]() -> Process {
    (void)co_await c.in().read();
    read = co_await csp::now();
  };
  n.k.spawn(n.a, writer().at(csp::Priority::high));
  n.k.spawn(n.b, reader().at(csp::Priority::high));
  n.k.run();
  const Time t = 1'000 + 55'000;  // overhead + 100 bytes x 11 bits at 20 Mbit/s
  CHECK(written == t);
  CHECK(read == t + 10'000);
  CHECK(link.busy_ns(1) == 0);  // no acknowledgement
}

TEST_CASE("a burst larger than a pipelined link's window waits for the oldest to be taken") {
  TwoT800 n;
  csp::LinkParams lp;
  lp.latency_ns = 10'000;
  lp.overhead_ns = 1'000;
  lp.mode = csp::LinkMode::pipelined;
  lp.window = 2;
  csp::Link& link = n.k.connect(n.a, 0, n.b, 0, lp);
  csp::Channel<Block> c("c", &link);
  constexpr Time kT = 56'000, kL = 10'000, kR = 1'000'000;  // line time, latency, reader's start
  std::vector<Time> resumed, taken;
  auto writer = [&]() -> Process {
    for (int i = 0; i < 6; ++i) {
      Block b{};
      b[0] = static_cast<std::uint8_t>(i);
      co_await c.out().write(b);
      resumed.push_back(co_await csp::now());
    }
  };
  auto reader = [&]() -> Process {
    co_await csp::sleep_until(kR);
    for (int i = 0; i < 6; ++i) {
      CHECK((co_await c.in().read())[0] == i);  // in order, each once
      taken.push_back(co_await csp::now());
    }
  };
  n.k.spawn(n.a, writer().at(csp::Priority::high));
  n.k.spawn(n.b, reader().at(csp::Priority::high));
  n.k.run();
  // Two leave at once; the third waits for the reader to take the first at kR, then
  // each write leaves as soon as the line is free, the window having room again.
  CHECK(resumed == std::vector<Time>{kT, 2 * kT, kR + kT, kR + 2 * kT, kR + 3 * kT, kR + 4 * kT});
  // The first two arrived long before kR; each later one after its line time and latency.
  CHECK(taken == std::vector<Time>{kR, kR, kR + kT + kL, kR + 2 * kT + kL, kR + 3 * kT + kL, kR + 4 * kT + kL});
}

// (A pipelined link between threads and between hosts: tests/csp/threads_test.cpp and
// tests/dds/remote_test.cpp.)

TEST_CASE("poison on a pipelined link drops what was not taken and fails a writer waiting for room") {
  TwoT800 n;
  csp::LinkParams lp;
  lp.latency_ns = 1'000'000;
  lp.mode = csp::LinkMode::pipelined;
  lp.window = 2;
  csp::Link& link = n.k.connect(n.a, 0, n.b, 0, lp);
  csp::Channel<int> c("c", &link);
  int written = 0;
  bool writer_poisoned = false;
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
  auto poisoner = [&]() -> Process {
    co_await csp::sleep_until(10'000);  // two values in flight, the third waiting for room
    c.in().poison();
  };
  n.k.spawn(n.a, writer().at(csp::Priority::high));
  n.k.spawn(n.b, poisoner().at(csp::Priority::high));
  n.k.run();
  CHECK(written == 2);  // both left the line before the poison: those writes completed
  CHECK(writer_poisoned);
  CHECK(c.input_ready());  // poisoned: a reader would be told at once
}

TEST_CASE("a pipelined link's window is 1 to 1000000") {
  csp::LinkParams lp;
  lp.window = 0;
  CHECK_THROWS_WITH_AS(lp.validate(), "link parameter window = 0 is out of range; valid: 1 to 1000000", std::invalid_argument);
}

// ---- jitter shapes --------------------------------------------------------------------------

namespace {
// The jitter of `n` messages, each sent long after the last arrived (so that the
// in-order rule never holds one back).
std::vector<double> jitter_draws(const csp::LinkParams& lp, int n) {
  csp::Kernel k(7);
  csp::Processor& a = k.add_processor("A", csp::ProcessorKind::host());
  csp::Processor& b = k.add_processor("B", csp::ProcessorKind::host());
  csp::Link& link = k.connect(a, 0, b, 0, lp);
  std::vector<double> out;
  for (int i = 0; i < n; ++i) {
    const Time now = Time{i} * 10'000'000'000;  // 10 s apart
    Time start = 0;
    const Time arrival = link.send(0, now, 1, &start);
    out.push_back(static_cast<double>(arrival - (start + link.transmission_ns(1) + lp.latency_ns)));
  }
  return out;
}
void check_moments(const std::vector<double>& x, double mean, double var, double kurtosis) {
  const double n = static_cast<double>(x.size());
  double m = 0;
  for (double v : x) m += v;
  m /= n;
  double s2 = 0;
  for (double v : x) s2 += (v - m) * (v - m);
  s2 /= n - 1;
  CAPTURE(m);
  CAPTURE(s2);
  // Five standard errors: of the mean, sigma/sqrt(n); of the variance, sigma^2 sqrt((kurtosis-1)/n).
  CHECK(std::abs(m - mean) < 5 * std::sqrt(var / n));
  CHECK(std::abs(s2 - var) < 5 * var * std::sqrt((kurtosis - 1) / n));
}
}  // namespace

TEST_CASE("each jitter shape has its mean and variance, seeded, and never reorders") {
  constexpr int kN = 20'000;
  csp::LinkParams lp;
  lp.latency_ns = 5'000;
  SUBCASE("uniform [0, max]") {
    lp.jitter_ns = 10'000;
    const double b = 10'001;  // whole nanoseconds 0 to 10000
    check_moments(jitter_draws(lp, kN), 5'000, (b * b - 1) / 12, 1.8);
  }
  SUBCASE("normal, truncated at 0") {
    lp.jitter.dist = csp::Jitter::Dist::normal;
    lp.jitter.mean_ns = 20'000;
    lp.jitter.sigma_ns = 20'000;
    const double mu = 20'000, s = 20'000, alpha = -mu / s;
    const double phi = std::exp(-alpha * alpha / 2) / std::sqrt(2 * M_PI);
    const double z = 0.5 * std::erfc(alpha / std::sqrt(2.0));
    const double lambda = phi / z;
    check_moments(jitter_draws(lp, kN), mu + s * lambda, s * s * (1 + alpha * lambda - lambda * lambda), 3);
  }
  SUBCASE("exponential") {
    lp.jitter.dist = csp::Jitter::Dist::exponential;
    lp.jitter.mean_ns = 30'000;
    check_moments(jitter_draws(lp, kN), 30'000, 30'000.0 * 30'000, 9);
  }
  SUBCASE("lognormal") {
    lp.jitter.dist = csp::Jitter::Dist::lognormal;
    lp.jitter.median_ns = 10'000;
    lp.jitter.sigma = 0.5;
    const double s2 = 0.25, m = 10'000 * std::exp(s2 / 2);
    const double kurtosis = std::exp(4 * s2) + 2 * std::exp(3 * s2) + 3 * std::exp(2 * s2) - 3;
    check_moments(jitter_draws(lp, kN), m, m * m * (std::exp(s2) - 1), kurtosis);
  }
  CHECK(jitter_draws(lp, 100) == jitter_draws(lp, 100));
}

TEST_CASE("a heavy-tailed jitter still delivers a direction in order") {
  TwoT800 n;
  csp::LinkParams lp;
  lp.mode = csp::LinkMode::pipelined;
  lp.window = 1000;
  lp.jitter.dist = csp::Jitter::Dist::lognormal;
  lp.jitter.median_ns = 100'000;
  lp.jitter.sigma = 1.5;
  csp::Link& link = n.k.connect(n.a, 0, n.b, 0, lp);
  csp::Channel<int> c("c", &link);
  std::vector<Time> at;
  auto writer = [&]() -> Process {
    for (int i = 0; i < 500; ++i) co_await c.out().write(i);
  };
  auto reader = [&]() -> Process {
    for (int i = 0; i < 500; ++i) {
      CHECK(co_await c.in().read() == i);
      at.push_back(co_await csp::now());
    }
  };
  n.k.spawn(n.a, writer().at(csp::Priority::high));
  n.k.spawn(n.b, reader().at(csp::Priority::high));
  n.k.run();
  REQUIRE(at.size() == 500);
  CHECK(std::is_sorted(at.begin(), at.end()));
}
