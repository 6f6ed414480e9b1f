// csp/channel.cpp: the untyped half of channels, and the three passes of ALT.
#include "csp/channel.hpp"

#include <fmt/format.h>

#include "csp/alt.hpp"

namespace csp {

namespace {
void wake_poisoned(Waiter& slot) {
  if (!slot.proc) return;
  const Waiter x = std::exchange(slot, {});
  if (x.alt) {
    if (!x.alt->woken) x.alt->force(x.guard, true);
  } else {
    x.proc->poisoned_wake_ = true;
    detail::make_ready(x.proc);
  }
}
}  // namespace

void ChannelCore::poison() {
  if (poisoned_.exchange(true, std::memory_order_acq_rel)) return;
  if (crosses_kernels()) {
    // Each kernel wakes its own side's waiter and drops its own side's event.
    reader_kernel_->post([this] {
      reader_kernel_->cancel(&arrival_);
      arrived_ = false;
      wake_poisoned(reader_);
    });
    writer_kernel_->post([this] {
      writer_kernel_->cancel(&ack_);
      wake_poisoned(writer_);
    });
    return;
  }
  slow_ = true;
  if (link_) {
    Kernel& k = link_->end(0).kernel();
    k.cancel(&arrival_);
    k.cancel(&ack_);
    arrived_ = false;
  }
  wake_poisoned(reader_);
  wake_poisoned(writer_);
}

void ChannelCore::enable_input(AltState* alt, void* slot, int guard) {
  if (reader_.proc) misuse("ALT input", "another process is already reading it");
  if (link_) check_reader_end(*alt->proc);
  reader_ = {alt->proc, alt, slot, guard};
}

void ChannelCore::enable_output(AltState* alt, void* value, int guard) {
  if (crosses_kernels()) {
    throw std::logic_error(fmt::format(
        "ALT output on channel '{}': output guards need a channel within a processor, "
        "and this one joins processors run by different threads",
        name_));
  }
  if (link_) {
    throw std::logic_error(fmt::format(
        "ALT output on channel '{}': output guards need a channel within a processor, "
        "and this one runs over link {}",
        name_, link_->label()));
  }
  if (writer_.proc) misuse("ALT output", "another process is already writing it");
  writer_ = {alt->proc, alt, value, guard};
}

void ChannelCore::misuse(const char* op, const char* what) const {
  throw std::logic_error(fmt::format("{} on channel '{}': {} (channels are one-to-one)", op, name_, what));
}

void ChannelCore::check_reader_end_slow(const ProcessState& p) {
  const int d = link_->direction_from(*p.processor_);
  if (d < 0) {
    throw std::logic_error(fmt::format("read on channel '{}': reader on processor '{}' is at neither end of link {}",
                                       name_, p.processor_->name(), link_->label()));
  }
  if (!crosses_kernels() && dir_ >= 0 && d == dir_) {
    throw std::logic_error(fmt::format("read on channel '{}': reader and writer are both on processor '{}'",
                                       name_, p.processor_->name()));
  }
  if (crosses_kernels() || dir_ >= 0) reader_checked_ = p.processor_;
}

int ChannelCore::writer_direction_slow(const ProcessState& p) {
  const int d = link_->direction_from(*p.processor_);
  if (d < 0) {
    throw std::logic_error(fmt::format("write on channel '{}': writer on processor '{}' is at neither end of link {}",
                                       name_, p.processor_->name(), link_->label()));
  }
  if (!crosses_kernels() && reader_.proc && link_->direction_from(*reader_.proc->processor_) == d) {
    throw std::logic_error(fmt::format("write on channel '{}': reader and writer are both on processor '{}'",
                                       name_, p.processor_->name()));
  }
  if (crosses_kernels() || reader_.proc) {
    writer_checked_ = p.processor_;
    writer_dir_ = d;
  }
  return d;
}

void ChannelCore::acknowledge() {
  arrived_ = false;
  if (crosses_kernels()) {
    const Time now = reader_kernel_->now();
    const Time at = link_ ? link_->acknowledge(dir_, now) : now;
    writer_kernel_->post([this, at] { writer_kernel_->schedule(&ack_, at); });
    return;
  }
  Kernel& k = link_->end(0).kernel();
  k.schedule(&ack_, link_->acknowledge(dir_, k.now()));
}

void ChannelCore::AckEvent::fire(Kernel&) {
  const Waiter w = std::exchange(ch->writer_, {});
  if (w.proc) detail::make_ready(w.proc);
}

namespace detail {

bool AltRun::pass1(GuardBase* const* g, std::size_t n, bool fair) {
  ProcessState& p = current();
  const Kernel& k = p.processor_->kernel();
  const std::size_t start = fair && n ? p.alt_rotation_ % n : 0;
  for (std::size_t j = 0, i = start; j < n; ++j, i = i + 1 == n ? 0 : i + 1) {
    if (g[i]->enabled_ && g[i]->ready(k, p)) {
      g[i]->commit();
      chosen_ = static_cast<int>(i);
      return true;
    }
  }
  return false;
}

void AltRun::pass2(GuardBase* const* g, std::size_t n) {
  ProcessState& p = current();
  Kernel& k = p.processor_->kernel();
  state_.proc = &p;
  state_.guards = g;
  state_.guard_count = n;
  std::size_t i = 0;
  try {
    for (; i < n; ++i) {
      if (g[i]->enabled_) g[i]->enable(&state_, static_cast<int>(i), k, p);
    }
  } catch (...) {
    for (std::size_t j = 0; j < i; ++j) {
      if (g[j]->enabled_) g[j]->disable(&state_, k);
    }
    throw;
  }
  suspended_ = true;
  p.wait_ = WaitKind::alt;
  p.wait_object_ = &state_;
}

std::size_t AltRun::pass3(GuardBase* const* g, std::size_t n, bool fair) {
  ProcessState& p = current();
  if (suspended_) {
    Kernel& k = p.processor_->kernel();
    for (std::size_t i = 0; i < n; ++i) {
      if (g[i]->enabled_) g[i]->disable(&state_, k);
    }
    chosen_ = state_.chosen;
    if (state_.chosen_poisoned) throw Poisoned(g[chosen_]->channel()->name());
  }
  if (fair) p.alt_rotation_ = static_cast<std::uint32_t>(chosen_ + 1);
  return static_cast<std::size_t>(chosen_);
}

}  // namespace detail
}  // namespace csp
