// csp/event.cpp: the event queue's far part, a binary heap behind its sorted array.
#include "csp/event.hpp"

namespace csp {

void EventQueue::push_far(const Entry& x) {
  far_.push_back(x);
  sift_up(far_.size() - 1, x);
}

void EventQueue::remove_far(std::size_t i) {
  const Entry last = far_.back();
  far_.pop_back();
  if (i == far_.size()) return;
  if (i > 0 && before(last, far_[(i - 1) / 2])) sift_up(i, last); else sift_down(i, last);
}

// Moves the hole at i up until x fits there.
void EventQueue::sift_up(std::size_t i, Entry x) {
  while (i > 0) {
    const std::size_t parent = (i - 1) / 2;
    if (!before(x, far_[parent])) break;
    place(i, far_[parent]);
    i = parent;
  }
  place(i, x);
}

// Moves the hole at i down until x fits there.
void EventQueue::sift_down(std::size_t i, Entry x) {
  const std::size_t n = far_.size();
  for (;;) {
    std::size_t c = 2 * i + 1;
    if (c >= n) break;
    if (c + 1 < n && before(far_[c + 1], far_[c])) ++c;
    if (!before(far_[c], x)) break;
    place(i, far_[c]);
    i = c;
  }
  place(i, x);
}

}  // namespace csp
