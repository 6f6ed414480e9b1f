#include "csp/trace.hpp"

#include <doctest/doctest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "csp/csp.hpp"

using csp::Process;
using csp::Time;

namespace {
// A small network with everything that can differ between runs: links with
// jitter, random streams, computes, ALTs with timers.
std::uint64_t run_network(std::uint64_t seed, const std::string& path = "") {
  csp::Kernel k(seed);
  csp::Processor& a = k.add_processor("A", csp::ProcessorKind::t800());
  csp::Processor& b = k.add_processor("B", csp::ProcessorKind::t800());
  csp::LinkParams lp;
  lp.latency_ns = 2'000;
  lp.jitter_ns = 3'000;
  csp::Link& link = k.connect(a, 0, b, 0, lp);
  if (path.empty()) k.trace_hash_only(); else k.trace_to(path);
  auto c = std::make_unique<csp::Channel<double>>("samples", &link);
  auto producer = [](csp::Out<double> out) -> Process {
    for (int i = 0; i < 200; ++i) {
      co_await csp::compute(csp::flops(static_cast<double>(csp::rng()() % 50)));
      co_await out.write(static_cast<double>(i));
    }
    out.poison();
  };
  auto consumer = [](csp::In<double> in) -> Process {
    for (;;) {
      co_await csp::pri_alt(csp::on(in), csp::after(co_await csp::now() + 20'000));
      co_await csp::compute(csp::ops(static_cast<double>(csp::rng()() % 100)));
    }
  };
  k.spawn(a, producer(c->out()), "producer");
  k.spawn(b, consumer(c->in()), "consumer");
  k.run();
  return k.trace_hash();
}
}  // namespace

TEST_CASE("the same program and seed give the same trace; another seed another") {
  const std::uint64_t h = run_network(11);
  CHECK(h != 0);
  CHECK(h == run_network(11));
  CHECK(h != run_network(12));
}

TEST_CASE("a trace file is Chrome trace-event JSON with slices and link flows") {
  const std::string path = "csp_trace_test.trace.json";
  const std::uint64_t h = run_network(11, path);
  CHECK(h == run_network(11));  // writing the file does not change what is traced
  std::ifstream f(path);
  REQUIRE(f.good());
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string s = ss.str();
  CHECK(s.rfind("{\"displayTimeUnit\":\"ns\",\"traceEvents\":[", 0) == 0);
  CHECK(s.find("\"name\":\"process_name\",\"pid\":0,\"args\":{\"name\":\"A (t800)\"}") != std::string::npos);
  CHECK(s.find("\"name\":\"thread_name\",\"pid\":1,\"tid\":2,\"args\":{\"name\":\"consumer\"}") != std::string::npos);
  CHECK(s.find("\"ph\":\"X\",\"name\":\"compute\"") != std::string::npos);
  CHECK(s.find("\"ph\":\"X\",\"name\":\"samples (8 B)\",\"cat\":\"link\"") != std::string::npos);
  CHECK(s.find("\"ph\":\"s\"") != std::string::npos);
  CHECK(s.find("\"ph\":\"f\"") != std::string::npos);
  CHECK(s.substr(s.size() - 4) == "\n]}\n");
  std::remove(path.c_str());
}

TEST_CASE("a PAR started again and again keeps one lane per branch in the trace") {
  const std::string path = "csp_trace_par_test.trace.json";
  {
    csp::Kernel k;
    csp::Processor& a = k.add_processor("A", csp::ProcessorKind::t800());
    k.trace_to(path);
    auto tick = []() -> Process { co_await csp::compute(csp::ops(10)); };
    auto loop = [&]() -> Process {
      for (int i = 0; i < 100; ++i) co_await csp::par(tick(), tick());
    };
    k.spawn(a, loop(), "loop");
    k.run();
    (void)k.close_trace();
  }
  std::ifstream f(path);
  REQUIRE(f.good());
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string s = ss.str();
  std::size_t lanes = 0;
  for (std::size_t at = s.find("\"thread_name\""); at != std::string::npos; at = s.find("\"thread_name\"", at + 1)) ++lanes;
  CHECK(lanes == 3);  // loop, loop.0, loop.1: not 201
  CHECK(s.find("\"args\":{\"name\":\"loop.1\"}") != std::string::npos);
}
