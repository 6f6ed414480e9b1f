// The juggler on the wall clock (nodes_wall_clock_tests): a binary of its own because ctest
// runs it at normal priority and alone among the wall-clock tests, the rest niced beside
// it (tests/CMakeLists.txt).
#include <doctest/doctest.h>

#include <map>
#include <memory>

#include "csp/threads.hpp"
#include "nodes/juggler.hpp"
#include "topology/topology.hpp"

namespace {
#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
}  // namespace

TEST_CASE("on the wall clock the network juggles with every processor on a thread of its own") {
  // Real time, 3 s: the same topology, a kernel per processor, channels across threads.
  topology::Registry registry;
  nodes::register_juggler(registry);
  const topology::Topology topo = topology::load(PATCHPANEL_SOURCE_DIR "/topology/yale_juggler.toml", registry);
  auto run = std::make_unique<nodes::JugglerRun>();
  run->scenario = nodes::scenario_from(topo, 1);
  REQUIRE(nodes::calibrate(run->scenario, 40, 1).fit.converged);
  std::vector<std::unique_ptr<csp::Kernel>> kernels;
  std::map<std::string, csp::Kernel*> of;
  for (const auto& p : topo.processors) {
    kernels.push_back(std::make_unique<csp::Kernel>(1));
    of[p.id] = kernels.back().get();
  }
  topology::Network net([&](const std::string& id) -> csp::Kernel& { return *of.at(id); }, topo, registry, run.get());
  std::vector<csp::Kernel*> ks;
  for (auto& k : kernels) ks.push_back(k.get());
  csp::KernelThreads threads(ks);
  threads.start(csp::from_seconds(3));
  threads.join();
  const nodes::PlantRecord& plant = *run->records.plant();
  const std::uint64_t estimates = run->records.loggers.at("logger").estimates;
  MESSAGE("impacts: ", plant.impacts, ", drops: ", plant.drops, ", estimates: ", estimates);
  CHECK(plant.last_t_s > 2.5);  // the plant kept up with the wall clock to the end
  CHECK(estimates > 10);        // the vision pipeline, across threads, delivered
  if (!kSanitized) {
    // On the wall clock juggling depends on keeping up: a sanitizer's 5-15x slowdown
    // makes the network late (that build checks for data races, not for juggling).
    CHECK(plant.drops == 0);
    CHECK(plant.impacts >= 2);  // released at the apex: impacts at about 0.35 s and 1.75 s
    CHECK(estimates > 60);
  }
}
