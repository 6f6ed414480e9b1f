// csp/event.hpp: the kernel's timed events, in one queue ordered by (time, sequence).
//
// Events are ordered by (time, sequence number), so events at the same time fire in
// the order they were scheduled: this is what makes a run deterministic. An event is
// owned by whoever scheduled it (an awaiter in a coroutine frame, a link); the queue
// holds pointers with their keys and never touches an event to order it.
//
// A network keeps few events pending at once (the juggler: about 8, at most 12), and
// each is scheduled, and most are fired, within a millisecond. So the earliest events
// (up to kNear of them) sit in a short sorted array, where taking the next is O(1) and
// scheduling is a short scan; any further ones wait in a binary heap behind them.
// Every event of the array comes before every event of the heap.
#pragma once

#include <cstdint>
#include <vector>

#include "csp/time.hpp"

namespace csp {

class Kernel;
class Event;
namespace detail {
[[noreturn]] void broken_invariant(const char* file, int line, const char* what);
// The same, naming the event (its type, when it is due and when it was asked for again).
[[noreturn]] void event_scheduled_twice(const char* file, int line, const Event& e, Time again);
}

/// Something that happens at a time: a wake-up, the end of a compute, a link delivery.
class Event {
 public:
  virtual ~Event() = default;
  /// Runs at `at()`; may schedule further events and make processes ready.
  virtual void fire(Kernel& k) = 0;

  Time at() const { return at_; }
  bool scheduled() const { return where_ != kNotScheduled; }

 private:
  friend class EventQueue;
  static constexpr std::uint32_t kNotScheduled = 0xffffffffu;
  static constexpr std::uint32_t kInNear = 0xfffffffeu;
  Time at_ = 0;
  std::uint32_t where_ = kNotScheduled;  // kInNear, or its index in the heap
};

/// The pending events, earliest first.
class EventQueue {
 public:
  EventQueue() { near_.resize(2 * kNear); }

  void push(Event* e, Time at) {
    if (e->scheduled()) [[unlikely]] detail::event_scheduled_twice(__FILE__, __LINE__, *e, at);
    e->at_ = at;
    const Entry x{at, next_seq_++, e};
    if (far_.empty() || before(x, far_.front())) {
      insert_near(x);
    } else {
      push_far(x);
    }
  }
  /// Cancels a scheduled event.
  void remove(Event* e) {
    if (!e->scheduled()) [[unlikely]] detail::broken_invariant(__FILE__, __LINE__, "event not scheduled");
    if (e->where_ == Event::kInNear) {
      remove_near(e);
    } else {
      remove_far(e->where_);
    }
    e->where_ = Event::kNotScheduled;
  }
  /// The earliest event's time, kNever if there is none.
  Time next_time() const {
    return head_ != tail_ ? near_[head_].at : !far_.empty() ? far_.front().at : kNever;
  }
  /// Removes and returns the earliest event; requires !empty().
  Event* pop() {
    Event* e;
    if (head_ != tail_) {
      e = near_[head_++].e;
      if (head_ == tail_) head_ = tail_ = kNear;
    } else {
      e = far_.front().e;
      remove_far(0);
    }
    e->where_ = Event::kNotScheduled;
    return e;
  }
  bool empty() const { return head_ == tail_ && far_.empty(); }
  std::size_t size() const { return tail_ - head_ + far_.size(); }
  /// Forgets every event without firing or touching it (the kernel is shutting down).
  void clear() {
    for (std::size_t i = head_; i < tail_; ++i) near_[i].e->where_ = Event::kNotScheduled;
    for (const Entry& x : far_) x.e->where_ = Event::kNotScheduled;
    head_ = tail_ = kNear;
    far_.clear();
  }

 private:
  struct Entry {
    Time at;
    std::uint64_t seq;
    Event* e;
  };
  static constexpr std::size_t kNear = 32;
  static bool before(const Entry& a, const Entry& b) { return a.at < b.at || (a.at == b.at && a.seq < b.seq); }

  // The array: near_[head_, tail_) sorted earliest first, at most kNear entries, in a
  // buffer of 2 kNear with room on both sides: an entry goes in by moving whichever
  // side of it is shorter (most new events are soon, so that is usually the front).
  void insert_near(const Entry& x) {
    if (tail_ - head_ == kNear) {  // full: x or the array's latest goes to the heap
      if (!before(x, near_[tail_ - 1])) {
        push_far(x);
        return;
      }
      push_far(near_[--tail_]);
    }
    std::size_t p = head_;  // the first entry after x
    while (p < tail_ && !before(x, near_[p])) ++p;
    // The right side has room unless the entries end the buffer, and then, as there are
    // fewer than kNear of them in 2 kNear slots, the left side has.
    if (head_ > 0 && (p - head_ <= tail_ - p || tail_ == near_.size())) {
      for (std::size_t i = head_; i < p; ++i) near_[i - 1] = near_[i];
      --head_;
      near_[p - 1] = x;
    } else {
      for (std::size_t i = tail_; i > p; --i) near_[i] = near_[i - 1];
      ++tail_;
      near_[p] = x;
    }
    x.e->where_ = Event::kInNear;
  }
  void remove_near(const Event* e) {
    std::size_t i = head_;
    while (near_[i].e != e) ++i;
    for (; i + 1 < tail_; ++i) near_[i] = near_[i + 1];
    --tail_;
    if (head_ == tail_) head_ = tail_ = kNear;
  }

  // The heap: far_, a binary min-heap; each event knows its index.
  void push_far(const Entry& x);
  void remove_far(std::size_t i);
  void place(std::size_t i, const Entry& x) {
    far_[i] = x;
    x.e->where_ = static_cast<std::uint32_t>(i);
  }
  void sift_up(std::size_t i, Entry x);
  void sift_down(std::size_t i, Entry x);

  std::vector<Entry> near_;
  std::size_t head_ = kNear, tail_ = kNear;
  std::vector<Entry> far_;
  std::uint64_t next_seq_ = 0;
};

}  // namespace csp
