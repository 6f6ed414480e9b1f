// csp/threads.hpp: several kernels on the wall clock, one thread each.
//
// In real time a network's processors can be split over kernels (topology::Network
// does the split); each kernel then runs on a thread of its own, waiting on its own
// RealtimeClock. The clocks share one epoch, so a time means the same on every
// thread, and channels between kernels carry their messages by Kernel::post
// (csp/channel.hpp). The first failure on any thread stops them all.
#pragma once

#include <atomic>
#include <chrono>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "csp/kernel.hpp"
#include "csp/realtime.hpp"

namespace csp {

class KernelThreads {
 public:
  /// Gives each kernel a RealtimeClock with a common epoch (now). `late_ns` as for
  /// RealtimeClock. The kernels must outlive this object.
  explicit KernelThreads(std::vector<Kernel*> kernels, Time late_ns = microseconds(500));
  /// Moves every clock's time 0 to `epoch` (a distributed run's agreed start,
  /// csp/dds/host.hpp); before start().
  void set_epoch(std::chrono::steady_clock::time_point epoch);
  ~KernelThreads();
  KernelThreads(const KernelThreads&) = delete;
  KernelThreads& operator=(const KernelThreads&) = delete;

  /// Starts one thread per kernel, each running its kernel until time `until`.
  void start(Time until);
  /// Makes every kernel stop at its next wake-up; safe from any thread.
  void request_stop();
  /// Waits for every thread; rethrows the first exception a kernel threw.
  void join();
  /// Whether any thread is still running.
  bool running() const { return running_.load(std::memory_order_acquire) > 0; }

  /// The common wall clock, ns since the epoch.
  Time now() const { return clocks_.front()->now(); }
  std::size_t size() const { return kernels_.size(); }
  RealtimeClock& clock(std::size_t i) { return *clocks_[i]; }
  Kernel& kernel(std::size_t i) { return *kernels_[i]; }
  /// Summed over the clocks.
  std::uint64_t overruns() const;
  /// The worst over the clocks.
  Time worst_lateness_ns() const;

 private:
  std::vector<Kernel*> kernels_;
  std::vector<std::unique_ptr<RealtimeClock>> clocks_;
  std::vector<std::thread> threads_;
  std::atomic<int> running_{0};
  std::mutex error_mutex_;
  std::exception_ptr error_;
};

}  // namespace csp
