// csp/alt.hpp: ALT and PRI ALT over input, output, timer and SKIP guards.
//
//   const std::size_t i = co_await csp::pri_alt(
//       csp::on(stop, [&](csp::Signal) { running = false; }),
//       csp::on(command, [&](const Torque& t) { apply(t); }).when(armed),
//       csp::after(deadline, [&] { torque_off(); }));
//
// An ALT runs in three passes:
//   pass 1 - look for a ready guard (enabled, and its partner there, its time come,
//            or SKIP): PRI ALT looks in the order written, a fair ALT starts after
//            the guard it chose last time; the first found is taken without waiting;
//   pass 2 - otherwise register every enabled guard with its channel or timer and wait;
//            the first partner to arrive, or the first timer due, chooses its guard;
//   pass 3 - withdraw every guard, then run the chosen guard's body.
// co_await returns the index of the chosen guard, in the order written. Bodies are
// plain functions; a body that has to communicate sets state for the code after.
// An ALT with no enabled guard waits for ever (occam's STOP).
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "csp/channel.hpp"
#include "csp/kernel.hpp"

namespace csp {

/// One guard of an ALT.
struct GuardBase {
  bool enabled_ = true;
  virtual ~GuardBase() = default;
  /// Whether taking this guard now needs no waiting.
  virtual bool ready(const Kernel& k, const ProcessState& p) const = 0;
  /// Completes the guard's communication now; requires ready().
  virtual void commit() = 0;
  virtual void enable(AltState* alt, int index, Kernel& k, const ProcessState& p) = 0;
  virtual void disable(AltState* alt, Kernel& k) = 0;
  virtual void run_body() = 0;
  virtual std::string describe() const = 0;
  /// The channel of an input or output guard, else nullptr.
  virtual const ChannelCore* channel() const { return nullptr; }
  /// Whether the guard reads its channel (input) rather than writes it.
  virtual bool reads() const { return false; }
};

namespace detail {
struct NoBody {};

template <class F, class... A>
void call_body(F& f, A&&... a) {
  if constexpr (std::is_same_v<F, NoBody>) {
  } else if constexpr (std::is_invocable_v<F&, A...>) {
    f(std::forward<A>(a)...);
  } else {
    f();
  }
}

template <class D>
struct Guard : GuardBase {
  /// The guard's boolean pre-condition (occam's `cond & c ? x`).
  D&& when(bool condition) && {
    enabled_ = condition;
    return std::move(static_cast<D&>(*this));
  }
};
}  // namespace detail

/// Input guard: ready when a writer is waiting (or a message has arrived on the link).
template <class T, class F>
struct InputGuard final : detail::Guard<InputGuard<T, F>> {
  InputGuard(Channel<T>* c, F f) : ch(c), body(std::move(f)) {}
  InputGuard(InputGuard&& o) noexcept : detail::Guard<InputGuard>(o), ch(o.ch), body(std::move(o.body)) {}
  Channel<T>* ch;
  F body;
  std::optional<T> slot;

  /// Before pass 1: the ALT's process must be able to hold this end (enabled guards only).
  void claim(ProcessState& p) {
    if (this->enabled_) ch->hold_reader(p);
  }
  bool ready(const Kernel&, const ProcessState&) const override { return ch->input_ready(); }
  void commit() override { ch->take(slot); }
  void enable(AltState* alt, int i, Kernel&, const ProcessState&) override {
    ch->enable_input(alt, &slot, i);
  }
  void disable(AltState* alt, Kernel&) override { ch->disable_input(alt); }
  void run_body() override { detail::call_body(body, std::move(*slot)); }
  std::string describe() const override { return "input '" + ch->name() + "'"; }
  const ChannelCore* channel() const override { return ch; }
  bool reads() const override { return true; }
};

/// Output guard: ready when the reader is waiting. Channels within one kernel, without
/// a link, only: an enabled one on any other channel throws std::logic_error.
template <class T, class F>
struct OutputGuard final : detail::Guard<OutputGuard<T, F>> {
  OutputGuard(Channel<T>* c, T v, F f) : ch(c), value(std::move(v)), body(std::move(f)) {}
  Channel<T>* ch;
  T value;
  F body;

  /// Before pass 1: refused on a link or between kernels whatever the reader is doing
  /// (taken because the reader happened to wait, it would skip the link), and the end
  /// must be the ALT's process's to hold. Enabled guards only.
  void claim(ProcessState& p) {
    if (!this->enabled_) return;
    ch->check_output_guard();
    ch->hold_writer(p);
  }
  bool ready(const Kernel&, const ProcessState&) const override { return ch->output_ready(); }
  void commit() override { ch->give(value); }
  void enable(AltState* alt, int i, Kernel&, const ProcessState&) override {
    ch->enable_output(alt, &value, i);
  }
  void disable(AltState* alt, Kernel&) override { ch->disable_output(alt); }
  void run_body() override { detail::call_body(body); }
  std::string describe() const override { return "output '" + ch->name() + "'"; }
  const ChannelCore* channel() const override { return ch; }
};

/// Timer guard: ready at the first TIMER tick at or after `at`.
template <class F>
struct TimerGuard final : detail::Guard<TimerGuard<F>> {
  TimerGuard(Time t, F f) : at(t), body(std::move(f)) {}
  TimerGuard(TimerGuard&& o) noexcept : detail::Guard<TimerGuard>(o), at(o.at), body(std::move(o.body)) {}
  Time at;
  F body;
  struct Wake final : Event {
    AltState* alt = nullptr;
    int index = 0;
    void fire(Kernel& k) override {
      if (alt->woken) return;
      alt->proc->count_wakeup(k.now() - at());
      alt->force(index);
    }
  } wake;

  void claim(ProcessState&) {}
  Time due(const ProcessState& p) const { return round_up(at, p.processor_->tick(p.priority_)); }
  bool ready(const Kernel& k, const ProcessState& p) const override { return due(p) <= k.now(); }
  void commit() override {}
  void enable(AltState* alt, int i, Kernel& k, const ProcessState& p) override {
    wake.alt = alt;
    wake.index = i;
    k.schedule(&wake, due(p));
  }
  void disable(AltState*, Kernel& k) override { k.cancel(&wake); }
  void run_body() override { detail::call_body(body); }
  std::string describe() const override { return "timer at " + std::to_string(at) + " ns"; }
};

/// SKIP guard: always ready.
template <class F>
struct SkipGuard final : detail::Guard<SkipGuard<F>> {
  explicit SkipGuard(F f) : body(std::move(f)) {}
  F body;
  void claim(ProcessState&) {}
  bool ready(const Kernel&, const ProcessState&) const override { return true; }
  void commit() override {}
  void enable(AltState*, int, Kernel&, const ProcessState&) override {}
  void disable(AltState*, Kernel&) override {}
  void run_body() override { detail::call_body(body); }
  std::string describe() const override { return "SKIP"; }
};

/// `c ? x` as a guard; `body(x)` runs if it is chosen.
template <class T, class F = detail::NoBody>
InputGuard<T, F> on(const In<T>& in, F body = {}) {
  return InputGuard<T, F>(&in.channel(), std::move(body));
}
/// `c ! v` as a guard; `body()` runs once the reader has taken v.
template <class T, class F = detail::NoBody>
OutputGuard<T, F> send(const Out<T>& out, T value, F body = {}) {
  return OutputGuard<T, F>(&out.channel(), std::move(value), std::move(body));
}
/// `TIM ? AFTER t` as a guard.
template <class F = detail::NoBody>
TimerGuard<F> after(Time t, F body = {}) {
  return TimerGuard<F>(t, std::move(body));
}
/// `SKIP` as a guard.
template <class F = detail::NoBody>
SkipGuard<F> skip(F body = {}) {
  return SkipGuard<F>(std::move(body));
}

namespace detail {

/// The three passes of an ALT over an array of guards (channel.cpp), for the
/// replicated ALT; AltAwaiter unrolls its own and keeps only the state here.
class AltRun {
 protected:
  bool pass1(GuardBase* const* g, std::size_t n, bool fair);
  void pass2(GuardBase* const* g, std::size_t n);
  std::size_t pass3(GuardBase* const* g, std::size_t n, bool fair);

  AltState state_;
  int chosen_ = -1;
  bool suspended_ = false;
};

/// An ALT over guards written out: the passes are unrolled over the guards' own
/// (final) types, so enabling, checking and withdrawing a guard is a direct call. The
/// array of GuardBase pointers is filled only when the ALT waits, for the deadlock
/// report and the poison message.
template <bool Fair, class... G>
class AltAwaiter : AltRun {
 public:
  static constexpr std::size_t kN = sizeof...(G);
  explicit AltAwaiter(G&&... g) : guards_(std::move(g)...) {}
  AltAwaiter(const AltAwaiter&) = delete;

  bool await_ready() {
    proc_ = &current();
    std::apply([this](auto&... g) { (g.claim(*proc_), ...); }, guards_);
    const Kernel& k = proc_->processor_->kernel();
    if constexpr (Fair) {  // pass 1, starting after the guard chosen last time
      std::size_t i = proc_->alt_rotation_ % kN;
      for (std::size_t j = 0; j < kN; ++j, i = i + 1 == kN ? 0 : i + 1) {
        if (visit(i, [&](auto& g) { return take_if_ready(g, k); })) {
          chosen_ = static_cast<int>(i);
          return true;
        }
      }
      return false;
    } else {  // pass 1, in the order written
      return [&]<std::size_t... I>(std::index_sequence<I...>) {
        return ((take_if_ready(std::get<I>(guards_), k) && (chosen_ = static_cast<int>(I), true)) || ...);
      }(std::make_index_sequence<kN>{});
    }
  }
  void await_suspend(std::coroutine_handle<>) {  // pass 2
    ProcessState& p = *proc_;
    Kernel& k = p.processor_->kernel();
    std::apply([this](auto&... g) {
      std::size_t i = 0;
      ((ptrs_[i++] = &g), ...);
    }, guards_);
    state_.proc = &p;
    state_.guards = ptrs_.data();
    state_.guard_count = kN;
    int enabled = 0;
    try {
      [&]<std::size_t... I>(std::index_sequence<I...>) {
        ((enable_one<I>(k, p), ++enabled), ...);
      }(std::make_index_sequence<kN>{});
    } catch (...) {
      [&]<std::size_t... I>(std::index_sequence<I...>) {
        ((static_cast<int>(I) < enabled ? disable_one<I>(k) : void()), ...);
      }(std::make_index_sequence<kN>{});
      throw;
    }
    suspended_ = true;
    p.wait_ = WaitKind::alt;
    p.wait_object_ = &state_;
  }
  std::size_t await_resume() {  // pass 3
    if (suspended_) {
      Kernel& k = proc_->processor_->kernel();
      [&]<std::size_t... I>(std::index_sequence<I...>) { (disable_one<I>(k), ...); }(std::make_index_sequence<kN>{});
      chosen_ = state_.chosen;
      if (state_.chosen_poisoned) [[unlikely]] throw Poisoned(ptrs_[static_cast<std::size_t>(chosen_)]->channel()->name());
    }
    if constexpr (Fair) proc_->alt_rotation_ = static_cast<std::uint32_t>(chosen_ + 1);
    const auto i = static_cast<std::size_t>(chosen_);
    visit(i, [](auto& g) {
      g.run_body();
      return true;
    });
    return i;
  }

 private:
  template <class Guard>
  bool take_if_ready(Guard& g, const Kernel& k) {
    if (!g.enabled_ || !g.ready(k, *proc_)) return false;
    g.commit();
    return true;
  }
  template <std::size_t I>
  void enable_one(Kernel& k, const ProcessState& p) {
    auto& g = std::get<I>(guards_);
    if (g.enabled_) g.enable(&state_, static_cast<int>(I), k, p);
  }
  template <std::size_t I>
  void disable_one(Kernel& k) {
    auto& g = std::get<I>(guards_);
    if (g.enabled_) g.disable(&state_, k);
  }
  // Calls f on guard i (a run-time index).
  template <class F>
  bool visit(std::size_t i, F&& f) {
    return [&]<std::size_t... I>(std::index_sequence<I...>) {
      return ((i == I && f(std::get<I>(guards_))) || ...);
    }(std::make_index_sequence<kN>{});
  }

  std::tuple<G...> guards_;
  std::array<GuardBase*, kN> ptrs_{};
  ProcessState* proc_ = nullptr;
};

/// ALT i = 0 FOR n: c[i] ? x, over a vector of inputs.
template <bool Fair, class T>
class ReplicatedAlt : AltRun {
 public:
  explicit ReplicatedAlt(const std::vector<In<T>>& ins) {
    guards_.reserve(ins.size());
    for (const In<T>& in : ins) guards_.emplace_back(&in.channel(), NoBody{});
  }
  ReplicatedAlt(const ReplicatedAlt&) = delete;

  bool await_ready() {
    ProcessState& p = current();
    ptrs_.reserve(guards_.size());
    for (auto& g : guards_) {
      g.claim(p);
      ptrs_.push_back(&g);
    }
    return pass1(ptrs_.data(), ptrs_.size(), Fair);
  }
  void await_suspend(std::coroutine_handle<>) { pass2(ptrs_.data(), ptrs_.size()); }
  /// The index of the channel read, and its value.
  std::pair<std::size_t, T> await_resume() {
    const std::size_t i = pass3(ptrs_.data(), ptrs_.size(), Fair);
    return {i, std::move(*guards_[i].slot)};
  }

 private:
  std::vector<InputGuard<T, NoBody>> guards_;
  std::vector<GuardBase*> ptrs_;
};

}  // namespace detail

/// PRI ALT: when several guards are ready, the first written wins.
template <class... G>
[[nodiscard]] detail::AltAwaiter<false, std::remove_cvref_t<G>...> pri_alt(G&&... g) {
  static_assert(sizeof...(G) > 0, "pri_alt needs at least one guard");
  return detail::AltAwaiter<false, std::remove_cvref_t<G>...>(std::move(g)...);
}
/// ALT, fair: a guard that stays ready is chosen within one round of the others.
template <class... G>
[[nodiscard]] detail::AltAwaiter<true, std::remove_cvref_t<G>...> alt(G&&... g) {
  static_assert(sizeof...(G) > 0, "alt needs at least one guard");
  return detail::AltAwaiter<true, std::remove_cvref_t<G>...>(std::move(g)...);
}

}  // namespace csp

namespace csp {
/// PRI ALT i = 0 FOR n: reads from the first ready input; returns {i, value}.
template <class T>
[[nodiscard]] detail::ReplicatedAlt<false, T> pri_alt_read(const std::vector<In<T>>& ins) {
  return detail::ReplicatedAlt<false, T>(ins);
}
/// Fair ALT i = 0 FOR n: reads from a ready input; returns {i, value}.
template <class T>
[[nodiscard]] detail::ReplicatedAlt<true, T> alt_read(const std::vector<In<T>>& ins) {
  return detail::ReplicatedAlt<true, T>(ins);
}
}  // namespace csp
