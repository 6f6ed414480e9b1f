// csp/threads.cpp: running kernels on threads of their own.
#include "csp/threads.hpp"

#include <algorithm>

namespace csp {

KernelThreads::KernelThreads(std::vector<Kernel*> kernels, Time late_ns) : kernels_(std::move(kernels)) {
  const auto epoch = std::chrono::steady_clock::now();
  for (Kernel* k : kernels_) {
    clocks_.push_back(std::make_unique<RealtimeClock>(epoch, late_ns));
    k->set_clock(clocks_.back().get());
  }
}

KernelThreads::~KernelThreads() {
  if (threads_.empty()) return;
  request_stop();
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
}

void KernelThreads::set_epoch(std::chrono::steady_clock::time_point epoch) {
  for (auto& c : clocks_) c->set_epoch(epoch);
}

void KernelThreads::start(Time until) {
  running_.store(static_cast<int>(kernels_.size()), std::memory_order_release);
  for (Kernel* k : kernels_) {
    threads_.emplace_back([this, k, until] {
      try {
        k->run_until(until);
      } catch (...) {
        {
          const std::lock_guard lock(error_mutex_);
          if (!error_) error_ = std::current_exception();
        }
        request_stop();
      }
      running_.fetch_sub(1, std::memory_order_acq_rel);
    });
  }
}

void KernelThreads::request_stop() {
  for (Kernel* k : kernels_) k->request_stop();
}

void KernelThreads::join() {
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
  const std::lock_guard lock(error_mutex_);
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

std::uint64_t KernelThreads::overruns() const {
  std::uint64_t n = 0;
  for (const auto& c : clocks_) n += c->overruns();
  return n;
}

Time KernelThreads::worst_lateness_ns() const {
  Time w = 0;
  for (const auto& c : clocks_) w = std::max(w, c->worst_lateness_ns());
  return w;
}

}  // namespace csp
