// csp/par.hpp: PAR and PRI PAR, on the running process's processor.
//
//   co_await csp::par(producer(c.out()), consumer(c.in()));
//
// PAR starts every branch and finishes when all have. A branch inherits the parent's
// priority unless it was given one with Process::at(). A branch that ends by Poisoned
// poisons its channels, and once every branch has finished the PAR throws Poisoned in
// the parent, so poison spreads outward too; any other exception stops the kernel
// with a report naming the branch and its processor.
#pragma once

#include <coroutine>
#include <vector>

#include "csp/kernel.hpp"
#include "csp/process.hpp"

namespace csp {

namespace detail {
class ParAwaiter {
 public:
  explicit ParAwaiter(std::vector<ProcessState*> branches) : branches_(std::move(branches)) {}
  bool await_ready() const noexcept { return branches_.empty(); }
  void await_suspend(std::coroutine_handle<>);
  void await_resume() const {
    if (!join_.poisoned.empty()) throw Poisoned(join_.poisoned);
  }

 private:
  std::vector<ProcessState*> branches_;
  Join join_{nullptr, 0, {}};
};
}  // namespace detail

/// PAR over the given processes.
template <class... P>
[[nodiscard]] detail::ParAwaiter par(P&&... branches) {
  std::vector<ProcessState*> v;
  v.reserve(sizeof...(P));
  (v.push_back(Process(std::move(branches)).release()), ...);
  return detail::ParAwaiter(std::move(v));
}
/// PAR i = 0 FOR n, over a vector of processes.
[[nodiscard]] detail::ParAwaiter par(std::vector<Process> branches);
/// PRI PAR: the first branch at high priority, the others at low.
template <class P0, class... P>
[[nodiscard]] detail::ParAwaiter pri_par(P0&& first, P&&... rest) {
  return par(Process(std::move(first)).at(Priority::high),
             Process(std::move(rest)).at(Priority::low)...);
}

}  // namespace csp
