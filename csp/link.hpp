// csp/link.hpp: a serial link between two processors, with its timing model.
//
// Each direction is a serial line: one message at a time, in the order sent. A message
// of B bytes occupies its direction for overhead + B × bits_per_byte / bitrate, then
// takes latency (+ jitter) to arrive. When the reader has taken it, an acknowledgement
// of ack_bits occupies the opposite direction and takes latency to come back; only
// then does the writer resume, so a channel over a link stays synchronous.
//
// A pipelined link (LinkMode::pipelined) sends no acknowledgement: the writer resumes
// once its message has left the line, and up to `window` messages of a channel may be
// in flight (sent, not yet taken), arriving in order (csp/channel.hpp keeps them).
//
// Jitter is drawn per message from the direction's own seeded stream, by the shape of
// Jitter; whatever is drawn, a direction delivers in order (a message that would
// overtake the one before arrives with it).
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <random>
#include <string>

#include "csp/time.hpp"

namespace csp {

class Processor;
class Kernel;

/// How a link carries a channel's messages.
enum class LinkMode {
  synchronous,  // the T800's: the writer waits for the reader's acknowledgement
  pipelined,    // the writer waits only for its message to leave the line
};

/// The most messages a pipelined channel may have in flight.
inline constexpr int kMostWindow = 1'000'000;
/// The most one jitter draw adds (1000 s), so that a heavy tail cannot overflow Time.
inline constexpr Time kMostJitterNs = 1'000'000'000'000;

/// The shape of a link's extra delay per message. uniform draws whole nanoseconds from
/// [0, LinkParams::jitter_ns]; the others use the fields named beside them.
struct Jitter {
  enum class Dist { uniform, normal, exponential, lognormal };
  Dist dist = Dist::uniform;
  double mean_ns = 0;    // normal: the mean before truncation (>= 0); exponential: the mean
  double sigma_ns = 0;   // normal: the standard deviation before truncation; draws < 0 are drawn again
  double median_ns = 0;  // lognormal: exp(mu), the median
  double sigma = 0;      // lognormal: the standard deviation of the logarithm
};

/// The timing model of one link (both directions alike).
struct LinkParams {
  double bitrate_bps = 20e6;   // the T800's 20 Mbit/s
  int bits_per_byte = 11;      // T800 protocol: start bit, 1, 8 data bits, stop bit
  Time overhead_ns = 0;        // per message, e.g. a DMA set-up
  Time latency_ns = 0;         // wire and switch delay, each way
  Time jitter_ns = 0;          // extra delay drawn uniformly from [0, jitter_ns]
  int ack_bits = 2;            // the T800 acknowledge packet
  Jitter jitter;               // its shape (uniform: jitter_ns is the most)
  LinkMode mode = LinkMode::synchronous;
  int window = 64;             // pipelined: messages in flight per channel, 1 to kMostWindow

  /// Whether a message's delay has a random part.
  bool has_jitter() const {
    switch (jitter.dist) {
      case Jitter::Dist::uniform: return jitter_ns > 0;
      case Jitter::Dist::normal: return jitter.mean_ns > 0 || jitter.sigma_ns > 0;
      case Jitter::Dist::exponential: return jitter.mean_ns > 0;
      case Jitter::Dist::lognormal: return jitter.median_ns > 0;
    }
    return false;
  }

  /// Throws std::invalid_argument naming the first bad field and its valid range.
  void validate() const;
};

/// One link between two processors; channels placed on it share it.
class Link {
 public:
  Link(Kernel& k, Processor& a, int port_a, Processor& b, int port_b, const LinkParams& p,
       std::uint64_t seed);

  Processor& end(int i) const { return *end_[i]; }
  int port(int i) const { return port_[i]; }
  const LinkParams& params() const { return params_; }
  /// "00:2-12:0": processor:port at each end.
  std::string label() const;
  /// The direction (0: end 0 to end 1, 1: back) that leaves `from`, or -1.
  int direction_from(const Processor& from) const {
    return &from == end_[0] ? 0 : &from == end_[1] ? 1 : -1;
  }

  /// The time `bytes` occupy a direction of the link.
  Time transmission_ns(std::size_t bytes) const {
    return params_.overhead_ns + round_ns(static_cast<double>(bytes) * params_.bits_per_byte * 1e9 / params_.bitrate_bps);
  }
  /// Sends a message of `bytes` in direction `dir` at `now`; returns its arrival time.
  /// `start` receives the time it began to occupy the line.
  Time send(int dir, Time now, std::size_t bytes, Time* start) {
    dir_[dir].messages += 1;
    dir_[dir].bytes += bytes;
    return occupy(dir, now, transmission_ns(bytes), start);
  }
  /// Whether the writer resumes when its message has left the line.
  bool pipelined() const { return params_.mode == LinkMode::pipelined; }
  /// Sends the acknowledgement back against direction `dir`; returns its arrival time.
  Time acknowledge(int dir, Time now) { return occupy(1 - dir, now, ack_ns_, nullptr); }

  std::uint64_t messages(int dir) const { return dir_[dir].messages; }
  std::uint64_t bytes(int dir) const { return dir_[dir].bytes; }
  /// Time the direction's line was occupied, messages and acknowledgements.
  Time busy_ns(int dir) const { return dir_[dir].busy_ns; }

 private:
  // Both directions' timing (messages and acknowledgements) goes through here.
  Time occupy(int dir, Time now, Time duration, Time* start) {
    Direction& d = dir_[dir];
    const Time s = std::max(now, d.free_at);
    d.free_at = s + duration;
    d.busy_ns += duration;
    if (start) *start = s;
    Time arrival = d.free_at + params_.latency_ns;
    if (d.rng) {
      arrival += params_.jitter.dist == Jitter::Dist::uniform
                     ? static_cast<Time>((*d.rng)() % static_cast<std::uint64_t>(params_.jitter_ns + 1))
                     : shaped_jitter(*d.rng);
    }
    arrival = std::max(arrival, d.last_arrival);  // a serial line delivers in order
    d.last_arrival = arrival;
    return arrival;
  }

  // A draw of a jitter shape other than uniform.
  [[gnu::noinline]] Time shaped_jitter(std::mt19937_64& rng) const;

  struct Direction {
    Time free_at = 0;        // the line is busy until then
    Time last_arrival = 0;   // messages never overtake one another
    std::uint64_t messages = 0;
    std::uint64_t bytes = 0;
    Time busy_ns = 0;
    std::unique_ptr<std::mt19937_64> rng;  // only with jitter: 2.5 KB, slow to seed
  };
  Processor* end_[2];
  int port_[2];
  LinkParams params_;
  Time ack_ns_;  // the acknowledgement's time on the line
  Direction dir_[2];
};

}  // namespace csp
