#include "csp/realtime.hpp"

#include <doctest/doctest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "net.hpp"

using csp::Process;

// These check behaviour on the wall clock, not its precision: bounds are generous,
// and speed is measured by benchmarks (docs/benchmarks.md), never here.

TEST_CASE("on the wall clock a sleeping process wakes no earlier than asked") {
  test::Net n;
  const auto start = std::chrono::steady_clock::now();  // before the clock: its time 0
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  csp::Time woke = -1;
  auto sleeper = [&]() -> Process {
    co_await csp::sleep_until(csp::milliseconds(20));
    woke = co_await csp::now();
  };
  n.k.spawn(n.p, sleeper());
  CHECK(n.k.run() == csp::Kernel::Stop::completed);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  CHECK(woke >= csp::milliseconds(20));
  CHECK(elapsed >= std::chrono::milliseconds(20));
  CHECK(elapsed < std::chrono::seconds(5));
  CHECK(clock.waits() >= 1);
}

TEST_CASE("on the wall clock work posted from another thread wakes a waiting network") {
  test::Net n;
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  csp::Channel<int> c("from outside");
  bool ended_by_poison = false;
  auto reader = [&]() -> Process {
    try {
      (void)co_await c.in().read();
    } catch (const csp::Poisoned&) {
      ended_by_poison = true;
    }
  };
  n.k.spawn(n.p, reader(), "reader");
  std::thread other([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    n.k.post([&] { c.out().poison(); });  // runs on the kernel's thread
  });
  // Nothing is scheduled: the kernel sleeps until the post wakes it (no deadlock
  // report on the wall clock, since another thread may still post).
  CHECK(n.k.run_until(csp::from_seconds(10)) == csp::Kernel::Stop::completed);
  other.join();
  CHECK(ended_by_poison);
}

TEST_CASE("on the wall clock request_stop from another thread ends the run") {
  test::Net n;
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  auto ticker = [&]() -> Process {
    for (csp::Time t = 0;; t += csp::milliseconds(1)) co_await csp::sleep_until(t);
  };
  n.k.spawn(n.p, ticker());
  std::thread other([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    n.k.request_stop();
  });
  CHECK(n.k.run_until(csp::from_seconds(10)) == csp::Kernel::Stop::stopped);
  other.join();
  CHECK(n.k.now() >= csp::milliseconds(50));
  CHECK(n.k.now() < csp::from_seconds(10));
}

// run_posts_here (the distributed hosts' kernels): a thread that runs no kernel does
// the work it posts, and what that makes ready, itself while the kernel's thread sleeps.
TEST_CASE("on the wall clock with run_posts_here a post runs what it readies on the posting thread") {
  test::Net n;
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  n.k.run_posts_here(true);
  csp::Channel<int> c("from outside");
  std::thread::id poisoned_on, woke_on;
  auto reader = [&]() -> Process {
    try {
      (void)co_await c.in().read();
    } catch (const csp::Poisoned&) {
      poisoned_on = std::this_thread::get_id();
    }
    // An event sooner than the kernel's thread would wake (never): it is woken for it.
    co_await csp::sleep_until(co_await csp::now() + csp::milliseconds(20));
    woke_on = std::this_thread::get_id();
  };
  n.k.spawn(n.p, reader(), "reader");
  std::thread::id other_id;
  std::thread other([&] {
    other_id = std::this_thread::get_id();
    // Until the kernel's thread is asleep (a post that comes while it runs is queued,
    // as without run_posts_here, and this test then proves nothing).
    while (!clock.sleeping()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    n.k.post([&] { c.out().poison(); });
  });
  CHECK(n.k.run_until(csp::from_seconds(10)) == csp::Kernel::Stop::completed);
  other.join();
  CHECK(poisoned_on == other_id);
  CHECK(woke_on == std::this_thread::get_id());
  CHECK(n.k.now() < csp::from_seconds(10));
}

TEST_CASE("on the wall clock with run_posts_here a process failing on the posting thread is thrown by run_until") {
  test::Net n;
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  n.k.run_posts_here(true);
  csp::Channel<int> c("from outside");
  auto failing = [&]() -> Process {
    try {
      (void)co_await c.in().read();
    } catch (const csp::Poisoned&) {
    }
    throw std::runtime_error("failed after the poison");
  };
  n.k.spawn(n.p, failing(), "failing");
  std::thread other([&] {
    while (!clock.sleeping()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    n.k.post([&] { c.out().poison(); });
  });
  bool failed = false;
  try {
    n.k.run_until(csp::from_seconds(10));
  } catch (const csp::ProcessFailed& e) {
    failed = std::string(e.what()).find("failed after the poison") != std::string::npos && e.process() == "failing";
  }
  other.join();
  CHECK(failed);
}

TEST_CASE("on the wall clock with run_posts_here many posts from another thread are all taken, in order") {
  test::Net n;
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  n.k.run_posts_here(true);
  // Values posted into a buffer the kernel's process drains: whether a post is run
  // on the posting thread or queued for the kernel's, each is run once, in order.
  std::vector<int> posted;
  std::vector<int> seen;
  constexpr int kPosts = 20'000;
  auto reader = [&]() -> Process {
    for (;;) {
      while (!posted.empty()) {
        seen.insert(seen.end(), posted.begin(), posted.end());
        posted.clear();
      }
      if (seen.size() == kPosts) co_return;
      co_await csp::sleep_until(co_await csp::now() + csp::microseconds(50));
    }
  };
  n.k.spawn(n.p, reader(), "reader");
  std::thread other([&] {
    for (int i = 0; i < kPosts; ++i) n.k.post([&posted, i] { posted.push_back(i); });
  });
  CHECK(n.k.run_until(csp::from_seconds(30)) == csp::Kernel::Stop::completed);
  other.join();
  REQUIRE(seen.size() == kPosts);
  bool in_order = true;
  for (int i = 0; i < kPosts; ++i) in_order = in_order && seen[static_cast<std::size_t>(i)] == i;
  CHECK(in_order);
}

TEST_CASE("on the wall clock with run_posts_here a stream of posts does not keep the kernel's thread from stopping") {
  test::Net n;
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  n.k.run_posts_here(true);
  // A process whose timer is due every 20 us (a kernel that can fall behind), and a
  // thread that posts without pause: borrowed runs are short, and give the baton back
  // when the kernel's thread wants it.
  auto ticker = [&]() -> Process {
    for (;;) co_await csp::sleep_until(co_await csp::now() + csp::microseconds(20));
  };
  n.k.spawn(n.p, ticker(), "ticker");
  std::atomic<bool> done{false};
  std::uint64_t posts = 0;
  std::thread poster([&] {
    while (!done.load()) {
      n.k.post([] {});
      ++posts;
    }
  });
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    n.k.request_stop();
  });
  CHECK(n.k.run_until(csp::from_seconds(30)) == csp::Kernel::Stop::stopped);
  CHECK(n.k.now() < csp::from_seconds(10));
  done.store(true);
  poster.join();
  stopper.join();
  CHECK(posts > 0);
}

// Kernel::when_idle: what a transport holds back to send together (csp/dds batches a
// pass's frames to a peer into one packet) runs once the kernel has run what was ready:
// at the end of the pass, after a borrowed run, and when run_until ends.
namespace {
struct IdleLog {
  std::vector<std::string> events;
  std::vector<std::thread::id> threads;
  std::vector<csp::Time> at;  // the clock's time when the idle work ran
  csp::RealtimeClock* clock = nullptr;
};
void note_idle(void* arg) {
  auto* log = static_cast<IdleLog*>(arg);
  log->events.push_back("idle");
  log->threads.push_back(std::this_thread::get_id());
  if (log->clock) log->at.push_back(log->clock->now());
}
}  // namespace

TEST_CASE("on the wall clock work asked for with when_idle runs once, when nothing more can run at that instant") {
  test::Net n;
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  IdleLog log;
  log.clock = &clock;
  auto asks = [&](std::string name, csp::Time at) -> Process {
    co_await csp::sleep_until(at);
    CHECK(n.k.runs_here());
    log.events.push_back(name);
    n.k.when_idle(&note_idle, &log);
    n.k.when_idle(&note_idle, &log);  // asked twice: runs once
  };
  n.k.spawn(n.p, asks("a", csp::milliseconds(5)), "a");
  n.k.spawn(n.p, asks("b", csp::milliseconds(5)), "b");  // the same instant as a
  n.k.spawn(n.p, asks("c", csp::milliseconds(500)), "c");
  CHECK_FALSE(n.k.runs_here());
  CHECK(n.k.run() == csp::Kernel::Stop::completed);
  // a and b, then idle once, at the end of their pass, long before c's time (not after
  // the kernel wakes for c); c's asking is served as the run ends.
  CHECK(log.events == std::vector<std::string>{"a", "b", "idle", "c", "idle"});
  REQUIRE(log.at.size() == 2);
  CHECK(log.at[0] < csp::milliseconds(500));
  CHECK(log.at[1] >= csp::milliseconds(500));
}

TEST_CASE("on the wall clock with run_posts_here work asked for with when_idle in a borrowed run runs on the posting thread as it ends") {
  test::Net n;
  csp::RealtimeClock clock;
  n.k.set_clock(&clock);
  n.k.run_posts_here(true);
  csp::Channel<int> c("from outside");
  IdleLog log;
  auto reader = [&]() -> Process {
    try {
      (void)co_await c.in().read();
    } catch (const csp::Poisoned&) {
      log.events.push_back("poisoned");
      n.k.when_idle(&note_idle, &log);
    }
  };
  n.k.spawn(n.p, reader(), "reader");
  std::thread::id other_id;
  std::vector<std::string> seen_after_post;
  std::thread other([&] {
    other_id = std::this_thread::get_id();
    while (!clock.sleeping()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    n.k.post([&] { c.out().poison(); });
    seen_after_post = log.events;  // the borrowed run, idle work included, is over
  });
  CHECK(n.k.run_until(csp::from_seconds(10)) == csp::Kernel::Stop::completed);
  other.join();
  REQUIRE(log.threads.size() == 1);
  CHECK(log.threads[0] == other_id);
  CHECK(seen_after_post == std::vector<std::string>{"poisoned", "idle"});
}
