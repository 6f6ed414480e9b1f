// csp/event.hpp: the kernel's timed events, kept in one indexed binary heap.
//
// Events are ordered by (time, sequence number), so events at the same time fire in
// the order they were scheduled: this is what makes a run deterministic. An event is
// owned by whoever scheduled it (an awaiter in a coroutine frame, a link); the heap
// holds pointers and each event knows its position, so it can be cancelled in O(log n).
#pragma once

#include <cstdint>
#include <vector>

#include "csp/time.hpp"

namespace csp {

class Kernel;
namespace detail {
[[noreturn]] void broken_invariant(const char* file, int line, const char* what);
}

/// Something that happens at a time: a wake-up, the end of a compute, a link delivery.
class Event {
 public:
  virtual ~Event() = default;
  /// Runs at `at()`; may schedule further events and make processes ready.
  virtual void fire(Kernel& k) = 0;

  Time at() const { return at_; }
  bool scheduled() const { return index_ != kNotScheduled; }

 private:
  friend class EventHeap;
  static constexpr std::uint32_t kNotScheduled = 0xffffffffu;
  Time at_ = 0;
  std::uint64_t seq_ = 0;
  std::uint32_t index_ = kNotScheduled;
};

/// A min-heap of events by (time, sequence).
class EventHeap {
 public:
  void push(Event* e, Time at) {
    if (e->scheduled()) [[unlikely]] detail::broken_invariant(__FILE__, __LINE__, "event scheduled twice");
    e->at_ = at;
    e->seq_ = next_seq_++;
    heap_.push_back(e);
    e->index_ = static_cast<std::uint32_t>(heap_.size() - 1);
    sift_up(heap_.size() - 1);
  }
  /// Cancels a scheduled event.
  void remove(Event* e) {
    if (!e->scheduled()) [[unlikely]] detail::broken_invariant(__FILE__, __LINE__, "event not scheduled");
    const std::size_t i = e->index_;
    e->index_ = Event::kNotScheduled;
    Event* last = heap_.back();
    heap_.pop_back();
    if (i == heap_.size()) return;
    place(i, last);
    if (i > 0) sift_up(i);
    sift_down(last->index_);
  }
  Event* top() const { return heap_.empty() ? nullptr : heap_.front(); }
  Event* pop() {
    if (heap_.empty()) return nullptr;
    Event* e = heap_.front();
    remove(e);
    return e;
  }
  bool empty() const { return heap_.empty(); }
  std::size_t size() const { return heap_.size(); }
  /// Forgets every event without firing or touching it (the kernel is shutting down).
  void clear();

 private:
  static bool before(const Event* a, const Event* b) {
    return a->at_ < b->at_ || (a->at_ == b->at_ && a->seq_ < b->seq_);
  }
  void place(std::size_t i, Event* e) {
    heap_[i] = e;
    e->index_ = static_cast<std::uint32_t>(i);
  }
  void sift_up(std::size_t i);
  void sift_down(std::size_t i);

  std::vector<Event*> heap_;
  std::uint64_t next_seq_ = 0;
};

}  // namespace csp
