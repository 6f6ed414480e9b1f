// tests/dds/peer.cpp: one host of a two-host network with one channel between them, for
// the tests of channels between OS processes (tests/dds/remote_test.cpp runs two).
//
//   dds_peer CASE ROLE DOMAIN NETWORK
//
// ROLE is w (host "writer", the first host) or r (host "reader"). The writer's process
// writes std::uint64_t values on the channel, the reader's reads them, each as CASE
// says; each prints what it saw as key=value lines on stdout, and exits 0 unless the
// start or the run failed (one line on stderr).
#include <fmt/format.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "csp/csp.hpp"
#include "csp/dds/host.hpp"
#include "csp/realtime.hpp"

using csp::Process;
using csp::Time;

namespace {

struct Result {
  std::uint64_t count = 0;
  bool in_order = true;
  bool poisoned = false;
  std::uint64_t timeouts = 0;
  Time done_ns = 0;
};

Process writer(const std::string& c, csp::Out<std::uint64_t> out, Result& r) {
  try {
    if (c == "order" || c == "burst" || c == "poison_r") {
      const std::uint64_t n = c == "burst" ? 100'000 : c == "order" ? 1000 : 1'000'000;
      for (std::uint64_t i = 0; i < n; ++i) {
        co_await out.write(i);
        ++r.count;
      }
    } else if (c == "sync") {
      co_await out.write(42);
      ++r.count;
      r.done_ns = co_await csp::now();
    } else if (c == "alt") {
      for (std::uint64_t i = 0; i < 5; ++i) {
        co_await csp::sleep_until(co_await csp::now() + csp::milliseconds(50));
        co_await out.write(i);
        ++r.count;
      }
    } else if (c == "poison_w") {
      for (std::uint64_t i = 0; i < 5; ++i) {
        co_await out.write(i);
        ++r.count;
      }
      out.poison();
    }
  } catch (const csp::Poisoned&) {
    r.poisoned = true;
  }
}

Process reader(const std::string& c, csp::In<std::uint64_t> in, Result& r) {
  try {
    if (c == "sync") {
      co_await csp::sleep_until(csp::milliseconds(300));
      r.done_ns = co_await csp::now();
      (void)co_await in.read();
      ++r.count;
    } else if (c == "alt") {
      while (r.count < 5) {
        const Time t = co_await csp::now();
        co_await csp::alt(csp::on(in, [&](std::uint64_t v) { r.in_order = r.in_order && v == r.count++; }),
                          csp::after(t + csp::milliseconds(10), [&] { ++r.timeouts; }));
      }
    } else if (c == "poison_r") {
      for (int i = 0; i < 3; ++i) {
        const std::uint64_t v = co_await in.read();
        r.in_order = r.in_order && v == r.count++;
      }
      in.poison();
    } else {
      for (;;) {
        const std::uint64_t v = co_await in.read();
        r.in_order = r.in_order && v == r.count++;
        if ((c == "order" && r.count == 1000) || (c == "burst" && r.count == 100'000)) break;
      }
    }
  } catch (const csp::Poisoned&) {
    r.poisoned = true;
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: dds_peer CASE w|r DOMAIN NETWORK\n");
    return 2;
  }
  const std::string c = argv[1];
  const bool writes = std::string(argv[2]) == "w";
  try {
    csp::dds::HostConfig cfg;
    cfg.network = argv[4];
    cfg.hosts = {"writer", "reader"};
    cfg.addresses = {"127.0.0.1", "127.0.0.1"};
    cfg.participants = {0, 1};
    cfg.self = writes ? 0 : 1;
    cfg.domain = std::stoi(argv[3]);
    cfg.fingerprint = "0123456789abcdef";
    // The host goes first when this ends: its listeners post into the channel.
    csp::Kernel k(1);
    csp::Processor& cpu = k.add_processor(writes ? "W" : "R");
    csp::Channel<std::uint64_t> ch("writer->reader");
    csp::dds::Host host(cfg);
    ch.set_remote(host.connect(1, writes ? 1 : 0, ch), k, writes);
    Result r;
    if (writes) k.spawn(cpu, writer(c, ch.out(), r), "writer");
    else k.spawn(cpu, reader(c, ch.in(), r), "reader");
    const auto epoch = host.start(std::chrono::milliseconds(10'000));
    csp::RealtimeClock clock(epoch, csp::microseconds(500));
    k.set_clock(&clock);
    const auto stop = k.run_until(csp::from_seconds(60));
    host.send_bye();
    for (const auto& pc : host.clocks()) {
      fmt::print("clock_offset_us={:.1f}\nclock_uncertainty_us={:.1f}\n", pc.offset_us, pc.uncertainty_us);
    }
    fmt::print("count={}\nin_order={}\npoisoned={}\ntimeouts={}\ndone_ms={:.1f}\nlive={}\ncompleted={}\n", r.count,
               r.in_order ? 1 : 0, r.poisoned ? 1 : 0, r.timeouts, static_cast<double>(r.done_ns) * 1e-6,
               k.live_processes(), stop == csp::Kernel::Stop::completed ? 1 : 0);
    std::fflush(stdout);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dds_peer: %s\n", e.what());
    return 1;
  }
}
