// csp/kernel.cpp: the scheduler loop, processors' CPU model, timers and the deadlock report.
#include "csp/kernel.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <unordered_map>
#include <unordered_set>

#include "csp/alt.hpp"
#include "csp/channel.hpp"
#include "csp/link.hpp"
#include "csp/par.hpp"
#include "csp/trace.hpp"

namespace csp {

namespace {

#define CSP_CHECK(cond) \
  do {                  \
    if (!(cond)) [[unlikely]] detail::broken_invariant(__FILE__, __LINE__, #cond); \
  } while (0)

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

std::uint64_t fnv1a(std::string_view s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

constexpr std::uint64_t kLinkLaneBase = 1ull << 40;

std::string format_time(Time t) { return fmt::format("{:.9f} s", seconds(t)); }

const char* priority_name(Priority p) { return p == Priority::high ? "high" : "low"; }

}  // namespace

// ---- events ---------------------------------------------------------------------------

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

// ---- processors -----------------------------------------------------------------------

ProcessorKind ProcessorKind::t800() { return {"t800", 4, 10.0, 1.5, 1'000, 64'000}; }
ProcessorKind ProcessorKind::host() { return {"host", 64, 1000.0, 1000.0, 1, 1}; }

Processor::Processor(Kernel* k, std::string name, ProcessorKind kind, std::size_t index)
    : kernel_(k), name_(std::move(name)), kind_(std::move(kind)), index_(index),
      links_(static_cast<std::size_t>(kind_.max_links), nullptr) {}

Time Processor::duration(Cost c) const {
  // ops / (ops per µs) = µs; × 1000 = ns.
  const double ns = static_cast<double>(c.ns) + c.ops * 1e3 / kind_.mips + c.flops * 1e3 / kind_.mflops;
  return round_ns(ns);
}

// ---- processes ------------------------------------------------------------------------

namespace detail {

void broken_invariant(const char* file, int line, const char* what) {
  std::fprintf(stderr, "%s:%d: broken invariant: %s\n", file, line, what);
  std::abort();
}

void on_finished(ProcessState* p) noexcept {
  Kernel& k = p->processor_->kernel();
  if (p->error_) {
    try {
      std::rethrow_exception(p->error_);
    } catch (const Poisoned& e) {
      for (const PortRef& port : p->ports_) port.channel->poison();
      if (p->join_ && p->join_->poisoned.empty()) p->join_->poisoned = e.channel();
      if (!p->caller_) p->error_ = nullptr;
    } catch (const std::exception& e) {
      if (!p->caller_) {
        k.fail(fmt::format("process '{}' on processor '{}' failed at t={}: {}", p->name(),
                           p->processor_->name(), format_time(k.now()), e.what()),
               p);
      }
    } catch (...) {
      if (!p->caller_) {
        k.fail(fmt::format("process '{}' on processor '{}' failed at t={}: unknown exception",
                           p->name(), p->processor_->name(), format_time(k.now())),
               p);
      }
    }
  }
  if (ProcessState* caller = p->caller_) {
    caller->error_ = p->error_;  // rethrown where the caller awaited the call
    make_ready(caller);
  } else if (Join* j = p->join_) {
    if (--j->remaining == 0) make_ready(j->parent);
  }
  k.unlink(p);
  p->handle_.destroy();
}

}  // namespace detail

void ProcessState::count_wakeup(std::int64_t late_ns) {
  ++timed_wakeups_;
  if (late_ns > detail::kLateWakeup) ++late_wakeups_;
  worst_wakeup_late_ = std::max(worst_wakeup_late_, late_ns);
}

const std::string& ProcessState::name() const {
  if (name_.empty()) {
    if (join_) {
      name_ = join_->parent->name() + "." + std::to_string(branch_);
    } else if (caller_) {
      name_ = caller_->name();
    } else {
      name_ = "process" + std::to_string(id_);
    }
  }
  return name_;
}

namespace {
// Coroutine frames in size classes of 64 bytes up to 2 KiB, recycled per thread:
// PAR starts and ends processes at a high rate. Sanitizer builds use the heap
// directly, so that use-after-free stays visible.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kPoolFrames = false;
#else
constexpr bool kPoolFrames = true;
#endif
constexpr std::size_t kFrameClass = 64;
constexpr std::size_t kFrameClasses = 32;
struct FramePool {
  std::vector<void*> free[kFrameClasses];
  ~FramePool() {
    for (auto& list : free) {
      for (void* p : list) ::operator delete(p);
    }
  }
};
thread_local FramePool t_frames;
}  // namespace

void* ProcessState::operator new(std::size_t n) {
  const std::size_t c = (n + kFrameClass - 1) / kFrameClass;
  if (!kPoolFrames || c >= kFrameClasses) return ::operator new(n);
  auto& list = t_frames.free[c];
  if (list.empty()) return ::operator new(c * kFrameClass);
  void* p = list.back();
  list.pop_back();
  return p;
}

void ProcessState::operator delete(void* p, std::size_t n) noexcept {
  const std::size_t c = (n + kFrameClass - 1) / kFrameClass;
  if (!kPoolFrames || c >= kFrameClasses) return ::operator delete(p);
  t_frames.free[c].push_back(p);
}

namespace detail {

void start_call(ProcessState* child) {
  ProcessState& parent = current();
  child->caller_ = &parent;
  if (!child->priority_set_) child->priority_ = parent.priority_;
  parent.wait_ = WaitKind::call;
  parent.wait_object_ = child;
  parent.processor_->kernel().start(child, *parent.processor_);
}

void ParAwaiter::await_suspend(std::coroutine_handle<>) {
  ProcessState& parent = current();
  join_ = {&parent, branches_.size(), {}};
  parent.wait_ = WaitKind::join;
  parent.wait_object_ = &join_;
  Kernel& k = parent.processor_->kernel();
  std::size_t i = 0;
  for (ProcessState* b : branches_) {
    b->join_ = &join_;
    if (!b->priority_set_) b->priority_ = parent.priority_;
    b->branch_ = static_cast<std::uint32_t>(i++);
    k.start(b, *parent.processor_);
  }
}

Time NowAwaiter::await_resume() const {
  const ProcessState& p = current();
  const Time tick = p.processor_->tick(p.priority_);
  const Time t = p.processor_->kernel().now();
  return tick <= 1 ? t : t - t % tick;
}

bool SleepAwaiter::await_ready() {
  const ProcessState& p = current();
  until_ = round_up(until_, p.processor_->tick(p.priority_));
  return until_ <= p.processor_->kernel().now();
}

void SleepAwaiter::await_suspend(std::coroutine_handle<>) {
  ProcessState& p = current();
  proc_ = &p;
  p.wait_ = WaitKind::timer;
  p.wait_object_ = this;
  p.processor_->kernel().schedule(this, until_);
}

void SleepAwaiter::fire(Kernel& k) {
  proc_->count_wakeup(k.now() - until_);
  make_ready(proc_);
}

bool ComputeAwaiter::await_ready() {
  const ProcessState& p = current();
  duration_ = p.processor_->duration(cost_);
  return duration_ <= 0;
}

void ComputeAwaiter::await_suspend(std::coroutine_handle<>) {
  ProcessState& p = current();
  proc_ = &p;
  p.wait_ = WaitKind::compute;
  p.wait_object_ = this;
  Processor& c = *p.processor_;
  const int level = static_cast<int>(p.priority_);
  if (c.can_run(p.priority_) && c.holder_[level] == nullptr) {
    begin(c.kernel(), c.kernel().now());
  } else {
    c.waiting_[level].push_back(this);
  }
}

void ComputeAwaiter::begin(Kernel& k, Time now) {
  Processor& c = *proc_->processor_;
  const int level = static_cast<int>(proc_->priority_);
  c.set_holder(level, this);
  if (level == 0) {
    ComputeAwaiter* low = c.holder_[1];
    if (low && !c.low_paused_) {  // high pre-empts low
      c.low_remaining_ = low->at() - now;
      k.cancel(low);
      c.low_paused_ = true;
    }
    k.schedule(this, now + duration_);
  } else if (c.holder_[0]) {
    c.low_paused_ = true;
    c.low_remaining_ = duration_;
  } else {
    k.schedule(this, now + duration_);
  }
  if (Trace* t = k.trace()) {
    t->slice(c.index(), proc_->id_, "compute", now, duration_, "compute");
  }
}

void ComputeAwaiter::fire(Kernel& k) {
  Processor& c = *proc_->processor_;
  const int level = static_cast<int>(proc_->priority_);
  CSP_CHECK(c.holder_[level] == this);
  c.set_holder(level, nullptr);
  c.busy_ns_[level] += duration_;
  make_ready(proc_);
  k.mark_dirty(c);
}

}  // namespace detail

std::mt19937_64& random() {
  ProcessState& p = detail::current();
  if (!p.rng_) {
    const std::uint64_t seed = splitmix64(p.processor_->kernel().seed() ^ fnv1a(p.name()));
    p.rng_ = std::make_unique<std::mt19937_64>(seed);
  }
  return *p.rng_;
}

detail::ParAwaiter par(std::vector<Process> branches) {
  std::vector<ProcessState*> v;
  v.reserve(branches.size());
  for (Process& b : branches) v.push_back(b.release());
  return detail::ParAwaiter(std::move(v));
}

// ---- kernel ---------------------------------------------------------------------------

Kernel::Kernel(std::uint64_t seed) : seed_(seed) {}

Kernel::~Kernel() {
  events_.clear();
  for (ProcessState* p = live_head_; p;) {
    ProcessState* next = p->live_next_;
    p->handle_.destroy();
    p = next;
  }
  if (trace_) trace_->close();
}

Processor& Kernel::add_processor(std::string name, ProcessorKind kind) {
  for (const auto& p : processors_) {
    if (p->name() == name) throw std::invalid_argument("add_processor: processor '" + name + "' already exists");
  }
  if (kind.max_links < 0 || kind.mips <= 0 || kind.mflops <= 0 || kind.tick_high_ns < 1 ||
      kind.tick_low_ns < 1) {
    throw std::invalid_argument("add_processor: processor kind '" + kind.name +
                                "' needs max_links >= 0, mips > 0, mflops > 0 and ticks >= 1 ns");
  }
  processors_.push_back(std::unique_ptr<Processor>(
      new Processor(this, std::move(name), std::move(kind), processors_.size())));
  Processor& p = *processors_.back();
  if (trace_) trace_->name_track(p.index(), p.name());
  return p;
}

Processor& Kernel::processor(std::string_view name) const {
  std::string known;
  for (const auto& p : processors_) {
    if (p->name() == name) return *p;
    known += (known.empty() ? "" : ", ") + p->name();
  }
  throw std::invalid_argument(fmt::format("unknown processor '{}'; known: {}", name,
                                          known.empty() ? "(none)" : known));
}

Link& Kernel::connect(Processor& a, int port_a, Processor& b, int port_b, const LinkParams& params) {
  if (&a == &b) throw std::invalid_argument("connect: a link needs two different processors, got '" + a.name() + "' twice");
  for (auto [p, port] : {std::pair{&a, port_a}, std::pair{&b, port_b}}) {
    if (port < 0 || port >= p->kind().max_links) {
      throw std::invalid_argument(fmt::format(
          "connect: processor '{}' ({}) has {} links, numbered 0 to {}; link {} requested", p->name(),
          p->kind().name, p->kind().max_links, p->kind().max_links - 1, port));
    }
    if (Link* l = p->links_[static_cast<std::size_t>(port)]) {
      throw std::invalid_argument(fmt::format("connect: link {} of processor '{}' is already used by {}",
                                              port, p->name(), l->label()));
    }
  }
  params.validate();
  links_.push_back(std::make_unique<Link>(*this, a, port_a, b, port_b, params,
                                          splitmix64(seed_ + 0x1000 + links_.size())));
  Link& l = *links_.back();
  a.links_[static_cast<std::size_t>(port_a)] = &l;
  b.links_[static_cast<std::size_t>(port_b)] = &l;
  if (trace_) {
    const std::uint64_t i = links_.size() - 1;
    trace_->name_lane(a.index(), kLinkLaneBase + 2 * i, "link " + l.label() + " out");
    trace_->name_lane(b.index(), kLinkLaneBase + 2 * i + 1, "link " + l.label() + " in");
  }
  return l;
}

void Kernel::spawn(Processor& where, Process proc, std::string name) {
  if (&where.kernel() != this) throw std::invalid_argument("spawn: processor '" + where.name() + "' belongs to another kernel");
  ProcessState* p = proc.release();
  if (!p) throw std::invalid_argument("spawn: empty process");
  if (!name.empty()) p->name_ = std::move(name);
  start(p, where);
}

void Kernel::start(ProcessState* p, Processor& where) {
  p->processor_ = &where;
  p->id_ = next_id_++;
  p->live_prev_ = nullptr;
  p->live_next_ = live_head_;
  if (live_head_) live_head_->live_prev_ = p;
  live_head_ = p;
  ++live_count_;
  if (trace_) trace_->name_lane(where.index(), p->id_, p->name());
  detail::make_ready(p);
}

void Kernel::unlink(ProcessState* p) {
  if (p->live_prev_) p->live_prev_->live_next_ = p->live_next_; else live_head_ = p->live_next_;
  if (p->live_next_) p->live_next_->live_prev_ = p->live_prev_;
  --live_count_;
}

void Kernel::fail(const std::string& message, ProcessState* p) {
  if (stopping_) return;  // the first failure is the one reported
  stopping_ = true;
  failure_ = message;
  failed_process_ = p ? p->name() : "";
  failed_processor_ = p ? p->processor_->name() : "";
}

void Kernel::mark_dirty(Processor& c) {
  if (!c.dirty_) {
    c.dirty_ = true;
    dirty_.push_back(&c);
  }
}

bool Kernel::settle(Processor& c) {
  auto start_next = [&](int level) {
    auto& q = c.waiting_[level];
    auto& head = c.waiting_head_[level];
    if (head == q.size()) return;
    detail::ComputeAwaiter* next = q[head++];
    if (head == q.size()) {
      q.clear();
      head = 0;
    }
    next->begin(*this, now_);
  };
  if (!c.holder_[0]) {
    if (!c.parked_[0].empty()) {
      ready_[0].append(c.parked_[0]);
      return true;
    }
    start_next(0);
  }
  if (!c.holder_[0]) {
    if (c.holder_[1]) {
      if (c.low_paused_) {
        c.low_paused_ = false;
        schedule(c.holder_[1], now_ + c.low_remaining_);
      }
    } else {
      if (!c.parked_[1].empty()) {
        ready_[1].append(c.parked_[1]);
        return true;
      }
      start_next(1);
    }
  }
  return false;
}

bool Kernel::settle() {
  if (dirty_.empty()) return false;
  // Swap with a member, not a local, so that neither vector gives up its capacity.
  settling_.clear();
  settling_.swap(dirty_);
  bool moved = false;
  for (Processor* c : settling_) {
    c->dirty_ = false;
    if (settle(*c)) {
      moved = true;
      mark_dirty(*c);  // what it unparked may queue more computes
    }
  }
  return moved;
}

void Kernel::post(std::function<void()> fn) {
  {
    std::lock_guard lock(post_mutex_);
    posted_.push_back(std::move(fn));
    has_posts_.store(true, std::memory_order_release);
  }
  clock_->wake();
}

void Kernel::drain_posts() {
  std::vector<std::function<void()>> work;
  {
    std::lock_guard lock(post_mutex_);
    work.swap(posted_);
    has_posts_.store(false, std::memory_order_relaxed);
  }
  for (auto& fn : work) fn();
}

Kernel::Stop Kernel::run_until(Time limit) {
  const bool wall = clock_ != &virtual_clock_;
  for (;;) {
    // On the wall clock time passes while processes run: keep the kernel's time fresh,
    // so that what a process reads, and what it schedules, is stamped with the time now.
    if (wall) now_ = std::max(now_, clock_->now());
    // pass 1 - run every ready process, high priority first.
    for (;;) {
      ProcessState* p = ready_[0].pop();
      if (!p) {
        p = ready_[1].pop();
        if (!p) break;
      }
      detail::t_current = p;
      ++resumes_;
      if (trace_) [[unlikely]] {
        trace_->slice(p->processor_->index(), p->id_, p->name(), now_, 0, "run");
      }
      p->handle_.resume();
      if (stopping_) [[unlikely]] break;
    }
    detail::t_current = nullptr;
    if (stopping_) {
      stopping_ = false;
      throw ProcessFailed(failure_, failed_process_, failed_processor_);
    }
    // pass 2 - CPUs that came free: next compute, or the processes parked for them.
    if (settle()) continue;
    if (has_posts_.load(std::memory_order_acquire)) {
      drain_posts();
      continue;
    }
    // A plain load first: the exchange is a locked instruction, and this runs every pass.
    if (stop_requested_.load(std::memory_order_relaxed) && stop_requested_.exchange(false, std::memory_order_acq_rel)) {
      return Stop::stopped;
    }
    if (live_count_ == 0) return Stop::completed;
    // then - wait for the next event and fire everything due.
    if (events_.empty() && clock_ == &virtual_clock_) throw Deadlock(blocked_report());
    const Time due = events_.next_time();
    if (due > limit) {
      now_ = clock_->wait_until(limit);
      if (now_ >= limit) return Stop::time_limit;
      continue;
    }
    if (wall) {
      now_ = clock_->wait_until(due);
      if (now_ < due) continue;  // woken early by post()
    } else {
      now_ = virtual_clock_.wait_until(due);  // a jump, without the virtual call
    }
    while (!events_.empty() && events_.next_time() <= now_) {
      Event* e = events_.pop();
      try {
        e->fire(*this);
      } catch (const std::exception& ex) {
        fail(fmt::format("at t={}: {}", format_time(now_), ex.what()), nullptr);
        break;
      }
    }
    if (stopping_) {
      stopping_ = false;
      throw ProcessFailed(failure_, failed_process_, failed_processor_);
    }
  }
}

std::vector<Kernel::ProcessTiming> Kernel::timing() const {
  std::vector<ProcessTiming> out;
  for (const ProcessState* p = live_head_; p; p = p->live_next_) {
    if (p->timed_wakeups_ == 0) continue;
    out.push_back({p->name(), p->processor_->name(), p->timed_wakeups_, p->late_wakeups_, p->worst_wakeup_late_});
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.process < b.process; });
  return out;
}

// ---- tracing --------------------------------------------------------------------------

void Kernel::trace_to(const std::string& path) {
  if (trace_) trace_->close();
  trace_ = std::make_unique<Trace>(path);
  for (const auto& p : processors_) trace_->name_track(p->index(), p->name() + " (" + p->kind().name + ")");
  for (std::size_t i = 0; i < links_.size(); ++i) {
    const Link& l = *links_[i];
    trace_->name_lane(l.end(0).index(), kLinkLaneBase + 2 * i, "link " + l.label() + " out");
    trace_->name_lane(l.end(1).index(), kLinkLaneBase + 2 * i + 1, "link " + l.label() + " in");
  }
  for (ProcessState* p = live_head_; p; p = p->live_next_) {
    trace_->name_lane(p->processor_->index(), p->id_, p->name());
  }
}

void Kernel::trace_hash_only() { trace_to(""); }

std::uint64_t Kernel::trace_hash() const { return trace_ ? trace_->hash() : 0; }

namespace detail {

std::uint64_t next_flow_id(Kernel& k) { return k.trace()->records() + 1; }

void trace_link_send(Kernel& k, const Link& l, int dir, const std::string& channel,
                     std::size_t bytes, Time start, Time arrival, std::uint64_t flow) {
  Trace& t = *k.trace();
  std::size_t index = 0;
  while (k.links()[index].get() != &l) ++index;
  const Processor& from = l.end(dir);
  const Processor& to = l.end(1 - dir);
  const std::uint64_t out_lane = kLinkLaneBase + 2 * index + (dir == 0 ? 0 : 1);
  const std::uint64_t in_lane = kLinkLaneBase + 2 * index + (dir == 0 ? 1 : 0);
  const std::string name = fmt::format("{} ({} B)", channel, bytes);
  t.slice(from.index(), out_lane, name, start, l.transmission_ns(bytes), "link");
  t.flow(from.index(), out_lane, start, flow, true);
  t.slice(to.index(), in_lane, name, arrival, 0, "link");
  t.flow(to.index(), in_lane, arrival, flow, false);
}

}  // namespace detail

// ---- the deadlock report --------------------------------------------------------------

std::string Kernel::blocked_report() const {
  // Who holds which channel end, to follow a wait to the process it waits for.
  std::unordered_map<const ChannelCore*, std::vector<const ProcessState*>> readers, writers;
  std::vector<const ProcessState*> blocked;
  std::size_t joining = 0;
  for (const ProcessState* p = live_head_; p; p = p->live_next_) {
    for (const PortRef& port : p->ports_) (port.input ? readers : writers)[port.channel].push_back(p);
    if (p->wait_ == WaitKind::join || p->wait_ == WaitKind::call) {
      ++joining;
    } else {
      blocked.push_back(p);
    }
  }
  std::sort(blocked.begin(), blocked.end(),
            [](const ProcessState* a, const ProcessState* b) { return a->id_ < b->id_; });

  auto waits_on = [](const ProcessState& p) -> std::string {
    switch (p.wait_) {
      case WaitKind::read:
        return "reading channel '" + static_cast<const ChannelCore*>(p.wait_object_)->name() + "'";
      case WaitKind::write:
        return "writing channel '" + static_cast<const ChannelCore*>(p.wait_object_)->name() + "'";
      case WaitKind::alt: {
        const auto* a = static_cast<const AltState*>(p.wait_object_);
        std::string s = "ALT over";
        bool any = false;
        for (std::size_t i = 0; i < a->guard_count; ++i) {
          if (!a->guards[i]->enabled_) continue;
          s += (any ? ", " : " ") + a->guards[i]->describe();
          any = true;
        }
        return any ? s : "ALT with no enabled guard (STOP)";
      }
      case WaitKind::timer: return "waiting for a timer";
      case WaitKind::compute: return "computing";
      case WaitKind::none: return "ready";
      default: return "waiting";
    }
  };
  // The processes `p` waits for: the holders of the other ends of its channels.
  auto partners = [&](const ProcessState& p) {
    std::vector<const ProcessState*> out;
    auto add = [&](const ChannelCore* ch, bool p_reads) {
      auto& m = p_reads ? writers : readers;
      auto it = m.find(ch);
      if (it == m.end()) return;
      for (const ProcessState* q : it->second) {
        if (q != &p && q->wait_ != WaitKind::join && q->wait_ != WaitKind::call) out.push_back(q);
      }
    };
    if (p.wait_ == WaitKind::read || p.wait_ == WaitKind::write) {
      add(static_cast<const ChannelCore*>(p.wait_object_), p.wait_ == WaitKind::read);
    } else if (p.wait_ == WaitKind::alt) {
      const auto* a = static_cast<const AltState*>(p.wait_object_);
      for (std::size_t i = 0; i < a->guard_count; ++i) {
        const GuardBase* g = a->guards[i];
        if (!g->enabled_) continue;
        if (const ChannelCore* ch = g->channel()) add(ch, g->reads());
      }
    }
    return out;
  };

  std::string r = fmt::format("deadlock at t={}: {} process{} blocked, none can run", format_time(now_),
                              blocked.size(), blocked.size() == 1 ? "" : "es");
  for (const ProcessState* p : blocked) {
    r += fmt::format("\n  process '{}' on processor '{}' ({} priority): {}", p->name(),
                     p->processor_->name(), priority_name(p->priority_), waits_on(*p));
  }
  if (joining) r += fmt::format("\n  ({} more waiting for their PAR branches or calls)", joining);

  // A cycle: depth-first search over the waits-for graph.
  std::unordered_map<const ProcessState*, int> colour;  // 0 new, 1 on stack, 2 done
  std::vector<const ProcessState*> stack;
  std::vector<const ProcessState*> cycle;
  auto dfs = [&](auto&& self, const ProcessState* p) -> bool {
    colour[p] = 1;
    stack.push_back(p);
    for (const ProcessState* q : partners(*p)) {
      const int c = colour[q];
      if (c == 1) {
        auto it = std::find(stack.begin(), stack.end(), q);
        cycle.assign(it, stack.end());
        return true;
      }
      if (c == 0 && self(self, q)) return true;
    }
    stack.pop_back();
    colour[p] = 2;
    return false;
  };
  for (const ProcessState* p : blocked) {
    if (colour[p] == 0 && dfs(dfs, p)) break;
  }
  if (!cycle.empty()) {
    r += "\n  cycle: ";
    for (const ProcessState* p : cycle) r += "'" + p->name() + "' -> ";
    r += "'" + cycle.front()->name() + "'";
  }
  return r;
}

}  // namespace csp
