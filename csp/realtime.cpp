// csp/realtime.cpp: waiting on the wall clock.
#include "csp/realtime.hpp"

#include <linux/futex.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <ctime>

namespace csp {

namespace {

// Sleeps while `*word` is 0, until woken or until `deadline` (CLOCK_MONOTONIC, the
// clock of std::chrono::steady_clock; nullptr: no deadline). Spurious returns are fine:
// the caller looks at the time and the word again.
void futex_wait(std::atomic<std::uint32_t>* word, const timespec* deadline) {
  // FUTEX_WAIT_BITSET takes an absolute deadline, FUTEX_WAIT a relative one.
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(word), FUTEX_WAIT_BITSET_PRIVATE, 0U, deadline, nullptr,
          FUTEX_BITSET_MATCH_ANY);
}

void futex_wake(std::atomic<std::uint32_t>* word) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(word), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
}

}  // namespace

static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t) && std::atomic<std::uint32_t>::is_always_lock_free,
              "the futex word is an atomic<uint32_t>");

RealtimeClock::RealtimeClock(Time late_ns) : RealtimeClock(std::chrono::steady_clock::now(), late_ns) {}

RealtimeClock::RealtimeClock(std::chrono::steady_clock::time_point epoch, Time late_ns)
    : start_(epoch), late_ns_(late_ns) {}

Time RealtimeClock::now() const {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start_).count();
}

Time RealtimeClock::wait_until(Time t) {
  if (!slack_set_) {
    // Linux lets a sleeping thread's timers fire up to 50 µs late by default ("slack"),
    // to batch wake-ups; a 1 kHz control loop wants them on time.
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
    slack_set_ = true;
  }
  ++waits_;
  const Time before = now();
  if (t != kNever && before >= t) {
    const Time late = before - t;  // behind already: count it, do not sleep
    if (late > late_ns_) ++overruns_;
    if (late > worst_late_) worst_late_ = late;
    woken_.store(0);  // the kernel looks for posted work after every wait
    return before;
  }
  if (spin_ns_ > 0) {
    const Time until = t == kNever ? before + spin_ns_ : std::min(t, before + spin_ns_);
    while (now() < until) {
      if (woken_.exchange(0) != 0) return now();
    }
    if (t != kNever && now() >= t) return wait_until(t);  // the event is due: take the path above
  }
  // Announce the sleep, then look for a wake-up that came before it (both seq_cst:
  // wake() either sees waiting_ and wakes the futex, or its woken_ is seen here; one
  // that comes between this look and the sleep makes the futex's word 1, and the
  // kernel does not sleep on it).
  waiting_.store(true);
  bool fired = false;
  if (woken_.exchange(0) == 0) {
    if (t == kNever) {
      futex_wait(&woken_, nullptr);
    } else {
      const auto due = (start_ + std::chrono::nanoseconds(t)).time_since_epoch();
      const auto s = std::chrono::duration_cast<std::chrono::seconds>(due);
      const timespec deadline{static_cast<std::time_t>(s.count()), static_cast<long>((due - s).count())};
      futex_wait(&woken_, &deadline);
    }
    fired = t != kNever && woken_.load() == 0 && now() >= t;
  }
  waiting_.store(false);
  woken_.store(0);
  const Time after = now();
  if (fired && after - t > late_ns_) ++overruns_;
  if (fired && after - t > worst_late_) worst_late_ = after - t;
  return after;
}

void RealtimeClock::wake() {
  // Only the first wake-up since the kernel last looked needs the system call.
  if (woken_.exchange(1) == 0 && waiting_.load()) futex_wake(&woken_);
}

}  // namespace csp
