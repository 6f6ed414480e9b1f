// tools/example.cpp: the README's example, built and run by the tests so that it stays true.
#include "csp/csp.hpp"

using namespace csp;

// Sends 0, 1, 2, ... every millisecond until its channel is poisoned.
Process ticker(Out<int> out) {
  for (int i = 0;; ++i) {
    co_await sleep_until(co_await now() + milliseconds(1));
    co_await out.write(i);                      // c ! i: waits for the reader
  }
}

// Takes ten values, then poisons the channel: poison ends the ticker too.
Process watcher(In<int> in, Out<Signal> done) {
  for (int seen = 0; seen < 10;) {
    co_await pri_alt(                           // guards in priority order
        on(in, [&](int) { ++seen; }),
        after(co_await now() + milliseconds(5), [] { /* timed out */ }));
    co_await compute(flops(300));               // 300 flops: 200 µs on a T800
  }
  in.poison();
  co_await done.write(Signal{});
}

int main() {
  Kernel k(/*seed=*/1);
  Processor& a = k.add_processor("00");                      // a T800: 4 links
  Processor& b = k.add_processor("10");
  LinkParams lp;
  lp.latency_ns = 20'000;                                    // 20 µs each way
  Link& link = k.connect(a, 0, b, 2, lp);                    // 00 link 0 <-> 10 link 2
  Channel<int> c("ticks", &link);                            // a channel over the link
  Channel<Signal> done("done");
  k.spawn(a, ticker(c.out()), "ticker");
  k.spawn(b, watcher(c.in(), done.out()).at(Priority::high), "watcher");
  k.spawn(b, [](In<Signal> d) -> Process { co_await d.read(); }(done.in()), "sink");
  k.trace_to("example.trace.json");                          // open in ui.perfetto.dev
  k.run();                                                   // until all have finished
  return k.now() > 0 ? 0 : 1;
}
