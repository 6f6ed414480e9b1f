// tools/commstime.cpp: commstime's four processes, shut down by poison.
#include "commstime.hpp"

#include <chrono>

namespace demos {
namespace {

using csp::In;
using csp::Out;
using csp::Process;

Process prefix(In<std::uint64_t> in, Out<std::uint64_t> out, std::uint64_t first) {
  co_await out.write(first);
  for (;;) co_await out.write(co_await in.read());
}

Process delta_seq(In<std::uint64_t> in, Out<std::uint64_t> a, Out<std::uint64_t> b) {
  for (;;) {
    const std::uint64_t x = co_await in.read();
    co_await a.write(x);
    co_await b.write(x);
  }
}

Process output(Out<std::uint64_t> out, std::uint64_t x) { co_await out.write(x); }

Process delta_par(In<std::uint64_t> in, Out<std::uint64_t> a, Out<std::uint64_t> b) {
  for (;;) {
    const std::uint64_t x = co_await in.read();
    co_await csp::par(output(a, x), output(b, x));
  }
}

Process succ(In<std::uint64_t> in, Out<std::uint64_t> out) {
  for (;;) co_await out.write(co_await in.read() + 1);
}

// Reads `loops` values, then poisons its input: the poison runs round the ring.
Process consume(In<std::uint64_t> in, std::uint64_t loops, std::uint64_t* last) {
  for (std::uint64_t i = 0; i < loops; ++i) *last = co_await in.read();
  in.poison();
}

}  // namespace

CommstimeResult run_commstime(std::uint64_t loops, Delta delta, const std::string& trace_path) {
  csp::Kernel k;
  csp::Processor& t = k.add_processor("T0", csp::ProcessorKind::t800());
  if (!trace_path.empty()) k.trace_to(trace_path);
  csp::Channel<std::uint64_t> a("a"), b("b"), c("c"), d("d");
  CommstimeResult r;
  r.loops = loops;
  k.spawn(t, prefix(d.in(), a.out(), 0), "prefix");
  if (delta == Delta::seq) {
    k.spawn(t, delta_seq(a.in(), b.out(), c.out()), "delta");
  } else {
    k.spawn(t, delta_par(a.in(), b.out(), c.out()), "delta");
  }
  k.spawn(t, succ(b.in(), d.out()), "succ");
  k.spawn(t, consume(c.in(), loops, &r.last_value), "consume");
  const auto start = std::chrono::steady_clock::now();
  k.run();
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.resumes = k.resumes();
  r.trace_error = k.close_trace();
  return r;
}

}  // namespace demos
