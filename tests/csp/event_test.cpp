#include "csp/event.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <memory>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "csp/kernel.hpp"

using csp::Time;

namespace {
struct Tagged final : csp::Event {
  int id = 0;
  void fire(csp::Kernel&) override {}
};

// Drives the queue and a reference (a set ordered by time, then scheduling order)
// with the same random pushes, cancellations and pops, and compares what comes out.
void compare_with_reference(int pending_target, std::uint64_t seed) {
  csp::EventQueue q;
  std::vector<std::unique_ptr<Tagged>> events;
  for (int i = 0; i < 2 * pending_target + 8; ++i) {
    events.push_back(std::make_unique<Tagged>());
    events.back()->id = i;
  }
  std::set<std::tuple<Time, std::uint64_t, int>> ref;
  std::vector<std::uint64_t> seq_of(events.size());
  std::uint64_t seq = 0;
  std::mt19937_64 rng(seed);
  Time now = 0;
  int popped = 0;
  for (int step = 0; step < 20'000; ++step) {
    const auto pick = static_cast<std::size_t>(rng() % events.size());
    Tagged& e = *events[pick];
    const int pending = static_cast<int>(ref.size());
    const int action = static_cast<int>(rng() % 10);
    if (!e.scheduled() && (pending < pending_target || action < 4)) {
      // Half at few distinct times, so that ties (broken by scheduling order) are
      // common; half spread out, so that the heap's order is really exercised.
      const Time at = now + static_cast<Time>(rng() % 2 ? rng() % 8 * 100 : rng() % 100'000);
      q.push(&e, at);
      seq_of[pick] = seq;
      ref.insert({at, seq++, e.id});
    } else if (e.scheduled() && action < 2) {
      q.remove(&e);
      ref.erase({e.at(), seq_of[pick], e.id});
    } else if (!ref.empty()) {
      REQUIRE(q.next_time() == std::get<0>(*ref.begin()));
      const csp::Event* got = q.pop();
      REQUIRE(static_cast<const Tagged*>(got)->id == std::get<2>(*ref.begin()));
      REQUIRE(!got->scheduled());
      now = std::get<0>(*ref.begin());
      ref.erase(ref.begin());
      ++popped;
    }
    REQUIRE(q.size() == ref.size());
  }
  CHECK(popped > 1000);
  while (!ref.empty()) {
    REQUIRE(static_cast<const Tagged*>(q.pop())->id == std::get<2>(*ref.begin()));
    ref.erase(ref.begin());
  }
  CHECK(q.empty());
  CHECK(q.next_time() == csp::kNever);
}
}  // namespace

TEST_CASE("the event queue fires by time, then in scheduling order, with cancellations, few or many pending") {
  // 8 stays in the queue's sorted array; 40 and 500 spill into its heap.
  for (const int pending : {3, 8, 40, 500}) {
    CAPTURE(pending);
    compare_with_reference(pending, 7 + static_cast<std::uint64_t>(pending));
  }
}
