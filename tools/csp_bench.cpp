// tools/csp_bench.cpp: the runtime's benchmarks (Google Benchmark). Not part of the tests.
//
//   build/bin/csp_bench                      all of them
//   build/bin/csp_bench --benchmark_filter=Commstime
//
// Figures and the machine they were measured on: docs/benchmarks.md.
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <sys/prctl.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <coroutine>
#include <exception>
#include <memory>
#include <thread>
#include <vector>

#include "commstime.hpp"
#include "csp/csp.hpp"
#include "csp/threads.hpp"
#include "sim/camera.hpp"
#include "sim/kinematics.hpp"
#include "sim/plant.hpp"

namespace {

using csp::Process;
using Clock = std::chrono::steady_clock;

double elapsed_ns(Clock::time_point since) {
  return std::chrono::duration<double, std::nano>(Clock::now() - since).count();
}

// commstime: each iteration sends 200,000 values round the ring (800,000 communications).
void commstime(benchmark::State& state, demos::Delta delta) {
  constexpr std::uint64_t kLoops = 200'000;
  double wall_ns = 0;
  std::uint64_t loops = 0;
  for (auto _ : state) {
    const auto r = demos::run_commstime(kLoops, delta);
    wall_ns += r.wall_seconds * 1e9;
    loops += r.loops;
  }
  state.counters["ns_per_loop"] = wall_ns / static_cast<double>(loops);
  state.counters["ns_per_comm"] = wall_ns / static_cast<double>(4 * loops);
}
void BM_CommstimeSeqDelta(benchmark::State& s) { commstime(s, demos::Delta::seq); }
void BM_CommstimeParDelta(benchmark::State& s) { commstime(s, demos::Delta::par); }
BENCHMARK(BM_CommstimeSeqDelta)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CommstimeParDelta)->Unit(benchmark::kMillisecond);

// The floor: four bare C++20 coroutines passing a value round a ring through a
// trivial round-robin loop, with no channels, ALT, priorities or tracing. Measured in
// the same run as commstime, so the ratio between them is the runtime's overhead.
struct Bare {
  struct promise_type {
    Bare get_return_object() { return {std::coroutine_handle<promise_type>::from_promise(*this)}; }
    std::suspend_always initial_suspend() noexcept { return {}; }
    std::suspend_always final_suspend() noexcept { return {}; }
    void return_void() {}
    void unhandled_exception() { std::terminate(); }
  };
  std::coroutine_handle<promise_type> h;
};
Bare bare_stage(std::uint64_t* in, std::uint64_t* out, std::uint64_t add) {
  for (;;) {
    *out = *in + add;
    co_await std::suspend_always{};
  }
}
void BM_BareCoroutineRing(benchmark::State& state) {
  constexpr std::uint64_t kLoops = 200'000;
  double wall_ns = 0;
  std::uint64_t loops = 0;
  for (auto _ : state) {
    std::uint64_t slot[4] = {0, 0, 0, 0};
    Bare stages[4] = {bare_stage(&slot[3], &slot[0], 0), bare_stage(&slot[0], &slot[1], 0),
                      bare_stage(&slot[1], &slot[2], 1), bare_stage(&slot[2], &slot[3], 0)};
    const auto start = Clock::now();
    for (std::uint64_t i = 0; i < kLoops; ++i) {
      for (auto& s : stages) s.h.resume();
    }
    wall_ns += elapsed_ns(start);
    loops += kLoops;
    benchmark::DoNotOptimize(slot[3]);
    for (auto& s : stages) s.h.destroy();
  }
  state.counters["ns_per_comm"] = wall_ns / static_cast<double>(4 * loops);
}
BENCHMARK(BM_BareCoroutineRing)->Unit(benchmark::kMillisecond);

Process write_forever(csp::Out<int> out) {
  for (;;) co_await out.write(1);
}

// ALT over N inputs, the worst case: only the last is ever written, so every ALT
// scans all N, enables all N, waits, and withdraws all N.
Process replicated_alter(std::vector<csp::In<int>> ins, std::uint64_t n, double* ns) {
  const auto start = Clock::now();
  for (std::uint64_t i = 0; i < n; ++i) (void)co_await csp::pri_alt_read(ins);
  *ns = elapsed_ns(start);
  for (auto& in : ins) in.poison();
}
Process four_guard_alter(std::vector<csp::In<int>> ins, std::uint64_t n, double* ns) {
  const auto start = Clock::now();
  for (std::uint64_t i = 0; i < n; ++i) {
    co_await csp::pri_alt(csp::on(ins[0]), csp::on(ins[1]), csp::on(ins[2]), csp::on(ins[3]));
  }
  *ns = elapsed_ns(start);
  for (auto& in : ins) in.poison();
}

void alt(benchmark::State& state, bool variadic) {
  const auto guards = static_cast<std::size_t>(state.range(0));
  constexpr std::uint64_t kAlts = 100'000;
  double total_ns = 0;
  std::uint64_t alts = 0;
  for (auto _ : state) {
    csp::Kernel k;
    csp::Processor& p = k.add_processor("P", csp::ProcessorKind::t800());
    std::vector<std::unique_ptr<csp::Channel<int>>> chans;
    std::vector<csp::In<int>> ins;
    for (std::size_t i = 0; i < guards; ++i) {
      chans.push_back(std::make_unique<csp::Channel<int>>("c"));
      ins.push_back(chans.back()->in());
    }
    double ns = 0;
    k.spawn(p, write_forever(chans.back()->out()));
    k.spawn(p, variadic ? four_guard_alter(ins, kAlts, &ns) : replicated_alter(ins, kAlts, &ns));
    k.run();
    total_ns += ns;
    alts += kAlts;
  }
  state.counters["ns_per_alt"] = total_ns / static_cast<double>(alts);
}
void BM_AltReplicated(benchmark::State& s) { alt(s, false); }
void BM_AltFourGuards(benchmark::State& s) { alt(s, true); }
BENCHMARK(BM_AltReplicated)->Arg(1)->Arg(4)->Arg(16)->Arg(64)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AltFourGuards)->Arg(4)->Unit(benchmark::kMillisecond);

Process leaf() { co_return; }

// A PAR of a million processes, started and finished.
void BM_SpawnMillion(benchmark::State& state) {
  for (auto _ : state) {
    csp::Kernel k;
    csp::Processor& p = k.add_processor("P", csp::ProcessorKind::t800());
    auto parent = []() -> Process {
      std::vector<Process> branches;
      branches.reserve(1'000'000);
      for (int i = 0; i < 1'000'000; ++i) branches.push_back(leaf());
      co_await csp::par(std::move(branches));
    };
    k.spawn(p, parent(), "parent");
    k.run();
  }
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  state.counters["peak_rss_MiB"] = static_cast<double>(ru.ru_maxrss) / 1024.0;
}
BENCHMARK(BM_SpawnMillion)->Unit(benchmark::kMillisecond)->Iterations(3);

Process relay(csp::In<int> in, csp::Out<int> out) {
  for (;;) co_await out.write(co_await in.read());
}
// The same relay taking poison as an answer: it ends normally and poisons its output.
Process answering_relay(csp::In<int> in, csp::Out<int> out) {
  while (auto v = co_await in.read_unless_poisoned()) {
    if (!co_await out.write_unless_poisoned(*v)) break;
  }
  out.poison();
}
Process poisoner(csp::Out<int> first, csp::In<int> last) {
  co_await first.write(1);
  (void)co_await last.read();  // the token has been round the ring once
  first.poison();
}

// A ring of a million relays shut down by poison once a token has been round it: the
// time from the token's start to the kernel's return, per process. Setting up the
// ring is not timed.
// The relays let Poisoned escape (one C++ throw each), or take it as an answer.
void poison_shutdown(benchmark::State& state, Process (*make_relay)(csp::In<int>, csp::Out<int>)) {
  constexpr int kN = 1'000'000;
  double wall_ns = 0;
  for (auto _ : state) {
    state.PauseTiming();
    csp::Kernel k;
    csp::Processor& p = k.add_processor("P", csp::ProcessorKind::t800());
    std::vector<std::unique_ptr<csp::Channel<int>>> ch;
    ch.reserve(kN + 1);
    for (int i = 0; i <= kN; ++i) ch.push_back(std::make_unique<csp::Channel<int>>());
    for (int i = 0; i < kN; ++i) k.spawn(p, make_relay(ch[i]->in(), ch[i + 1]->out()));
    k.spawn(p, poisoner(ch[0]->out(), ch[kN]->in()));
    const auto started = Clock::now();
    state.ResumeTiming();
    k.run();
    wall_ns += elapsed_ns(started);
    if (k.live_processes() != 0) state.SkipWithError("processes left alive");
  }
  state.counters["ns_per_process"] = wall_ns / static_cast<double>(state.iterations()) / kN;
}
void BM_PoisonShutdownMillion(benchmark::State& s) { poison_shutdown(s, relay); }
void BM_PoisonShutdownMillionAnswered(benchmark::State& s) { poison_shutdown(s, answering_relay); }
BENCHMARK(BM_PoisonShutdownMillion)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_PoisonShutdownMillionAnswered)->Unit(benchmark::kMillisecond)->Iterations(3);

// The floor under BM_PoisonShutdownMillion: one C++ throw caught one frame up, a million
// times, of an empty type (Arg 0) and of a csp::Poisoned naming a channel as long as the
// runtime's default names (Arg 1). A poisoned process ends by one such throw, so that its
// own catch handlers and destructors run. Wall time per throw, as ns_per_process there.
struct Empty {};
[[gnu::noinline]] void throw_one(int kind) {
  if (kind == 0) throw Empty{};
  throw csp::Poisoned("process123456.channel7");
}
void BM_ThrowCatchMillion(benchmark::State& state) {
  constexpr int kN = 1'000'000;
  const int kind = static_cast<int>(state.range(0));
  std::uint64_t caught = 0;
  double wall_ns = 0;
  for (auto _ : state) {
    const auto started = Clock::now();
    for (int i = 0; i < kN; ++i) {
      try {
        throw_one(kind);
      } catch (...) {
        ++caught;
      }
    }
    wall_ns += elapsed_ns(started);
  }
  if (caught != static_cast<std::uint64_t>(state.iterations()) * kN) state.SkipWithError("a throw was not caught");
  state.counters["ns_per_throw"] = wall_ns / static_cast<double>(caught);
}
BENCHMARK(BM_ThrowCatchMillion)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// 100,000 T800s in a chain, a link and a channel between each pair and a relay on each:
// built, then run until a token has crossed every link. Start-up used to be quadratic in
// processors (each add_processor scanned them all; each lookup listed them all).
void BM_StartHundredThousandProcessors(benchmark::State& state) {
  constexpr int kN = 100'000;
  for (auto _ : state) {
    csp::Kernel k;
    std::vector<csp::Processor*> p;
    p.reserve(kN);
    for (int i = 0; i < kN; ++i) p.push_back(&k.add_processor(fmt::format("n{}", i)));
    std::vector<std::unique_ptr<csp::Channel<int>>> ch;
    ch.reserve(kN);
    for (int i = 0; i + 1 < kN; ++i) {
      csp::Link& l = k.connect(k.processor(fmt::format("n{}", i)), 0, k.processor(fmt::format("n{}", i + 1)), 1, {});
      ch.push_back(std::make_unique<csp::Channel<int>>(fmt::format("c{}", i), &l));
    }
    auto first = [](csp::Out<int> out) -> Process { co_await out.write(1); };
    auto pass = [](csp::In<int> in, csp::Out<int> out) -> Process { co_await out.write(co_await in.read()); };
    auto last = [](csp::In<int> in) -> Process { (void)co_await in.read(); };
    k.spawn(*p[0], first(ch[0]->out()));
    for (int i = 1; i + 1 < kN; ++i) k.spawn(*p[i], pass(ch[i - 1]->in(), ch[i]->out()));
    k.spawn(*p[kN - 1], last(ch[kN - 2]->in()));
    k.run();
    if (k.live_processes() != 0) state.SkipWithError("processes left alive");
  }
}
BENCHMARK(BM_StartHundredThousandProcessors)->Unit(benchmark::kMillisecond)->Iterations(3);

Process link_writer(csp::Out<std::uint64_t> out, std::uint64_t n) {
  for (std::uint64_t i = 0; i < n; ++i) co_await out.write(i);
}
Process link_reader(csp::In<std::uint64_t> in, std::uint64_t n) {
  for (std::uint64_t i = 0; i < n; ++i) (void)co_await in.read();
}

// A channel between two T800s over a 20 Mbit/s link, in virtual time.
void BM_LinkChannel(benchmark::State& state) {
  constexpr std::uint64_t kMessages = 100'000;
  double wall_ns = 0;
  double virtual_ns = 0;
  std::uint64_t messages = 0;
  for (auto _ : state) {
    csp::Kernel k;
    csp::Processor& a = k.add_processor("A", csp::ProcessorKind::t800());
    csp::Processor& b = k.add_processor("B", csp::ProcessorKind::t800());
    csp::Channel<std::uint64_t> c("c", &k.connect(a, 0, b, 0, csp::LinkParams{}));
    k.spawn(a, link_writer(c.out(), kMessages));
    k.spawn(b, link_reader(c.in(), kMessages));
    const auto start = Clock::now();
    k.run();
    wall_ns += elapsed_ns(start);
    virtual_ns += static_cast<double>(k.now());
    messages += kMessages;
  }
  state.counters["comms_per_wall_s"] = static_cast<double>(messages) / (wall_ns * 1e-9);
  state.counters["virtual_ns_per_comm"] = virtual_ns / static_cast<double>(messages);
}
BENCHMARK(BM_LinkChannel)->Unit(benchmark::kMillisecond);

// ---- the plant (sim/) ----------------------------------------------------------------

// One integration step of arm and ball together (RK4, max_step_s = 0.2 ms), the ball
// in flight so that no impact is located.
void BM_PlantStep(benchmark::State& state) {
  sim::PlantParams p = sim::default_params();
  sim::Plant plant(p);
  const sim::Joints q(0.1, -1.5, 0.05), qd(0.5, -0.3, 0.2);
  plant.reset({q, qd}, {sim::Vec3(0.5, 0, 0.5), sim::Vec3(0, 0, 1)});
  double t = 0;
  for (auto _ : state) {
    t += p.max_step_s;
    plant.advance_to(t, sim::Joints(1, 2, 0.1));
    if (plant.ball().p.z() < 0.2) plant.reset({q, qd}, {sim::Vec3(0.5, 0, 0.5), sim::Vec3(0, 0, 1)}, t);
  }
  state.counters["sim_s_per_wall_s"] = benchmark::Counter(p.max_step_s, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_PlantStep);

// What one pixel processor does per field: render a 60x30 window (1800 px; the juggler's
// boards read 48x60) with the ball and noise, threshold it, take first moments.
void BM_RenderWindowCentroid(benchmark::State& state) {
  const sim::PlantParams p = sim::default_params();
  const sim::Camera cam(p.cameras[0]);
  const sim::Vec3 ball(0.5, 0.02, 0.4);
  const sim::Pixel c = *cam.project(ball);
  const cv::Rect window(static_cast<int>(c.x()) - 30, static_cast<int>(c.y()) - 15, 60, 30);
  std::uint64_t seed = 0;
  for (auto _ : state) {
    const cv::Mat w = cam.render_window(ball, p.ball.radius_m, ++seed, window);
    benchmark::DoNotOptimize(sim::windowed_centroid(w, window.tl(), cam.threshold()));
  }
}
BENCHMARK(BM_RenderWindowCentroid);

// A whole 512x256 field, for pictures and debugging (the network renders windows).
void BM_RenderField(benchmark::State& state) {
  const sim::PlantParams p = sim::default_params();
  const sim::Camera cam(p.cameras[0]);
  std::uint64_t seed = 0;
  for (auto _ : state) benchmark::DoNotOptimize(cam.render_field(sim::Vec3(0.5, 0.02, 0.4), p.ball.radius_m, ++seed));
}
BENCHMARK(BM_RenderField)->Unit(benchmark::kMicrosecond);

// ---- real time (issue 5) ----------------------------------------------------------------

// A channel round trip between two processors on different threads: "ping" on one
// kernel writes to "pong" on another, which writes back. Each leg is a synchronous
// channel across threads (message and acknowledgement by Kernel::post), on the wall
// clock. Reports the median and 99th percentile of 20,000 round trips.
// Arg: how long each thread watches for a wake-up before it sleeps, µs (0: it sleeps
// at once, the default in `patchpanel run`).
void BM_CrossThreadRoundTrip(benchmark::State& state) {
  constexpr int kTrips = 20'000;
  const csp::Time spin = csp::microseconds(state.range(0));
  for (auto _ : state) {
    csp::Kernel a, b;
    csp::Processor& pa = a.add_processor("ping");
    csp::Processor& pb = b.add_processor("pong");
    csp::Channel<int> there("there"), back("back");
    there.set_kernels(&a, &b);
    back.set_kernels(&b, &a);
    std::vector<csp::Time> trips;
    trips.reserve(kTrips);
    a.spawn(pa, [](csp::Out<int> out, csp::In<int> in, std::vector<csp::Time>* t) -> Process {
      for (int i = 0; i < kTrips; ++i) {
        const csp::Time t0 = co_await csp::now();
        co_await out.write(i);
        (void)co_await in.read();
        t->push_back(co_await csp::now() - t0);
      }
    }(there.out(), back.in(), &trips).at(csp::Priority::high));  // high: TIMER ticks of 1 µs
    b.spawn(pb, [](csp::In<int> in, csp::Out<int> out) -> Process {
      for (int i = 0; i < kTrips; ++i) co_await out.write(co_await in.read());
    }(there.in(), back.out()).at(csp::Priority::high));
    csp::KernelThreads threads({&a, &b});
    threads.clock(0).set_spin(spin);
    threads.clock(1).set_spin(spin);
    threads.start(csp::kNever);
    threads.join();
    std::sort(trips.begin(), trips.end());
    state.counters["median_us"] = static_cast<double>(trips[trips.size() / 2]) * 1e-3;
    state.counters["p99_us"] = static_cast<double>(trips[trips.size() * 99 / 100]) * 1e-3;
  }
}
BENCHMARK(BM_CrossThreadRoundTrip)->Arg(0)->Arg(200)->Unit(benchmark::kMillisecond)->Iterations(1);

// The machine's own floor for a 1 kHz loop: a bare thread sleeping to each period
// with std::this_thread::sleep_until (timer slack 1 ns, as RealtimeClock sets), no
// runtime at all. Run it next to `patchpanel run --clock realtime`: the juggler's loop
// cannot be steadier than this, and a virtual machine's neighbours show up here.
void BM_SleepLoopFloor(benchmark::State& state) {
  const int periods = static_cast<int>(state.range(0));
  for (auto _ : state) {
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
    std::vector<double> late;
    late.reserve(static_cast<std::size_t>(periods));
    auto next = Clock::now();
    for (int i = 0; i < periods; ++i) {
      next += std::chrono::milliseconds(1);
      std::this_thread::sleep_until(next);
      late.push_back(std::chrono::duration<double, std::micro>(Clock::now() - next).count());
    }
    std::sort(late.begin(), late.end());
    state.counters["p50_us"] = late[late.size() / 2];
    state.counters["p99_us"] = late[late.size() * 99 / 100];
    state.counters["max_us"] = late.back();
    state.counters["over_1ms"] = static_cast<double>(std::count_if(late.begin(), late.end(), [](double x) { return x > 1000; }));
  }
}
BENCHMARK(BM_SleepLoopFloor)->Arg(10'000)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
