// nodes/juggler.hpp: the juggler's processes (paper §4) and what one run shares.
//
// Each process is a coroutine whose ports are its parameters; the topology file places
// and wires them (topology/yale_juggler.toml, docs/juggler.md). register_juggler() adds
// their types, with typed ports, to a topology registry.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <atomic>
#include <mutex>
#include <vector>

#include "csp/csp.hpp"
#include "nodes/algorithms.hpp"
#include "nodes/messages.hpp"
#include "nodes/scenario.hpp"
#include "sim/params.hpp"
#include "sim/plant.hpp"
#include "topology/topology.hpp"

namespace nodes {

/// An apex of the ball's flight after an impact.
struct Apex {
  double t_s;
  sim::Vec3 p;
  std::uint64_t impact;  // index of the impact it follows
  bool in_run_after_20;  // counted in the steady-state statistics
};

/// What a run records: the simulator's ground truth (probes of the plant, not messages
/// of the network) and the network's own view, as the logger on the UI node gets it.
struct Recorder {
  // Processes on different threads (real time) write here, and the status line reads:
  // every access holds this lock.
  mutable std::mutex mutex;
  // Ground truth.
  std::vector<sim::Impact> impacts;
  std::vector<Apex> apexes;
  std::uint64_t drops = 0;
  std::uint64_t run_impacts = 0;          // impacts since the last serve
  std::uint64_t longest_run_impacts = 0;
  std::vector<std::pair<double, sim::Vec3>> trajectory;  // ball positions for the picture
  double trajectory_until_s = 60;                        // keeps this many seconds
  double last_t_s = 0;
  // The network's view.
  std::optional<BallEstimate> last_estimate;
  std::vector<ControlLog> controls;
  std::uint64_t estimates = 0;
  std::uint64_t interlock_trips = 0;
  std::uint32_t actuators_off = 0;         // actuators gone torque-off on the stop order
  // The 1 kHz feedback loop's lateness at each wake-up, µs (how late after its period).
  std::vector<float> loop_lateness_us;
  // The CSV log (time, ball, estimate, q, q_d, torques, impacts), when asked for.
  std::function<void(const std::string&)> log_line;
  double log_period_s = 0.001;
};

/// What every factory is handed (Context::user()).
struct JugglerRun {
  Scenario scenario;
  Recorder recorder;
  // The actuators' emergency stop line, wired to every actuator node as in hardware:
  // once set (from any thread) each actuator goes torque-off at its next period.
  std::atomic<bool> emergency_stop{false};
};

/// Adds every juggler process type to `r`.
void register_juggler(topology::Registry& r);

}  // namespace nodes
