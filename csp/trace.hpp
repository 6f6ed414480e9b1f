// csp/trace.hpp: a run's trace in the Chrome trace-event JSON format.
//
// Processors are trace "processes" (pid = processor index), processes and link
// directions are "threads" within them. Activations and computes are complete ("X")
// slices; a link transfer is a slice on the sending link's lane, a slice on the
// receiving processor, and a flow arrow between them. Times are microseconds with
// nanosecond decimals. Every record also feeds an FNV-1a hash, so that two runs can
// be compared without writing a file.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "csp/time.hpp"

namespace csp {

class Trace {
 public:
  /// Writes to `path` (empty: keep only the hash). Throws if the file cannot be opened.
  explicit Trace(const std::string& path);
  ~Trace();
  Trace(const Trace&) = delete;
  Trace& operator=(const Trace&) = delete;

  void name_track(std::uint64_t pid, std::string_view name);
  void name_lane(std::uint64_t pid, std::uint64_t tid, std::string_view name);
  void slice(std::uint64_t pid, std::uint64_t tid, std::string_view name, Time start, Time dur,
             std::string_view category);
  void flow(std::uint64_t pid, std::uint64_t tid, Time at, std::uint64_t id, bool begin);

  std::uint64_t hash() const { return hash_; }
  std::uint64_t records() const { return records_; }
  /// Writes what is buffered and the closing bracket. Returns "" or, if any write
  /// failed (a full disk, /dev/full), one line saying which file and why.
  std::string close();

 private:
  void emit(const std::string& record);
  void flush();

  std::FILE* file_ = nullptr;
  std::string path_;
  std::string buffer_;
  std::uint64_t hash_ = 1469598103934665603ull;  // FNV-1a offset basis
  std::uint64_t records_ = 0;
  bool closed_ = false;
  int write_errno_ = 0;  // the first failed write's errno, 0 if none
};

}  // namespace csp
