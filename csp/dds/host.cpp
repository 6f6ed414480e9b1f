// csp/dds/host.cpp: a host's DDS participant, its streams to the peers, and the start.
#include "csp/dds/host.hpp"

#include <dds/dds.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <span>
#include <condition_variable>
#include <cstring>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "frame.h"

namespace csp::dds {

namespace {

enum class Kind : std::uint8_t { data = 1, ack, poison, hello, ping, pong, ready, start, stop, bye };

std::int64_t system_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

[[noreturn]] void refuse(const std::string& what, dds_return_t rc) {
  throw std::runtime_error(fmt::format("Cyclone DDS: {}: {}", what, dds_strretcode(-rc)));
}
dds_entity_t check(dds_entity_t e, const std::string& what) {
  if (e < 0) refuse(what, e);
  return e;
}

std::string text(std::span<const std::uint8_t> b) { return std::string(b.begin(), b.end()); }

}  // namespace

std::string topic_name(const std::string& from, const std::string& to) {
  auto clean = [](const std::string& s) {
    std::string o;
    for (unsigned char c : s) {
      if (std::isalnum(c)) o += static_cast<char>(c);
      else o += fmt::format("_{:02x}", c);
    }
    return o;
  };
  return "pp_" + clean(from) + "_" + clean(to);
}

std::string cyclone_config(const HostConfig& c) {
  std::set<std::string> peers(c.addresses.begin(), c.addresses.end());
  int max_index = 0;
  for (int p : c.participants) max_index = std::max(max_index, p);
  std::string peer_list;
  for (const auto& a : peers) peer_list += fmt::format(R"(<Peer Address="{}"/>)", a);
  const std::string iface = c.interface.empty() ? fmt::format(R"(address="{}")", c.addresses[c.self])
                                                : fmt::format(R"(name="{}")", c.interface);
  // Unicast only, on this host's address: nothing is sent to a multicast group, and
  // discovery goes to the listed peers' ports for participant indices 0..max.
  return fmt::format(
      R"(<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any">)"
      R"(<General><Interfaces><NetworkInterface {}/></Interfaces>)"
      R"(<AllowMulticast>false</AllowMulticast><EnableMulticastLoopback>false</EnableMulticastLoopback></General>)"
      R"(<Discovery><ParticipantIndex>{}</ParticipantIndex><MaxAutoParticipantIndex>{}</MaxAutoParticipantIndex>)"
      R"(<Peers>{}</Peers><LeaseDuration>{}ms</LeaseDuration></Discovery>)"
      R"(<SharedMemory><Enable>false</Enable></SharedMemory>)"
      R"(</Domain></CycloneDDS>)",
      iface, c.participants[c.self], max_index + 1, peer_list, std::max<Time>(1, c.lease_ns / 1'000'000));
}

namespace {

/// One channel's far end.
struct Crossing final : Remote {
  Host::Impl* host;
  std::uint32_t id;
  std::size_t peer;
  ChannelCore* channel;
  // The next DATA (reader's host) or ACK (writer's host) frame's number: each direction
  // numbers its frames 0, 1, 2, ... (ChannelCore's remote_seq_). Guarded by Impl::mutex.
  std::uint64_t next_in = 0;
  Crossing(Host::Impl* h, std::uint32_t i, std::size_t p, ChannelCore* c) : host(h), id(i), peer(p), channel(c) {}
  void send(std::span<const std::uint8_t> bytes, Time modelled_ns, std::uint64_t seq) override;
  void acknowledge(Time modelled_ns, std::uint64_t seq) override;
  void poison() override;
};

// ThreadSanitizer cannot see Cyclone's own synchronisation (Debian's library is not
// instrumented, and CI ignores the calls it makes itself: tests/dds/tsan.supp). This
// atomic makes the hand-overs to and from its threads visible: a release after each
// thing its threads will read (a listener's context, a crossing), an acquire as each
// callback begins, a release as it ends, and an acquire once its threads are gone.
std::atomic<std::uint64_t> g_handover{0};
struct Callback {
  Callback() { (void)g_handover.load(std::memory_order_acquire); }
  ~Callback() { g_handover.fetch_add(1, std::memory_order_release); }
};

struct ReaderContext {
  Host::Impl* host;
  std::size_t peer;
};

}  // namespace

struct Host::Impl {
  HostConfig config;
  dds_entity_t domain = 0, participant = 0;
  std::vector<dds_entity_t> writers, readers;  // by peer index (self: 0)
  std::vector<std::unique_ptr<ReaderContext>> contexts;
  std::map<std::uint32_t, std::unique_ptr<Crossing>> crossings;
  std::atomic<std::uint64_t> host_seq{0};

  // The start's and the stop's state, by peer; guarded by mutex.
  mutable std::mutex mutex;
  std::condition_variable cv;
  struct Peer {
    bool hello = false;             // its HELLO has come
    bool has_ours = false;          // it says it has ours
    std::string fingerprint;
    bool ready = false;             // leader: its READY has come
    std::int64_t offset_ns = 0;     // leader minus it (leader: from its READY)
    std::int64_t uncertainty_ns = 0;
    bool alive_seen = false, bye = false, lost = false;
  };
  std::vector<Peer> peers;
  std::vector<std::array<std::int64_t, 3>> pongs;  // t1, t2, t3 of this host's pings
  std::optional<std::int64_t> epoch_sys;           // the leader's clock
  std::vector<std::int64_t> offsets, uncertainties;  // every host's: leader minus it
  bool leaving = false;  // send_bye() has been called
  bool opened = false;   // open() made every writer and reader (before: nothing to say goodbye on); log() reads it under refused_mutex
  struct Received {
    std::vector<float> transport_us;  // each DATA frame's, at most a million
    double modelled_ns = 0;           // summed
    std::uint64_t n = 0;
  };
  std::map<std::uint32_t, Received> received;  // DATA frames, by channel

  void write(std::size_t peer, Kind kind, std::uint32_t channel, std::uint64_t seq, std::int64_t modelled,
             std::int64_t aux, std::span<const std::uint8_t> payload = {}) {
    patchpanel_Frame f{};
    f.channel = channel;
    f.kind = static_cast<std::uint8_t>(kind);
    f.seq = seq;
    f.sent_ns = system_ns();
    f.modelled_ns = modelled;
    f.aux = aux;
    f.payload._buffer = const_cast<std::uint8_t*>(payload.data());
    f.payload._length = f.payload._maximum = static_cast<std::uint32_t>(payload.size());
    f.payload._release = false;
    if (const dds_return_t rc = dds_write(writers[peer], &f); rc < 0) {
      refuse(fmt::format("writing to host '{}'", config.hosts[peer]), rc);
    }
  }
  void write_host(std::size_t peer, Kind kind, std::int64_t aux, std::int64_t modelled = 0,
                  std::span<const std::uint8_t> payload = {}) {
    write(peer, kind, 0, ++host_seq, modelled, aux, payload);
  }

  // The leader's START to `peer`: the epoch, then every host's offset and uncertainty.
  // Under the lock (the epoch and the offsets are set).
  void write_start(std::size_t peer) {
    std::vector<std::int64_t> all = offsets;
    all.insert(all.end(), uncertainties.begin(), uncertainties.end());
    write_host(peer, Kind::start, *epoch_sys, 0,
               {reinterpret_cast<const std::uint8_t*>(all.data()), all.size() * sizeof(std::int64_t)});
  }
  void receive(std::size_t peer, const patchpanel_Frame& f);
  bool in_order(Crossing& c, const patchpanel_Frame& f);  // under the lock
  void liveliness(std::size_t peer, const dds_liveliness_changed_status_t& st);
  std::function<void(const std::string&)>* on_stop = nullptr;
  std::function<void(const std::string&)>* on_lost = nullptr;
  std::function<void(const std::string&)>* on_refused = nullptr;
  std::mutex refused_mutex;
  std::set<std::string> refused;  // the participants reported (their subjects), under refused_mutex
  std::string open_log;           // Cyclone's lines while open() runs, for its refusal; under refused_mutex
  bool log_sink = false;          // Cyclone's log comes to log() (from open() on)
  void log(const dds_log_data_t& d);
  // The entity `e`, or a refusal; one that security forbids names the permissions.
  dds_entity_t allowed(dds_entity_t e, const std::string& what, const std::string& topic, const char* verb) {
    if (e == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY && config.security) {
      throw std::runtime_error(fmt::format("access denied: its permissions ({}) do not allow it to {} topic '{}'",
                                           config.security->permissions, verb, topic));
    }
    return check(e, what);
  }
};

namespace {

void Crossing::send(std::span<const std::uint8_t> bytes, Time modelled_ns, std::uint64_t seq) {
  host->write(peer, Kind::data, id, seq, modelled_ns, 0, bytes);
}
void Crossing::acknowledge(Time modelled_ns, std::uint64_t seq) { host->write(peer, Kind::ack, id, seq, modelled_ns, 0); }
void Crossing::poison() { host->write(peer, Kind::poison, id, 0, 0, 0); }

void on_data(dds_entity_t reader, void* arg) {
  const Callback handover;
  auto* ctx = static_cast<ReaderContext*>(arg);
  constexpr int kBatch = 32;
  for (;;) {
    void* samples[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
    if (n <= 0) break;
    for (dds_return_t i = 0; i < n; ++i) {
      if (infos[i].valid_data) ctx->host->receive(ctx->peer, *static_cast<const patchpanel_Frame*>(samples[i]));
    }
    dds_return_loan(reader, samples, n);
    if (n < kBatch) break;
  }
}

void on_liveliness(dds_entity_t reader, const dds_liveliness_changed_status_t st, void* arg) {
  (void)reader;
  const Callback handover;
  auto* ctx = static_cast<ReaderContext*>(arg);
  ctx->host->liveliness(ctx->peer, st);
}

// Cyclone's log of a secured host: a participant refused in the handshake is reported
// once in one line, naming its certificate's subject (Cyclone repeats the handshake
// every second and says so each time); anything else goes to stderr as a line.
void log_sink(void* arg, const dds_log_data_t* d) { static_cast<Host::Impl*>(arg)->log(*d); }
// Cyclone's trace (it writes some of the handshake's refusals there too, to stderr by
// default); no tracing is configured, and what matters came to log_sink.
void trace_sink(void*, const dds_log_data_t*) {}

}  // namespace

void Host::Impl::log(const dds_log_data_t& d) {
  const LogLine l = read_log_line(std::string(d.message, d.size));
  {
    const std::lock_guard lock(refused_mutex);
    // While the participant is made, Cyclone's reason goes into open()'s one line.
    if (l.kind == LogLine::Kind::other && !opened) {
      open_log += (open_log.empty() ? "" : "; ") + l.line;
      return;
    }
  }
  if (l.kind == LogLine::Kind::other) std::fprintf(stderr, "%s\n", l.line.c_str());
  if (l.kind != LogLine::Kind::refusal) return;
  {
    const std::lock_guard lock(refused_mutex);
    if (!refused.insert(l.who).second) return;
  }
  if (on_refused && *on_refused) (*on_refused)(l.line);
}

// A frame numbered before the next one expected is one already delivered: handing it to
// the channel again would schedule a synchronous channel's arrival (or acknowledgement)
// a second time while the first is due. It is dropped, and said. A frame numbered after
// it means one never came, which nothing here can mend: said, and the count goes on.
// (DDS's reliability should allow neither; a vision host once aborted on an event
// scheduled twice while leases ran out, and this is the check that would show it.)
// Under the lock.
bool Host::Impl::in_order(Crossing& c, const patchpanel_Frame& f) {
  const char* what = f.kind == static_cast<std::uint8_t>(Kind::data) ? "message" : "acknowledgement";
  if (f.seq < c.next_in) {
    std::fprintf(stderr, "patchpanel: host '%s': %s %llu of channel '%s' came again from host '%s'; dropped\n",
                 config.hosts[config.self].c_str(), what, static_cast<unsigned long long>(f.seq), c.channel->name().c_str(),
                 config.hosts[c.peer].c_str());
    return false;
  }
  if (f.seq > c.next_in) {
    std::fprintf(stderr, "patchpanel: host '%s': %s %llu of channel '%s' from host '%s' came before %llu, which never did\n",
                 config.hosts[config.self].c_str(), what, static_cast<unsigned long long>(f.seq), c.channel->name().c_str(),
                 config.hosts[c.peer].c_str(), static_cast<unsigned long long>(c.next_in));
  }
  c.next_in = f.seq + 1;
  return true;
}

void Host::Impl::receive(std::size_t peer, const patchpanel_Frame& f) {
  const std::span<const std::uint8_t> payload(f.payload._buffer, f.payload._length);
  switch (static_cast<Kind>(f.kind)) {
    case Kind::data:
    case Kind::ack:
    case Kind::poison: {
      auto it = crossings.find(f.channel);
      if (it == crossings.end() || it->second->peer != peer) return;  // not a channel of this host's
      ChannelCore& ch = *it->second->channel;
      const bool data = f.kind == static_cast<std::uint8_t>(Kind::data);
      // A message goes only to the reader's host, an acknowledgement only to the
      // writer's: anything else is a peer at fault, and would break the channel here.
      if ((data && ch.writes_here()) || (f.kind == static_cast<std::uint8_t>(Kind::ack) && !ch.writes_here())) {
        std::fprintf(stderr, "patchpanel: host '%s': a%s for channel '%s' came from host '%s', which %s it; dropped\n",
                     config.hosts[config.self].c_str(), data ? " message" : "n acknowledgement", ch.name().c_str(),
                     config.hosts[peer].c_str(), data ? "reads" : "writes");
        return;
      }
      if (f.kind != static_cast<std::uint8_t>(Kind::poison)) {
        const std::lock_guard lock(mutex);
        if (!in_order(*it->second, f)) return;
        if (data) {
          // The peer's clock minus this one's: offsets are the leader's minus each.
          const std::int64_t skew = offsets.empty() ? 0 : offsets[config.self] - offsets[peer];
          Received& r = received[f.channel];
          if (r.transport_us.size() < 1'000'000) {
            r.transport_us.push_back(static_cast<float>(static_cast<double>(system_ns() - (f.sent_ns + skew)) * 1e-3));
          }
          r.modelled_ns += static_cast<double>(f.modelled_ns);
          ++r.n;
        }
      }
      if (data) {
        ch.remote_arrival(payload, f.modelled_ns);
      } else if (f.kind == static_cast<std::uint8_t>(Kind::ack)) {
        ch.remote_acknowledged(f.modelled_ns);
      } else {
        ch.remote_poisoned();
      }
      return;
    }
    case Kind::ping:  // (to the leader) t1 back, with t2
      write_host(peer, Kind::pong, f.aux);
      return;
    case Kind::stop:
      if (on_stop && *on_stop) (*on_stop)(config.hosts[peer]);
      return;
    default:
      break;
  }
  const std::lock_guard lock(mutex);
  Peer& p = peers[peer];
  switch (static_cast<Kind>(f.kind)) {
    case Kind::hello:
      p.hello = true;
      p.has_ours = p.has_ours || f.aux != 0;
      p.fingerprint = text(payload);
      break;
    case Kind::pong:
      pongs.push_back({f.aux, f.sent_ns, system_ns()});
      break;
    case Kind::ready:
      p.ready = true;
      p.offset_ns = f.aux;
      p.uncertainty_ns = f.modelled_ns;
      if (epoch_sys) write_start(peer);  // it did not hear the start: again
      break;
    case Kind::start:
      if (!epoch_sys && payload.size() == 2 * config.hosts.size() * sizeof(std::int64_t)) {
        epoch_sys = f.aux;
        const std::size_t n = config.hosts.size();
        offsets.resize(n);
        uncertainties.resize(n);
        std::memcpy(offsets.data(), payload.data(), n * sizeof(std::int64_t));
        std::memcpy(uncertainties.data(), payload.data() + n * sizeof(std::int64_t), n * sizeof(std::int64_t));
      }
      break;
    case Kind::bye:
      p.bye = true;
      break;
    default:
      return;
  }
  cv.notify_all();
}

void Host::Impl::liveliness(std::size_t peer, const dds_liveliness_changed_status_t& st) {
  bool lost_now = false;
  {
    const std::lock_guard lock(mutex);
    Peer& p = peers[peer];
    if (st.alive_count > 0) {
      p.alive_seen = true;
    } else if (p.alive_seen && !p.bye && !p.lost && !leaving) {
      p.lost = lost_now = true;
    }
  }
  cv.notify_all();
  if (!lost_now) return;
  if (on_lost && *on_lost) (*on_lost)(config.hosts[peer]);
  // Its channels will never move again: each is poisoned here, as if the lost host had
  // poisoned its end, so that no process here waits on it for ever.
  for (const auto& [id, c] : crossings) {
    if (c->peer == peer) c->channel->remote_poisoned();
  }
}

Host::Host(HostConfig c) : impl_(std::make_unique<Impl>()), config_(std::move(c)) {
  Impl& m = *impl_;
  m.config = config_;
  m.on_stop = &on_stop;
  m.on_lost = &on_lost;
  m.on_refused = &on_refused;
  const std::size_t n = config_.hosts.size();
  m.peers.resize(n);
  m.writers.assign(n, 0);
  m.readers.assign(n, 0);
}

void Host::open() {
  Impl& m = *impl_;
  const std::size_t n = config_.hosts.size();
  // Secured: the credentials and the plugins first, before anything of DDS exists.
  if (config_.security) {
    Security& s = *m.config.security;
    if (s.plugins.empty()) s.plugins = find_plugins();
    check_credentials(s);
    dds_set_trace_sink(trace_sink, nullptr);
  }
  // Cyclone's log to log_sink() before the domain exists (it takes the sink then): what
  // it says while the domain and participant are made is the reason in open()'s line.
  dds_set_log_sink(log_sink, &m);
  m.log_sink = true;
  const std::string xml = cyclone_config(config_);
  const dds_entity_t domain = dds_create_domain(static_cast<dds_domainid_t>(config_.domain), xml.c_str());
  // What Cyclone said while it failed, or else its return code, in the one line.
  auto refused = [&m](const std::string& what, dds_return_t rc) {
    const std::lock_guard lock(m.refused_mutex);
    return std::runtime_error(fmt::format("Cyclone DDS: {}: {}", what, m.open_log.empty() ? dds_strretcode(-rc) : m.open_log));
  };
  // Most often a port another program holds (a domain above 101 has its ports in
  // Linux's ephemeral range), or an address that is not this machine's.
  if (domain < 0) throw refused(fmt::format("creating domain {} on {}", config_.domain, config_.addresses[config_.self]), domain);
  m.domain = domain;
  dds_qos_t* pqos = nullptr;
  if (m.config.security) {
    const Security& s = *m.config.security;
    pqos = dds_create_qos();
    security_qos(pqos, s);
  }
  m.participant = dds_create_participant(static_cast<dds_domainid_t>(config_.domain), pqos, nullptr);
  if (pqos) dds_delete_qos(pqos);
  // Never an unsecured participant in place of a secured one: a refusal ends the host.
  if (m.participant < 0) throw refused(m.config.security ? "creating the secured participant" : "creating the participant", m.participant);
  const std::unique_ptr<dds_qos_t, void (*)(dds_qos_t*)> qos_owner(dds_create_qos(), dds_delete_qos);
  dds_qos_t* qos = qos_owner.get();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_qset_liveliness(qos, DDS_LIVELINESS_AUTOMATIC, config_.lease_ns);
  dds_qset_partition1(qos, config_.network.c_str());
  // The writers keep the last 100,000 frames rather than all: Cyclone blocks a KEEP_ALL
  // writer while more than 30 kB (growing to 500 kB) of what it wrote awaits RTPS's
  // acknowledgement, until Cyclone's receive thread takes one; but that thread writes
  // too (csp::Kernel::run_posts_here: what a frame makes ready runs on it), and would
  // wait for itself until the write timed out (10 s), as a burst of small messages
  // showed. A KEEP_LAST writer never blocks, and still resends what is not yet
  // acknowledged; a frame would be dropped from its history only after 100,000 newer
  // ones while it was still unacknowledged, which every channel's own flow control
  // (synchronous, or a pipelined link's window) rules out long before. (A larger
  // high-water mark in the configuration instead slowed the secured handshakes: the
  // key exchange's writer follows it too.)
  const std::unique_ptr<dds_qos_t, void (*)(dds_qos_t*)> wqos_owner(dds_create_qos(), dds_delete_qos);
  dds_qos_t* wqos = wqos_owner.get();
  dds_copy_qos(wqos, qos);
  dds_qset_history(wqos, DDS_HISTORY_KEEP_LAST, 100'000);
  const std::string& self = config_.hosts[config_.self];
  for (std::size_t p = 0; p < n; ++p) {
    if (p == config_.self) continue;
    const std::string& peer = config_.hosts[p];
    const std::string out_name = topic_name(self, peer), in_name = topic_name(peer, self);
    const dds_entity_t out = m.allowed(dds_create_topic(m.participant, &patchpanel_Frame_desc, out_name.c_str(), nullptr, nullptr),
                                       "creating topic " + out_name, out_name, "publish on");
    const dds_entity_t in = m.allowed(dds_create_topic(m.participant, &patchpanel_Frame_desc, in_name.c_str(), nullptr, nullptr),
                                      "creating topic " + in_name, in_name, "subscribe to");
    m.writers[p] = m.allowed(dds_create_writer(m.participant, out, wqos, nullptr), "creating a writer to " + peer, out_name, "publish on");
    m.contexts.push_back(std::make_unique<ReaderContext>(ReaderContext{&m, p}));
    dds_listener_t* l = dds_create_listener(m.contexts.back().get());
    dds_lset_data_available(l, on_data);
    dds_lset_liveliness_changed(l, on_liveliness);
    g_handover.fetch_add(1, std::memory_order_release);
    const dds_entity_t reader = dds_create_reader(m.participant, in, qos, l);
    dds_delete_listener(l);
    m.readers[p] = m.allowed(reader, "creating a reader from " + peer, in_name, "subscribe to");
  }
  const std::lock_guard lock(m.refused_mutex);
  m.opened = true;
  // What Cyclone said while it was made, and did not refuse: shown now.
  if (!m.open_log.empty()) std::fprintf(stderr, "%s\n", m.open_log.c_str());
}

Host::~Host() {
  // Deleting the domain deletes everything in it; the listeners stop first.
  if (impl_->domain > 0) dds_delete(impl_->domain);
  if (impl_->log_sink) {
    dds_set_log_sink(nullptr, nullptr);
    dds_set_trace_sink(nullptr, nullptr);
  }
  (void)g_handover.load(std::memory_order_acquire);
}

Remote* Host::connect(std::uint32_t id, std::size_t peer, ChannelCore& ch) {
  auto [it, fresh] = impl_->crossings.try_emplace(id, std::make_unique<Crossing>(impl_.get(), id, peer, &ch));
  if (!fresh) throw std::logic_error(fmt::format("crossing {} connected twice", id));
  g_handover.fetch_add(1, std::memory_order_release);
  return it->second.get();
}

std::chrono::steady_clock::time_point Host::start(std::chrono::milliseconds wait, std::chrono::milliseconds lead) {
  Impl& m = *impl_;
  const std::size_t n = config_.hosts.size();
  const std::size_t self = config_.self;
  const auto deadline = std::chrono::steady_clock::now() + wait;
  const std::string fp = config_.fingerprint;
  const std::span<const std::uint8_t> fp_bytes(reinterpret_cast<const std::uint8_t*>(fp.data()), fp.size());
  auto matched = [&](std::size_t p) {
    dds_publication_matched_status_t pub{};
    dds_subscription_matched_status_t sub{};
    dds_get_publication_matched_status(m.writers[p], &pub);
    dds_get_subscription_matched_status(m.readers[p], &sub);
    return pub.current_count > 0 && sub.current_count > 0;
  };
  auto missing = [&](auto&& done) {
    std::vector<std::string> v;
    for (std::size_t p = 0; p < n; ++p) {
      if (p != self && !done(p)) v.push_back(config_.hosts[p]);
    }
    return v;
  };
  auto names = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "'" : ", '") + x + "'";
    return s;
  };
  auto timed_out = [&](const std::string& what, const std::vector<std::string>& who) {
    throw StartError(fmt::format("host{} {} {} within {} s (from host '{}')", who.size() > 1 ? "s" : "", names(who), what,
                                 static_cast<double>(wait.count()) / 1000.0, config_.hosts[self]));
  };
  auto lost_check = [&] {  // under the lock
    for (std::size_t p = 0; p < n; ++p) {
      if (m.peers[p].lost) throw StartError(fmt::format("host '{}' was lost during the start (from host '{}')", config_.hosts[p], config_.hosts[self]));
    }
  };

  // 1. Every peer matched, and a HELLO each way: each says whether it has the other's.
  // A peer gets one when that changes, and again every quarter lease (at most 100 ms)
  // until this host has all and all have this one's (a HELLO written before the peer's
  // reader knows this writer may be lost; a peer that has this host's may still need to
  // hear that this host has its own; and while a host waits for a missing one, the
  // HELLOs keep its matched peers' leases renewed: at 100 ms a 50 ms lease ran out during
  // a long wait). Never one per wake-up: two hosts answering each other's HELLOs at once
  // would trade them as fast as the transport goes, and a secured reader still
  // exchanging keys acknowledges none, so the reliable writer fills and blocks.
  struct Greeting {
    int said = -1;  // what the last HELLO said (has theirs: 1, not yet: 0), -1 before any
    std::chrono::steady_clock::time_point at{};
  };
  std::vector<Greeting> greeted(n);
  // A peer matched once is not "not seen" at the deadline even if it has gone since: two
  // hosts both waiting for a third give up within milliseconds of each other, and the
  // one giving up later would otherwise name the one that gave up first (it was there).
  std::vector<char> seen(n, 0);
  const auto again = std::min<std::chrono::nanoseconds>(std::chrono::milliseconds(100),
                                                        std::chrono::nanoseconds(config_.lease_ns / 4));
  for (;;) {
    std::vector<std::size_t> to_greet;
    {
      std::unique_lock lock(m.mutex);
      lost_check();
      bool all = true;
      for (std::size_t p = 0; p < n; ++p) {
        if (p == self) continue;
        const auto& peer = m.peers[p];
        if (peer.hello && peer.fingerprint != fp) {
          // The peer must hear it too: it may have this host's HELLO already (so it will not
          // see a mismatch of its own) or not yet have heard from this host at all.
          // A HELLO sent before the peer's reader knows this writer may be lost: a few, 100 ms
          // apart, once matched.
          lock.unlock();
          for (int i = 0; i < 5; ++i) {
            if (matched(p)) {
              m.write_host(p, Kind::hello, 1, 0, fp_bytes);
              (void)dds_wait_for_acks(m.writers[p], DDS_MSECS(100));
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
          }
          throw StartError(fmt::format("host '{}' runs a different topology ({}) than this one ({})", config_.hosts[p],
                                       peer.fingerprint, fp));
        }
        if (!(peer.hello && peer.has_ours)) all = false;
      }
      if (all) break;
      for (std::size_t p = 0; p < n; ++p) {
        if (p != self) to_greet.push_back(p);
      }
    }
    for (std::size_t p = 0; p < n; ++p) {
      if (p != self && !seen[p]) seen[p] = matched(p);
    }
    if (std::chrono::steady_clock::now() > deadline) {
      const std::vector<std::string> unseen = missing([&](std::size_t p) { return seen[p] != 0; });
      if (!unseen.empty()) timed_out("not seen", unseen);
      const std::lock_guard lock(m.mutex);
      const auto quiet = missing([&](std::size_t p) { return m.peers[p].hello && m.peers[p].has_ours; });
      if (!quiet.empty()) timed_out("seen but not answering", quiet);
      // (every peer answered since the check above: the loop ends at its next turn)
    }
    for (std::size_t p : to_greet) {
      if (!matched(p)) continue;
      int has_theirs;
      {
        const std::lock_guard lock(m.mutex);
        has_theirs = m.peers[p].hello ? 1 : 0;
      }
      const auto now = std::chrono::steady_clock::now();
      if (has_theirs == greeted[p].said && now - greeted[p].at < again) continue;
      m.write_host(p, Kind::hello, has_theirs, 0, fp_bytes);
      greeted[p] = {has_theirs, now};
    }
    std::unique_lock lock(m.mutex);
    m.cv.wait_for(lock, std::min<std::chrono::nanoseconds>(std::chrono::milliseconds(20), again));
  }
  // Tell the peers once more that this host has theirs (they may still wait for that).
  for (std::size_t p = 0; p < n; ++p) {
    if (p != self) m.write_host(p, Kind::hello, 1, 0, fp_bytes);
  }

  // 2. Clocks: every host against the leader (host 0), by 16 round trips (a ping not
  // answered within 100 ms is sent again).
  if (self != 0) {
    for (;;) {
      std::unique_lock lock(m.mutex);
      const std::size_t before = m.pongs.size();
      if (before >= 16) break;
      lock.unlock();
      m.write_host(0, Kind::ping, system_ns());
      lock.lock();
      m.cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return m.pongs.size() > before || m.peers[0].lost; });
      lost_check();
      if (std::chrono::steady_clock::now() > deadline) timed_out("not answering the clock's round trips", {config_.hosts[0]});
    }
    std::int64_t offset = 0, uncertainty = 0;
    {
      const std::lock_guard lock(m.mutex);
      if (m.pongs.empty()) timed_out("not answering the clock's round trips", {config_.hosts[0]});
      const auto best = *std::min_element(m.pongs.begin(), m.pongs.end(),
                                          [](const auto& a, const auto& b) { return a[2] - a[0] < b[2] - b[0]; });
      offset = best[1] - (best[0] + best[2]) / 2;  // Cristian: the leader's clock minus this one's
      uncertainty = (best[2] - best[0]) / 2;
    }
    // 3. READY with the offset, until the leader's START comes.
    for (;;) {
      m.write_host(0, Kind::ready, offset, uncertainty);
      std::unique_lock lock(m.mutex);
      if (m.cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return m.epoch_sys.has_value() || m.peers[0].lost; })) {
        lost_check();
        break;
      }
      if (std::chrono::steady_clock::now() > deadline) timed_out("not starting the run", {config_.hosts[0]});
    }
  } else {
    std::unique_lock lock(m.mutex);
    while (!m.cv.wait_for(lock, std::chrono::milliseconds(100), [&] {
      for (std::size_t p = 1; p < n; ++p) {
        if (!m.peers[p].ready && !m.peers[p].lost) return false;
      }
      return true;
    })) {
      if (std::chrono::steady_clock::now() > deadline) {
        timed_out("not ready (clock round trips unfinished)", missing([&](std::size_t p) { return m.peers[p].ready; }));
      }
    }
    lost_check();
    m.offsets.assign(n, 0);
    m.uncertainties.assign(n, 0);
    for (std::size_t p = 1; p < n; ++p) {
      m.offsets[p] = m.peers[p].offset_ns;
      m.uncertainties[p] = m.peers[p].uncertainty_ns;
    }
    m.epoch_sys = system_ns() + std::chrono::duration_cast<std::chrono::nanoseconds>(lead).count();
    for (std::size_t p = 1; p < n; ++p) m.write_start(p);
  }
  // The epoch on this host's clocks: the leader's time minus this host's offset.
  const std::lock_guard lock(m.mutex);
  const std::int64_t local_epoch = *m.epoch_sys - m.offsets[self];
  return std::chrono::steady_clock::now() + std::chrono::nanoseconds(local_epoch - system_ns());
}

void Host::send_stop() {
  if (!impl_->opened) return;
  for (std::size_t p = 0; p < config_.hosts.size(); ++p) {
    if (p != config_.self) impl_->write_host(p, Kind::stop, 0);
  }
}

void Host::send_bye() {
  if (!impl_->opened) return;  // open() failed: no peer has seen this host
  {
    // From now on a peer that goes is no loss: this host's run is over too (the hosts
    // end together, and one busy writing its records may miss a lease).
    const std::lock_guard lock(impl_->mutex);
    impl_->leaving = true;
  }
  for (std::size_t p = 0; p < config_.hosts.size(); ++p) {
    if (p != config_.self) impl_->write_host(p, Kind::bye, 0);
  }
  // Each peer has the BYE before this host's writers go (which its liveliness would
  // otherwise report first, as a lost host). A peer gone already is not waited for.
  for (std::size_t p = 0; p < config_.hosts.size(); ++p) {
    if (p != config_.self) (void)dds_wait_for_acks(impl_->writers[p], DDS_MSECS(500));
  }
}


std::vector<PeerClock> Host::clocks() const {
  const std::lock_guard lock(impl_->mutex);
  std::vector<PeerClock> v;
  const auto& m = *impl_;
  if (m.offsets.empty()) return v;
  const std::size_t self = config_.self;
  for (std::size_t p = 0; p < config_.hosts.size(); ++p) {
    if (p == self) continue;
    // The peer minus this host = (leader - this) - (leader - peer).
    v.push_back({config_.hosts[p], static_cast<double>(m.offsets[self] - m.offsets[p]) * 1e-3,
                 static_cast<double>(m.uncertainties[self] + m.uncertainties[p]) * 1e-3});
  }
  return v;
}

std::vector<TransportLatency> Host::transport() const {
  const std::lock_guard lock(impl_->mutex);
  std::vector<TransportLatency> v;
  for (const auto& [id, r] : impl_->received) {
    std::vector<float> s = r.transport_us;
    std::sort(s.begin(), s.end());
    auto pct = [&](double q) { return s.empty() ? 0.0 : static_cast<double>(s[static_cast<std::size_t>(q * static_cast<double>(s.size() - 1))]); };
    auto it = impl_->crossings.find(id);
    v.push_back({id, it == impl_->crossings.end() ? "" : it->second->channel->name(), r.n, pct(0.5), pct(0.99),
                 s.empty() ? 0.0 : static_cast<double>(s.back()), r.n ? r.modelled_ns / static_cast<double>(r.n) * 1e-3 : 0.0});
  }
  return v;
}

}  // namespace csp::dds
