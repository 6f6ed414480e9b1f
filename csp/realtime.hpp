// csp/realtime.hpp: the wall clock for the kernel, sleeping on a futex.
//
// The kernel asks its Clock to wait for the next event; this one sleeps on a futex
// with the event's wall time as its deadline, until then or until another thread
// posts work (Kernel::post calls wake()). No busy waiting: an idle network sleeps.
// One system call to sleep, one to wake, and none for a wake-up that comes while the
// kernel is busy (a Boost.Asio io_context, before, took seven: docs/benchmarks.md).
// When the kernel is late for an event (the machine fell behind), the lateness is
// counted rather than time stretched: events fire as soon as possible, and overruns()
// and worst_lateness_ns() say how far behind it was.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>

#include "csp/kernel.hpp"

namespace csp {

class RealtimeClock final : public Clock {
 public:
  /// Time 0 is now. `late_ns`: lateness above this counts as an overrun.
  explicit RealtimeClock(Time late_ns = microseconds(500));
  /// Time 0 is `epoch`: clocks that share it agree on every time (one per thread).
  RealtimeClock(std::chrono::steady_clock::time_point epoch, Time late_ns);

  /// Moves time 0 to `epoch`; only before the kernel runs on this clock (the clock can
  /// be given to the kernel first, so that posts from other threads find it).
  void set_epoch(std::chrono::steady_clock::time_point epoch) { start_ = epoch; }

  Time now() const override;
  Time wait_until(Time t) override;
  void wake() override;

  /// Before sleeping, watch for a wake-up for up to `ns` (0, the default: never). A
  /// cross-thread message then costs no sleep and wake of the thread (tens of µs on a
  /// virtual machine) but the CPU spins: for latency experiments, not the default.
  void set_spin(Time ns) { spin_ns_ = ns; }

  std::uint64_t waits() const { return waits_; }
  /// Whether the kernel's thread is asleep in wait_until now; safe from any thread.
  bool sleeping() const { return waiting_.load(); }
  std::uint64_t overruns() const { return overruns_; }
  Time worst_lateness_ns() const { return worst_late_; }

 private:
  std::chrono::steady_clock::time_point start_;
  Time late_ns_;
  std::uint64_t waits_ = 0;
  std::uint64_t overruns_ = 0;
  Time worst_late_ = 0;
  bool slack_set_ = false;  // the timer slack is per thread: set by the thread that waits
  // wake() makes the system call only while wait_until sleeps (waiting_); a wake-up
  // that comes while the kernel is busy just makes its next wait return at once.
  // woken_ is the futex's word: 1 from a wake() until the kernel's next look.
  std::atomic<bool> waiting_{false};
  std::atomic<std::uint32_t> woken_{0};
  Time spin_ns_ = 0;
};

}  // namespace csp
