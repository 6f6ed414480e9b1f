// nodes/records.hpp: what each process of a run records of what it itself sees.
//
// Processes share nothing but channels: each keeps its own record, writes nothing else
// and reads no other process's record. The records of one host's processes are kept in
// that host's `Records`, and the outputs of a run (summary, CSV log, Figure 2) are made
// after it by merging the records of every host (tools/merge.hpp). A record is made when
// its process is built (one thread, before the run), so the maps below do not change
// while the network runs; only the plant's record is read during the run (the status
// line), and it has a lock for that.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "csp/csp.hpp"
#include "nodes/messages.hpp"
#include "sim/types.hpp"

namespace nodes {

/// An apex of the ball's flight after an impact.
struct Apex {
  double t_s;
  sim::Vec3 p;
  std::uint64_t impact;  // index of the impact it follows
  bool in_run_after_20;  // counted in the steady-state statistics
  bool hit = false;      // the impact sent the ball to within hit_tolerance of the commanded rise
};

/// The plant's part of one row of the CSV log: the ground truth at a millisecond tick.
struct PlantRow {
  csp::Time t;
  Vec3a ball, q, tau;  // tau: the torque the motors applied
  std::uint64_t impacts;
};

/// The plant's record: the simulator's ground truth (probes of the plant, not messages
/// of the network).
struct PlantRecord {
  // The status line reads the record while the plant writes it (real time, another
  // thread): every access during the run holds this lock.
  mutable std::mutex mutex;
  std::uint64_t impacts = 0;
  std::vector<Apex> apexes;
  std::uint64_t drops = 0;
  std::uint64_t run_impacts = 0;  // impacts since the last serve
  std::uint64_t longest_run_impacts = 0;
  // A hit: an impact after which the ball rises to within the scenario's hit_tolerance of
  // the commanded rise (from the contact to the target apex height). A run of hits ends
  // at a miss or a drop.
  std::uint64_t hits = 0;
  std::uint64_t run_hits = 0;
  std::uint64_t longest_run_hits = 0;
  std::vector<std::pair<double, sim::Vec3>> trajectory;  // ball positions for the picture
  double trajectory_until_s = 60;                        // keeps this many seconds
  double last_t_s = 0;
  // The log's rows, every `log_period_s`, kept only when a log is asked for.
  bool log = false;
  double log_period_s = 0.001;
  std::vector<PlantRow> rows;
};

/// The 1 kHz feedback loop's record: its lateness at each wake-up, µs (how late after
/// its period), at most 10 million of them.
struct FeedbackRecord {
  std::vector<float> loop_lateness_us;
};

/// The observer's record: each measurement's age when it reached the observer, from its
/// field's exposure (Figure 5's delay: read-out, the board's window, the links and the
/// triangulation), ms, at most 10 million of them.
struct ObserverRecord {
  std::vector<float> vision_delay_ms;
};

/// A value as the logger received it, stamped with the logger's own clock (csp::now(),
/// rounded to its processor's TIMER tick) at receipt.
struct Received {
  csp::Time t;
  Vec3a value;
};

/// The logger's record: what the network reports of itself on the user interface.
struct LoggerRecord {
  std::uint64_t estimates = 0;  // ball estimates received
  // Kept only when a log is asked for: every estimate's position and every control
  // log's q_d, in the order received.
  bool log = false;
  std::vector<Received> estimate_p;
  std::vector<Received> control_q_ref;
};

/// One actuator node's record.
struct ActuatorRecord {
  std::uint64_t interlock_trips = 0;
  bool torque_off = false;  // gone torque-off on the emergency stop line
  csp::Time torque_off_at = 0;  // when, by its own clock
};

/// The records of one host's processes, by process name.
struct Records {
  bool log = false;  // a log was asked for: the plant and the logger keep its streams
  std::map<std::string, PlantRecord> plants;
  std::map<std::string, FeedbackRecord> feedback;
  std::map<std::string, ObserverRecord> observers;
  std::map<std::string, LoggerRecord> loggers;
  std::map<std::string, ActuatorRecord> actuators;

  /// The plant's record on this host, or nullptr if the plant runs elsewhere.
  const PlantRecord* plant() const { return plants.empty() ? nullptr : &plants.begin()->second; }
};

}  // namespace nodes
