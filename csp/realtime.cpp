// csp/realtime.cpp: waiting on the wall clock.
#include "csp/realtime.hpp"

#include <boost/asio/post.hpp>
#include <sys/prctl.h>

#include <algorithm>

namespace csp {

RealtimeClock::RealtimeClock(Time late_ns) : RealtimeClock(std::chrono::steady_clock::now(), late_ns) {}

RealtimeClock::RealtimeClock(std::chrono::steady_clock::time_point epoch, Time late_ns)
    : work_(boost::asio::make_work_guard(io_)), timer_(io_), start_(epoch), late_ns_(late_ns) {}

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
    woken_.store(false);
    io_.poll();  // still take posted wake-ups
    return before;
  }
  if (spin_ns_ > 0) {
    const Time until = t == kNever ? before + spin_ns_ : std::min(t, before + spin_ns_);
    while (now() < until) {
      if (woken_.exchange(false)) {
        io_.poll();
        return now();
      }
    }
    if (t != kNever && now() >= t) return wait_until(t);  // the event is due: take the path above
  }
  // Announce the sleep, then look for a wake-up that came before it (both seq_cst:
  // wake() either sees waiting_ and posts, or its woken_ is seen here).
  waiting_.store(true);
  if (woken_.exchange(false)) {
    waiting_.store(false);
    io_.poll();
    return now();
  }
  bool fired = false;
  if (t != kNever) {
    timer_.expires_at(start_ + std::chrono::nanoseconds(t));
    timer_.async_wait([&fired](const boost::system::error_code& ec) {
      if (!ec) fired = true;
    });
  }
  // One handler: the timer, or a wake-up posted from another thread.
  io_.run_one();
  waiting_.store(false);
  if (!fired && t != kNever) {
    timer_.cancel();
    io_.poll();  // let the cancelled wait complete
  }
  const Time after = now();
  if (fired && after - t > late_ns_) ++overruns_;
  if (fired && after - t > worst_late_) worst_late_ = after - t;
  return after;
}

void RealtimeClock::wake() {
  woken_.store(true);
  if (waiting_.load()) boost::asio::post(io_, [] {});
}

}  // namespace csp
