// csp/remote.hpp: the far end of a channel whose other end runs on another host.
//
// A channel between hosts (OS processes, perhaps on other machines) exists on both:
// on the writer's host only its writing end is used, on the reader's host only its
// reading end. It stays synchronous and one-to-one, exactly as between kernels
// (csp/channel.hpp): the writer's host sends the message's codec bytes, the reader's
// host acknowledges once its reader has taken the value, and only then does the writer
// resume. Poison crosses it, and the reader's host decides the fate of a write in
// flight, as between kernels. A transport (csp/dds/, Cyclone DDS) implements Remote
// and calls the channel's remote_*() entry points from its own threads; they post into
// the channel's kernel. csp itself knows nothing of the transport.
//
// The link model, if the channel runs over a link, is added to the real transport:
// each side works out the modelled time of what it sends (transmission, latency,
// jitter, by the link's model for that direction) and the other side delays delivery
// by that much after the sample arrives.
#pragma once

#include <cstdint>
#include <span>

#include "csp/time.hpp"

namespace csp {

class Remote {
 public:
  virtual ~Remote() = default;
  /// The writer's host: carry one message to the reader's host. `modelled_ns` is the
  /// link model's delay, to be added on arrival. `seq` counts the channel's messages.
  virtual void send(std::span<const std::uint8_t> bytes, Time modelled_ns, std::uint64_t seq) = 0;
  /// The reader's host: the message `seq` was taken; `modelled_ns` as for send.
  virtual void acknowledge(Time modelled_ns, std::uint64_t seq) = 0;
  /// Either host: the channel was poisoned here (the writer's host tells the reader's;
  /// the reader's host tells the writer's its decision, after any acknowledgement).
  virtual void poison() = 0;
};

}  // namespace csp
