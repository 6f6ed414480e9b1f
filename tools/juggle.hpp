// tools/juggle.hpp: `patchpanel run` and `patchpanel topo`: load a topology, run it, report.
#pragma once

#include <cstdint>
#include <string>

namespace tools {

struct RunOptions {
  std::string topology;
  std::string clock = "virtual";
  double duration_s = 60;
  std::uint64_t seed = 1;
  std::string trace_path;
  std::string log_path;
  std::string summary_path;
  std::string figure_path;
  bool progress = true;
  bool predictor_off = false;
};

/// Runs the juggler's network; returns the process exit status.
int run(const RunOptions& o);

/// Validates a topology and prints its summary (and DOT to `dot_path` if given).
int topo(const std::string& path, const std::string& dot_path);

}  // namespace tools
