// csp/buffer.hpp: buffer processes, the paper's "small input buffer processes" (§4.4).
//
// Both sit between a writer and a reader and decouple them: the writer no longer
// waits for the reader. Place them on the reader's processor, at its input.
#pragma once

#include <cstddef>
#include <deque>
#include <optional>
#include <stdexcept>
#include <string>

#include "csp/alt.hpp"
#include "csp/channel.hpp"
#include "csp/process.hpp"

namespace csp {

/// A FIFO of `capacity` values: the writer waits only when it is full.
///   in  in : T, from the writer
///   out out: T, the oldest value held, to the reader
template <class T>
Process fifo_buffer(In<T> in, Out<T> out, std::size_t capacity) {
  if (capacity == 0) throw std::invalid_argument("fifo_buffer on channel '" + in.name() + "': capacity must be >= 1");
  std::deque<T> held;
  for (;;) {
    if (held.empty()) {
      held.push_back(co_await in.read());
      continue;
    }
    co_await alt(on(in, [&](T v) { held.push_back(std::move(v)); }).when(held.size() < capacity),
                 send(out, held.front(), [&] { held.pop_front(); }));
  }
}

/// What an overwriting buffer offers once its reader has taken the newest value.
enum class AfterTaken {
  wait,    // nothing until a newer value arrives: each value is read at most once
  repeat,  // the same value again: a reader never waits once a value has arrived
};

/// Holds only the newest value: the writer never waits, older values are dropped.
/// With `loss` > 0 each value read is dropped with that probability, as if it had been
/// lost on its way (the writer's write completed); the draws are the buffer process's
/// own seeded stream (csp::rng()), so a seed gives the same drops.
///   in  in : T, from the writer
///   out out: T, the newest value, to the reader
template <class T>
Process overwriting_buffer(In<T> in, Out<T> out, AfterTaken after = AfterTaken::wait, double loss = 0) {
  if (!(loss >= 0 && loss <= 1)) throw std::invalid_argument("overwriting_buffer on channel '" + in.name() + "': loss must be 0 to 1");
  auto lost = [loss] { return loss > 0 && static_cast<double>(rng()() >> 11) * 0x1p-53 < loss; };
  std::optional<T> newest;
  for (;;) {
    if (!newest) {
      T v = co_await in.read();
      if (!lost()) newest = std::move(v);
      continue;
    }
    // The input comes first: a value that has just arrived replaces the one offered.
    co_await pri_alt(on(in, [&](T v) { if (!lost()) newest = std::move(v); }),
                     send(out, *newest, [&] {
                       if (after == AfterTaken::wait) newest.reset();
                     }));
  }
}

}  // namespace csp
