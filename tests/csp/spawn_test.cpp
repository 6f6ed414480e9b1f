#include "csp/par.hpp"

#include <doctest/doctest.h>

#include <vector>

#include "csp/csp.hpp"

using csp::Process;

namespace {
Process leaf(std::uint64_t* count) {
  ++*count;
  co_return;
}
Process talker(csp::Out<int> out) { co_await out.write(1); }
}  // namespace

TEST_CASE("a million processes are spawned and all finish") {
  csp::Kernel k;
  csp::Processor& p = k.add_processor("P", csp::ProcessorKind::host());
  std::uint64_t count = 0;
  auto parent = [&]() -> Process {
    std::vector<Process> branches;
    branches.reserve(1'000'000);
    for (int i = 0; i < 1'000'000; ++i) branches.push_back(leaf(&count));
    co_await csp::par(std::move(branches));
  };
  k.spawn(p, parent(), "parent");
  CHECK(k.run() == csp::Kernel::Stop::completed);
  CHECK(count == 1'000'000);
  CHECK(k.live_processes() == 0);
}

TEST_CASE("processes still blocked when the kernel is destroyed are freed") {
  // Under AddressSanitizer this checks that no frame leaks and none is freed twice.
  csp::Channel<int> c("c");  // outlives the kernel, as a topology's channels do
  auto k = std::make_unique<csp::Kernel>();
  csp::Processor& p = k->add_processor("P", csp::ProcessorKind::host());
  auto sleeper = []() -> Process {
    for (csp::Time t = 0;; t += 10) co_await csp::sleep_until(t);
  };
  auto parent = [&]() -> Process { co_await csp::par(talker(c.out()), sleeper()); };
  k->spawn(p, parent(), "parent");
  CHECK(k->run_until(1'000) == csp::Kernel::Stop::time_limit);
  CHECK(k->live_processes() == 3);
  k.reset();
}
