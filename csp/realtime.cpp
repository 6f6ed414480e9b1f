// csp/realtime.cpp: waiting on the wall clock.
#include "csp/realtime.hpp"

#include <boost/asio/post.hpp>
#include <sys/prctl.h>

namespace csp {

RealtimeClock::RealtimeClock(Time late_ns)
    : work_(boost::asio::make_work_guard(io_)), timer_(io_), start_(std::chrono::steady_clock::now()), late_ns_(late_ns) {
  // Linux lets a sleeping thread's timers fire up to 50 µs late by default ("slack"),
  // to batch wake-ups; a 1 kHz control loop wants them on time.
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
}

Time RealtimeClock::now() const {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start_).count();
}

Time RealtimeClock::wait_until(Time t) {
  ++waits_;
  const Time before = now();
  if (t != kNever && before >= t) {
    const Time late = before - t;  // behind already: count it, do not sleep
    if (late > late_ns_) ++overruns_;
    if (late > worst_late_) worst_late_ = late;
    io_.poll();  // still take posted wake-ups
    return before;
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
  boost::asio::post(io_, [] {});
}

}  // namespace csp
