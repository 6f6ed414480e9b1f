// nodes/juggler.hpp: the juggler's processes (paper §4) and what one run hands them.
//
// Each process is a coroutine whose ports are its parameters; the topology file places
// and wires them (topology/yale_juggler.toml, docs/juggler.md). register_juggler() adds
// their types, with typed ports, to a topology registry.
#pragma once

#include <atomic>

#include "csp/csp.hpp"
#include "nodes/algorithms.hpp"
#include "nodes/messages.hpp"
#include "nodes/records.hpp"
#include "nodes/scenario.hpp"
#include "sim/params.hpp"
#include "sim/plant.hpp"
#include "topology/topology.hpp"

namespace nodes {

/// What every factory is handed (Context::user()).
struct JugglerRun {
  Scenario scenario;
  // What this host's processes record, each its own (nodes/records.hpp).
  Records records;
  // The actuators' emergency stop line, wired to every actuator node as in hardware:
  // once set (from any thread) each actuator goes torque-off at its next period.
  std::atomic<bool> emergency_stop{false};
};

/// Adds every juggler process type to `r`.
void register_juggler(topology::Registry& r);

}  // namespace nodes
