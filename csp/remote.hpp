// csp/remote.hpp: STUB of main's csp remote API (the far end of a channel between hosts),
// copied so that the hosts branch compiles; dropped when merging.
#pragma once

#include <cstdint>
#include <span>

#include "csp/time.hpp"

namespace csp {
class Remote {  // the far end of a channel whose other end runs on another host
 public:
  virtual ~Remote() = default;
  virtual void send(std::span<const std::uint8_t> bytes, Time modelled_ns, std::uint64_t seq) = 0;
  virtual void acknowledge(Time modelled_ns, std::uint64_t seq) = 0;
  virtual void poison() = 0;
};
}
