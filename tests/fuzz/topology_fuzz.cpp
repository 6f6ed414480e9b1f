// tests/fuzz/topology_fuzz.cpp: libFuzzer harness for the topology loader.
//
// Each input is a topology file. It goes through everything `patchpanel topo` and
// `patchpanel run` do before the first process runs: parse and validate against the
// juggler's registry, then, once accepted, the summary and the DOT, the scenario, and
// the network built on a kernel (processes created, none run), and each host's share of it.
//
// A refusal by the loader is its job, not a finding: topology::Error from parse(), a
// message starting with the file's name. Everything else is a finding: a crash, a
// sanitizer report, any other exception (the commands would print it as an internal
// error), a refusal after parse() accepted the file (validation is meant to be
// complete), a hang (-timeout) or a huge allocation (-rss_limit_mb). tools/dev fuzz
// runs it with the seeds and the dictionary beside this file.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "csp/csp.hpp"
#include "nodes/juggler.hpp"
#include "nodes/scenario.hpp"
#include "topology/topology.hpp"

namespace {

// Built once: a Registry holds pointers into itself, so it lives where it is made.
const topology::Registry& juggler_registry() {
  static const topology::Registry* r = [] {
    auto* reg = new topology::Registry;
    nodes::register_juggler(*reg);
    return reg;
  }();
  return *r;
}

constexpr const char* kFile = "fuzz.toml";

// TOPOLOGY_FUZZ_VERBOSE=1 prints each refusal, to see how far a replayed input got.
const bool kVerbose = std::getenv("TOPOLOGY_FUZZ_VERBOSE") != nullptr;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const topology::Registry& registry = juggler_registry();
  const std::string text(reinterpret_cast<const char*>(data), size);
  topology::Topology t;
  try {
    t = topology::parse(text, kFile, registry);
  } catch (const topology::Error& e) {
    // A refusal must name the file first, as every message of the loader does.
    const std::string m = e.what();
    if (m.rfind(kFile, 0) != 0) {
      std::fprintf(stderr, "topology_fuzz: a refusal that does not start with '%s': %s\n", kFile, m.c_str());
      std::abort();
    }
    if (kVerbose) std::fprintf(stderr, "refused: %s\n", m.c_str());
    return 0;
  }
  // Accepted: validation is complete, so nothing from here on may refuse the file.
  try {
    (void)topology::summary(t);
    (void)topology::dot(t, registry);
    auto run = std::make_unique<nodes::JugglerRun>();
    run->scenario = nodes::scenario_from(t, /*seed=*/1);
    (void)topology::fingerprint(t);
    csp::Kernel k(/*seed=*/1);
    topology::Network net(k, t, registry, run.get());
    // Each host's share, its crossings' far ends a Remote that does nothing.
    struct Nowhere final : csp::Remote {
      void send(std::span<const std::uint8_t>, csp::Time, std::uint64_t) override {}
      void acknowledge(csp::Time, std::uint64_t) override {}
      void poison() override {}
    } nowhere;
    for (const topology::HostSpec& h : t.hosts) {
      auto host_run = std::make_unique<nodes::JugglerRun>();
      host_run->scenario = run->scenario;
      csp::Kernel hk(/*seed=*/1);
      const topology::HostShare share{h.name, [&](const topology::Crossing&, csp::ChannelCore&) -> csp::Remote* { return &nowhere; }};
      topology::Network part([&](const std::string&) -> csp::Kernel& { return hk; }, t, registry, host_run.get(), &share);
    }
  } catch (const topology::Error& e) {
    std::fprintf(stderr, "topology_fuzz: the loader accepted a file that building refused: %s\n", e.what());
    std::abort();
  }
  return 0;
}
