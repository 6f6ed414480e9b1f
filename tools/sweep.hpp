// tools/sweep.hpp: `patchpanel sweep`, many runs of one topology over a grid of settings
// (docs/latency.md).
//
// A sweep is axes (each a `--set PATH=VALUES`, or the predictor on and off) whose values
// make points, and seeds; each point × seed is one run, numbered in a fixed order, made
// exactly as `patchpanel run FILE --set PATH=VALUE... --seed S` makes it, in a process of
// its own. A run's row depends only on its point and seed, never on which job or shard ran
// it, so rows from shards, resumed sweeps and any --jobs join into the same runs.csv.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bisect.hpp"

namespace tools {

struct SweepOptions {
  std::string topology;
  std::vector<std::string> sets;  // --set PATH=VALUES: a:b:step, a list 1,2,5, or one value
  bool zip = false;               // pair the axes instead of making a grid
  std::string predictor = "on";   // "on", "off" or "on,off" (an axis)
  std::uint64_t seeds = 1;        // runs per point, seeds seed .. seed + seeds - 1
  std::uint64_t seed = 1;
  double duration_s = 60;
  std::size_t jobs = 1;
  std::string shard;              // "K/N": every N-th run from the K-th (1 ≤ K ≤ N)
  std::string out;
  bool resume = false;
  bool critical = false;          // bisect the range axis for the 50 % success point
  bool progress = true;
  std::string command;            // the command line, for report.md
};

/// Runs a sweep; returns the exit status (0; 1 if a run or an output failed; 2 for bad
/// input, found before any run; 130 if interrupted, with every finished row kept).
int sweep(const SweepOptions& o);

/// `patchpanel sweep merge DIR... --out DIR`: joins the runs of shards of one sweep and
/// makes its points, plots and report as one sweep would.
int sweep_merge(const std::vector<std::string>& dirs, const std::string& out, const std::string& command);

}  // namespace tools
