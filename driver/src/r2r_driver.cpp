// libr2r-driver (include/r2r/driver.h): the driver side of the driver protocol over r2rd's codec
// (daemon/src/driver_protocol.hpp, frame_io.hpp). Every buffer is sized in r2r_driver_open(); the request →
// capture path only fills them.
#include "r2r/driver.h"

#include <dirent.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "driver_protocol.hpp"
#include "frame_io.hpp"
#include "test_hooks.h"

namespace proto = r2r::daemon::proto;

namespace {

constexpr std::size_t kSpoolSlots = 64;  // the protocol's largest max_unacked
constexpr const char* kSpoolSuffix = ".r2rcap";

// A capture kept until r2rd acknowledges it: its frame exactly as sent (a replay is the same bytes).
struct Spooled {
  std::int64_t operation = 0;
  std::vector<std::uint8_t> frame;  // capacity reserved at open
  std::size_t size = 0;
  bool used = false;
};

void sleep_ms(std::int64_t ms) {
  if (ms <= 0) return;
  timespec t{static_cast<time_t>(ms / 1000), static_cast<long>((ms % 1000) * 1'000'000)};
  while (::nanosleep(&t, &t) != 0 && errno == EINTR) {
  }
}

std::int64_t ms_of(double s) { return static_cast<std::int64_t>(std::llround(s * 1000.0)); }

}  // namespace

struct r2r_driver {
  explicit r2r_driver(const r2r_driver_config& c)
      : socket_path(c.socket_path),
        name(c.name != nullptr ? c.name : "libr2r-driver"),
        spool_dir(c.spool_dir != nullptr ? c.spool_dir : ""),
        capabilities(c.capabilities),
        power_up_R_hat(c.power_up_R_hat),
        f_s(c.f_s),
        samples(c.samples),
        reconnect_ms(ms_of(c.reconnect_delay > 0 ? c.reconnect_delay : 0.2)),
        io_ms(std::max<std::int64_t>(1, ms_of(c.io_timeout > 0 ? c.io_timeout : 1.0))),
        welcome_ms(ms_of(c.welcome_timeout > 0 ? c.welcome_timeout : 60.0)),
        reports_chain(c.struct_size >= offsetof(r2r_driver_config, chain) + sizeof c.chain && c.chain != nullptr),
        writer(c.samples),
        reader(16 * static_cast<std::size_t>(c.samples) + 4096),
        u(c.samples),
        x3(c.samples) {
    for (Spooled& s : spool) s.frame.resize(proto::kHeaderBytes + proto::kTrailerBytes + 128 + 16 * c.samples);
    error[0] = '\0';
    if (reports_chain) {
      const r2r_driver_chain& k = *c.chain;
      chain.v = {k.sensor_gain, k.sensor_offset, k.sensor_cutoff, k.sensor_order, k.sensor_q,
                 k.sensor_delay, k.driver_gain, k.driver_drop, k.driver_lag};
    }
  }

  // ---- configuration
  std::string socket_path, name, spool_dir;
  std::uint32_t capabilities;
  double power_up_R_hat, f_s;
  std::uint32_t samples;
  std::int64_t reconnect_ms, io_ms, welcome_ms;
  bool reports_chain;
  proto::HelloChain chain;  // what the hello says of the driver's chain (with reports_chain)

  // ---- connection
  int fd = -1;
  int spool_fd = -1;  // the spool directory (fsync after a rename)
  bool welcomed = false, refused = false, ever_connected = false, shutting_down = false;
  r2r_driver_welcome welcome{};
  proto::FrameWriter writer;
  proto::FrameReader reader;
  std::int64_t last_sent_ms = 0, next_connect_ms = 0;
  std::uint64_t heartbeat_seq = 0;

  // ---- the operation being played
  std::vector<double> u, x3;
  r2r_driver_profile served{};

  Spooled spool[kSpoolSlots];
  std::size_t spooled = 0;
  r2r_driver_stats stats{};
  char error[600];
  r2r_driver_test_hooks hooks{};  // test_hooks.h: all null unless r2r-fake-driver sets them

  int fail(int status, const char* format, ...) __attribute__((format(printf, 3, 4))) {
    va_list a;
    va_start(a, format);
    std::vsnprintf(error, sizeof error, format, a);
    va_end(a);
    return status;
  }

  // ---- connection ----------------------------------------------------------------------------------------

  void drop() {
    if (fd >= 0) ::close(fd);
    fd = -1;
    welcomed = false;
    reader.clear();
  }

  bool send(std::span<const std::uint8_t> frame) {
    if (fd < 0 || frame.empty()) return false;
    if (!proto::send_frame(fd, frame, proto::monotonic_ms() + io_ms)) {
      fail(R2R_DRIVER_DISCONNECTED, "sending to r2rd failed: %s", std::strerror(errno));
      drop();
      return false;
    }
    last_sent_ms = proto::monotonic_ms();
    return true;
  }

  // The next frame before `deadline` (CLOCK_MONOTONIC ms): OK, TIMEOUT or DISCONNECTED (the connection is
  // dropped: closed by r2rd, a read error, a corrupt frame).
  int next_frame(proto::Frame* f, std::int64_t deadline) {
    for (;;) {
      proto::FrameError e = proto::FrameError::none;
      if (reader.next(f, &e)) return R2R_DRIVER_OK;
      if (e != proto::FrameError::none) {
        fail(R2R_DRIVER_DISCONNECTED, "corrupt frame from r2rd: %s", proto::to_string(e));
        drop();
        return R2R_DRIVER_DISCONNECTED;
      }
      const std::int64_t left = deadline - proto::monotonic_ms();
      if (left <= 0) return R2R_DRIVER_TIMEOUT;
      pollfd p{fd, POLLIN, 0};
      const int n = ::poll(&p, 1, static_cast<int>(std::min<std::int64_t>(left, 1 << 30)));
      if (n < 0 && errno != EINTR) return fail(R2R_DRIVER_ERROR, "poll: %s", std::strerror(errno));
      if (n <= 0) continue;
      const auto r = reader.read_from(fd);
      if (r == proto::FrameReader::Read::closed || r == proto::FrameReader::Read::error) {
        if (reader.next(f, &e)) return R2R_DRIVER_OK;  // what came before the close still counts
        fail(R2R_DRIVER_DISCONNECTED, "r2rd closed the connection");
        drop();
        return R2R_DRIVER_DISCONNECTED;
      }
    }
  }

  // Handles a frame that is not the one awaited: acks, heartbeats, faults, pull-in requests.
  void side(const proto::Frame& f) {
    switch (static_cast<proto::Type>(f.type)) {
      case proto::Type::ack: {
        proto::Ack a;
        if (!proto::decode(f.payload, &a)) return;
        for (Spooled& s : spool) {
          if (!s.used || s.operation != a.operation) continue;
          unspool(&s);
          if (hooks.on_ack != nullptr)
            hooks.on_ack(hooks.ctx, a.operation, static_cast<std::uint32_t>(a.status), a.reason.data(), a.reason.size());
          if (a.status == proto::AckStatus::rejected) {
            ++stats.rejected;
            fail(R2R_DRIVER_OK, "r2rd rejected the capture of operation %lld: %.*s",
                 static_cast<long long>(a.operation), static_cast<int>(a.reason.size()), a.reason.data());
          } else {
            ++stats.acknowledged;
            if (a.status == proto::AckStatus::duplicate) ++stats.duplicates;
          }
          return;
        }
        return;
      }
      case proto::Type::fault: {
        proto::Fault fa;
        if (!proto::decode(f.payload, &fa)) return;
        ++stats.faults_received;
        if (hooks.on_fault != nullptr)
          hooks.on_fault(hooks.ctx, static_cast<std::uint32_t>(fa.code), fa.operation, fa.message.data(),
                         fa.message.size(), 0);
        if (fa.code == proto::FaultCode::shutting_down) shutting_down = true;
        fail(R2R_DRIVER_OK, "r2rd fault %s (operation %lld): %.*s", proto::to_string(fa.code),
             static_cast<long long>(fa.operation), static_cast<int>(fa.message.size()), fa.message.data());
        return;
      }
      case proto::Type::pull_in: {
        proto::PullIn p;
        if (proto::decode(f.payload, &p) && p.operation == served.operation) {
          served.pull_in = 1;
          served.pull_in_voltage = p.voltage;
          served.pull_in_duration = p.duration;
        }
        return;
      }
      default:
        return;  // heartbeat echoes; anything else is not for the driver to act on
    }
  }

  bool connect_socket() {
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    if (socket_path.size() >= sizeof a.sun_path) return fail(false, "socket path too long: %s", socket_path.c_str());
    std::memcpy(a.sun_path, socket_path.c_str(), socket_path.size() + 1);
    const int s = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (s < 0) return fail(false, "socket: %s", std::strerror(errno));
    if (::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      fail(false, "cannot connect to %s: %s", socket_path.c_str(), std::strerror(errno));
      ::close(s);
      return false;
    }
    ::fcntl(s, F_SETFL, ::fcntl(s, F_GETFL) | O_NONBLOCK);
    fd = s;
    reader.clear();
    return true;
  }

  // Connected and welcomed (the spool replayed), or why not, trying until `deadline`.
  int ensure(std::int64_t deadline) {
    if (refused) return R2R_DRIVER_REFUSED;
    while (!welcomed) {
      const std::int64_t now = proto::monotonic_ms();
      if (now < next_connect_ms) {
        if (next_connect_ms > deadline) return R2R_DRIVER_DISCONNECTED;
        sleep_ms(next_connect_ms - now);
      }
      next_connect_ms = proto::monotonic_ms() + reconnect_ms;
      if (!connect_socket()) continue;
      const int st = handshake();
      if (st == R2R_DRIVER_REFUSED) {
        drop();
        return st;
      }
      if (welcomed) break;
      drop();
      if (proto::monotonic_ms() >= deadline) return R2R_DRIVER_DISCONNECTED;
    }
    return R2R_DRIVER_OK;
  }

  int handshake() {
    proto::Hello h;
    if (hooks.hello_version != 0) h.version = hooks.hello_version;
    h.flags = capabilities | proto::kReadsLimits | (reports_chain ? proto::kReportsChain : 0u);
    h.power_up_R_hat = power_up_R_hat;
    h.name = name;
    h.chain = chain;
    if (!send(writer.hello(h))) return R2R_DRIVER_DISCONNECTED;
    const std::int64_t deadline = proto::monotonic_ms() + welcome_ms;
    proto::Frame f;
    for (;;) {
      // r2rd may wait for its first plan before it welcomes: keep the connection alive meanwhile.
      const int st = next_frame(&f, std::min(deadline, proto::monotonic_ms() + 1000));
      if (st == R2R_DRIVER_DISCONNECTED) return st;
      if (st == R2R_DRIVER_TIMEOUT) {
        if (proto::monotonic_ms() >= deadline) return fail(R2R_DRIVER_DISCONNECTED, "no welcome from r2rd");
        if (!send(writer.heartbeat({++heartbeat_seq}))) return R2R_DRIVER_DISCONNECTED;
        continue;
      }
      if (f.type == static_cast<std::uint16_t>(proto::Type::welcome)) break;
      if (f.type == static_cast<std::uint16_t>(proto::Type::fault)) {
        proto::Fault fa;
        proto::decode(f.payload, &fa);
        if (hooks.on_fault != nullptr)
          hooks.on_fault(hooks.ctx, static_cast<std::uint32_t>(fa.code), fa.operation, fa.message.data(),
                         fa.message.size(), 1);
        fail(R2R_DRIVER_DISCONNECTED, "r2rd refused the hello (%s): %.*s", proto::to_string(fa.code),
             static_cast<int>(fa.message.size()), fa.message.data());
        if (fa.code == proto::FaultCode::version || fa.code == proto::FaultCode::capability ||
            fa.code == proto::FaultCode::implausible) {
          refused = true;
          return R2R_DRIVER_REFUSED;
        }
        return R2R_DRIVER_DISCONNECTED;  // busy, refused peer, ...: try again later
      }
    }
    proto::Welcome w;
    if (!proto::decode(f.payload, &w)) return fail(R2R_DRIVER_DISCONNECTED, "malformed welcome from r2rd");
    if (w.samples != samples || !(std::fabs(w.f_s - f_s) <= 1e-9 * f_s)) {
      refused = true;
      return fail(R2R_DRIVER_REFUSED, "r2rd's window is %u samples at %.9g Hz, this driver's %u at %.9g Hz",
                  w.samples, w.f_s, samples, f_s);
    }
    welcome.last_durable = w.last_durable;
    welcome.max_unacked = std::clamp<std::uint32_t>(w.max_unacked, 1, kSpoolSlots);
    welcome.capture_timeout = w.capture_timeout;
    welcome.heartbeat_interval = w.heartbeat_interval > 0 ? w.heartbeat_interval : 1.0;
    welcome.flux_actuation = (w.flags & proto::kFluxActuation) != 0;
    welcome.pull_in_follows = (w.flags & proto::kPullInFollows) != 0;
    welcome.has_limits = (w.flags & proto::kWelcomeLimits) != 0;
    const double nan = std::nan("");
    welcome.u_min = welcome.has_limits ? w.limits.u_min : nan;
    welcome.u_max = welcome.has_limits ? w.limits.u_max : nan;
    welcome.pull_in_voltage = welcome.has_limits ? w.limits.pull_in_voltage : nan;
    welcome.pull_in_duration = welcome.has_limits ? w.limits.pull_in_duration : nan;
    welcome.max_impact_speed = welcome.has_limits ? w.limits.max_impact_speed : nan;
    if (welcome.flux_actuation && (capabilities & R2R_DRIVER_TRACKS_FLUX) == 0) {
      refused = true;
      return fail(R2R_DRIVER_REFUSED, "r2rd runs flux actuation and this driver has no flux loop");
    }
    if (ever_connected) ++stats.reconnects;
    ever_connected = true;
    // Every capture still held, oldest first, before anything else.
    for (std::size_t k = 0; k < spooled_order(); ++k) {
      Spooled* s = order_[k];
      ++stats.replayed;
      if (!send({s->frame.data(), s->size})) return R2R_DRIVER_DISCONNECTED;
    }
    welcomed = true;
    shutting_down = false;
    return R2R_DRIVER_OK;
  }

  // The used spool slots in operation order, into order_ (no allocation).
  Spooled* order_[kSpoolSlots];
  std::size_t spooled_order() {
    std::size_t n = 0;
    for (Spooled& s : spool)
      if (s.used) order_[n++] = &s;
    std::sort(order_, order_ + n, [](const Spooled* a, const Spooled* b) { return a->operation < b->operation; });
    return n;
  }

  // ---- the spool -----------------------------------------------------------------------------------------

  void spool_path(char* out, std::size_t n, std::int64_t op, bool tmp) const {
    std::snprintf(out, n, "%s/%lld%s%s", spool_dir.c_str(), static_cast<long long>(op), kSpoolSuffix,
                  tmp ? ".tmp" : "");
  }

  // Written, synced and renamed into place (then the directory synced) before the frame is sent.
  int persist(const Spooled& s) {
    if (spool_dir.empty()) return R2R_DRIVER_OK;
    char tmp[4200], final_path[4200];
    spool_path(tmp, sizeof tmp, s.operation, true);
    spool_path(final_path, sizeof final_path, s.operation, false);
    const int f = ::open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (f < 0) return fail(R2R_DRIVER_ERROR, "spool: cannot create %s: %s", tmp, std::strerror(errno));
    std::size_t done = 0;
    while (done < s.size) {
      const ssize_t w = ::write(f, s.frame.data() + done, s.size - done);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) {
        const int e = errno;
        ::close(f);
        ::unlink(tmp);
        return fail(R2R_DRIVER_ERROR, "spool: cannot write %s: %s", tmp, std::strerror(e));
      }
      done += static_cast<std::size_t>(w);
    }
    if (::fdatasync(f) != 0 || ::close(f) != 0 || ::rename(tmp, final_path) != 0 ||
        (spool_fd >= 0 && ::fsync(spool_fd) != 0)) {
      const int e = errno;
      ::unlink(tmp);
      return fail(R2R_DRIVER_ERROR, "spool: cannot make %s durable: %s", final_path, std::strerror(e));
    }
    return R2R_DRIVER_OK;
  }

  void unspool(Spooled* s) {
    if (!spool_dir.empty()) {
      char path[4200];
      spool_path(path, sizeof path, s->operation, false);
      ::unlink(path);
    }
    s->used = false;
    --spooled;
    stats.unacked = static_cast<std::int64_t>(spooled);
  }

  // Loads the captures a previous run left (open time: allocation allowed).
  bool load_spool() {
    if (spool_dir.empty()) return true;
    spool_fd = ::open(spool_dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (spool_fd < 0) return fail(false, "spool directory %s: %s", spool_dir.c_str(), std::strerror(errno));
    DIR* dir = ::opendir(spool_dir.c_str());
    if (dir == nullptr) return fail(false, "spool directory %s: %s", spool_dir.c_str(), std::strerror(errno));
    std::vector<std::string> names;
    while (dirent* e = ::readdir(dir)) names.emplace_back(e->d_name);
    ::closedir(dir);
    std::sort(names.begin(), names.end());
    for (const std::string& n : names) {
      const std::string path = spool_dir + "/" + n;
      if (n.size() > 4 && n.compare(n.size() - 4, 4, ".tmp") == 0) {
        ::unlink(path.c_str());  // never renamed into place: never sent
        continue;
      }
      if (n.size() <= std::strlen(kSpoolSuffix) || n.compare(n.size() - std::strlen(kSpoolSuffix), std::string::npos,
                                                           kSpoolSuffix) != 0)
        continue;
      std::FILE* in = std::fopen(path.c_str(), "rb");
      if (in == nullptr) return fail(false, "spool: cannot read %s: %s", path.c_str(), std::strerror(errno));
      std::vector<std::uint8_t> bytes;
      std::uint8_t chunk[8192];
      for (std::size_t got; (got = std::fread(chunk, 1, sizeof chunk, in)) > 0;) bytes.insert(bytes.end(), chunk, chunk + got);
      std::fclose(in);
      proto::FrameReader r(bytes.size() + 16);
      proto::Frame f;
      proto::FrameError e = proto::FrameError::none;
      proto::CaptureHeader h;
      std::span<const std::uint8_t> i, uu;
      if (!r.feed(bytes) || !r.next(&f, &e) || f.type != static_cast<std::uint16_t>(proto::Type::capture) ||
          !proto::decode(f.payload, &h, &i, &uu) || r.pending() != 0)
        return fail(false, "spool: %s is not a capture frame (damaged? move it aside)", path.c_str());
      if (h.samples != samples)
        return fail(false, "spool: %s holds a capture of %u samples, this driver's window has %u", path.c_str(),
                    h.samples, samples);
      if (spooled == kSpoolSlots) return fail(false, "spool: more than %zu captures in %s", kSpoolSlots, spool_dir.c_str());
      Spooled& s = *std::find_if(std::begin(spool), std::end(spool), [](const Spooled& x) { return !x.used; });
      if (bytes.size() > s.frame.size()) return fail(false, "spool: %s is too large", path.c_str());
      std::memcpy(s.frame.data(), bytes.data(), bytes.size());
      s.size = bytes.size();
      s.operation = h.operation;
      s.used = true;
      ++spooled;
    }
    stats.unacked = static_cast<std::int64_t>(spooled);
    return true;
  }

  // ---- the operations of the API -------------------------------------------------------------------------

  int request(r2r_driver_profile* out, double timeout_s) {
    const std::int64_t deadline = proto::monotonic_ms() + ms_of(std::max(0.0, timeout_s));
    if (const int st = ensure(deadline); st != R2R_DRIVER_OK) return st;
    proto::Frame f;
    while (spooled >= welcome.max_unacked) {  // wait for acks first, keeping the connection alive
      const std::int64_t hb = last_sent_ms + ms_of(welcome.heartbeat_interval);
      if (proto::monotonic_ms() >= hb) {
        if (!send(writer.heartbeat({++heartbeat_seq}))) return R2R_DRIVER_DISCONNECTED;
        continue;
      }
      const int st = next_frame(&f, std::min(deadline, hb));
      if (st == R2R_DRIVER_TIMEOUT) {
        if (proto::monotonic_ms() < deadline) continue;
        return fail(R2R_DRIVER_FULL, "%zu captures wait for their acks", spooled);
      }
      if (st != R2R_DRIVER_OK) return st;
      side(f);
    }
    if (!send(writer.profile_request())) return R2R_DRIVER_DISCONNECTED;
    served = {};
    for (;;) {
      const int st = next_frame(&f, deadline);
      if (st == R2R_DRIVER_TIMEOUT) return fail(R2R_DRIVER_TIMEOUT, "no profile from r2rd in time");
      if (st != R2R_DRIVER_OK) return st;
      const auto type = static_cast<proto::Type>(f.type);
      if (type == proto::Type::profile) {
        proto::ProfileHeader h;
        std::span<const std::uint8_t> bytes;
        if (!proto::decode(f.payload, &h, &bytes) || h.samples != samples) {
          drop();
          return fail(R2R_DRIVER_DISCONNECTED, "malformed profile from r2rd");
        }
        proto::decode_samples(bytes, u.data());
        served.operation = h.operation, served.samples = h.samples, served.profile_crc = h.profile_crc;
        served.x3_ref = nullptr;
        served.R_hat = std::nan("");
        break;
      }
      if (type == proto::Type::flux_profile) {
        proto::FluxProfileHeader h;
        std::span<const std::uint8_t> a, b;
        if (!proto::decode(f.payload, &h, &a, &b) || h.samples != samples) {
          drop();
          return fail(R2R_DRIVER_DISCONNECTED, "malformed flux profile from r2rd");
        }
        proto::decode_samples(a, u.data());
        proto::decode_samples(b, x3.data());
        served.operation = h.operation, served.samples = h.samples, served.profile_crc = h.profile_crc;
        served.flux = 1;
        served.x3_ref = x3.data();
        served.R_hat = h.R_hat;
        break;
      }
      if (type == proto::Type::fault) {
        side(f);
        if (shutting_down) return R2R_DRIVER_SHUTTING_DOWN;
        continue;
      }
      side(f);
    }
    served.u = u.data();
    served.pull_in_voltage = served.pull_in_duration = std::nan("");
    // The pull-in request is written right after the profile: with pull_in_follows it is read now (within the
    // I/O timeout); an r2rd that does not announce it still gets its buffered one taken.
    const std::int64_t pull_deadline = welcome.pull_in_follows ? proto::monotonic_ms() + io_ms : 0;
    while (!served.pull_in) {
      const int st = next_frame(&f, pull_deadline);
      if (st != R2R_DRIVER_OK) break;
      side(f);
    }
    *out = served;
    return R2R_DRIVER_OK;
  }

  int capture(const r2r_driver_profile* p, const r2r_driver_capture_data* c) {
    if (p == nullptr || c == nullptr || c->i == nullptr) return fail(R2R_DRIVER_ERROR, "capture: no current samples");
    if (p->samples != samples) return fail(R2R_DRIVER_ERROR, "capture: the profile is not of this window");
    if (p->flux && c->u == nullptr)
      return fail(R2R_DRIVER_ERROR, "capture: a flux profile's capture needs the voltage the loop applied (u)");
    Spooled* s = nullptr;
    for (Spooled& x : spool)
      if (x.used && x.operation == p->operation) s = &x;  // the same operation played again: replaces it
    if (s == nullptr) {
      if (spooled == kSpoolSlots) return fail(R2R_DRIVER_FULL, "the spool is full");
      s = std::find_if(std::begin(spool), std::end(spool), [](const Spooled& x) { return !x.used; });
      s->used = true;
      ++spooled;
    }
    proto::CaptureHeader h;
    h.operation = p->operation;
    h.profile_crc = p->profile_crc;
    h.flags = (c->flags & 0x3fu) | (c->u != nullptr ? proto::kAppliedVoltage : 0u);
    h.f_s = f_s;
    h.R_hat = c->R_hat;
    h.v_c = c->v_c;
    h.v_c_first = c->v_c_first;
    h.samples = samples;
    h.clipped = c->u != nullptr ? c->clipped : 0u;
    const auto frame = writer.capture(h, {c->i, samples},
                                      c->u != nullptr ? std::span<const double>(c->u, samples) : std::span<const double>());
    std::memcpy(s->frame.data(), frame.data(), frame.size());
    s->size = frame.size();
    s->operation = p->operation;
    stats.unacked = static_cast<std::int64_t>(spooled);
    if (const int st = persist(*s); st != R2R_DRIVER_OK) {
      s->used = false;  // never sent: r2rd serves the operation again after its capture timeout
      --spooled;
      stats.unacked = static_cast<std::int64_t>(spooled);
      return st;
    }
    if (fd < 0 || !welcomed) return fail(R2R_DRIVER_DISCONNECTED, "not connected: the capture is spooled");
    if (hooks.before_capture_send != nullptr) return send_tampered(*s);
    if (!send({s->frame.data(), s->size})) return R2R_DRIVER_DISCONNECTED;
    return R2R_DRIVER_OK;
  }

  // A capture's first send through the test hook (test_hooks.h): other bytes, twice, or cut off.
  int send_tampered(const Spooled& s) {
    r2r_driver_test_send t{s.operation, s.frame.data(), s.size, R2R_DRIVER_TEST_SEND};
    hooks.before_capture_send(hooks.ctx, &t);
    if (!send({t.frame, t.size})) return R2R_DRIVER_DISCONNECTED;
    if (t.action == R2R_DRIVER_TEST_SEND_TWICE && !send({t.frame, t.size})) return R2R_DRIVER_DISCONNECTED;
    if (t.action == R2R_DRIVER_TEST_SEND_THEN_DROP) {
      drop();
      return fail(R2R_DRIVER_DISCONNECTED, "the connection was dropped after the capture (test hook)");
    }
    return R2R_DRIVER_OK;
  }

  int wait_for_close(double max_s) {
    if (fd < 0 || !welcomed) return R2R_DRIVER_DISCONNECTED;
    const std::int64_t deadline = proto::monotonic_ms() + ms_of(std::max(0.0, max_s));
    for (;;) {
      const std::int64_t left = deadline - proto::monotonic_ms();
      if (left <= 0) return R2R_DRIVER_TIMEOUT;
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(std::min<std::int64_t>(left, 1 << 30))) <= 0) continue;
      const auto r = reader.read_from(fd);
      if (r == proto::FrameReader::Read::closed || r == proto::FrameReader::Read::error) {
        drop();
        return R2R_DRIVER_OK;
      }
      reader.clear();
    }
  }

  int poll_for(double timeout_s) {
    const std::int64_t deadline = proto::monotonic_ms() + ms_of(std::max(0.0, timeout_s));
    if (const int st = ensure(deadline); st != R2R_DRIVER_OK) return st;
    proto::Frame f;
    for (;;) {
      const std::int64_t hb = last_sent_ms + ms_of(welcome.heartbeat_interval);
      if (proto::monotonic_ms() >= hb && !send(writer.heartbeat({++heartbeat_seq}))) return R2R_DRIVER_DISCONNECTED;
      const int st = next_frame(&f, std::min(deadline, last_sent_ms + ms_of(welcome.heartbeat_interval)));
      if (st == R2R_DRIVER_OK) {
        const std::int64_t acks = stats.acknowledged + stats.rejected;
        side(f);
        if (stats.acknowledged + stats.rejected != acks) return R2R_DRIVER_OK;  // room in the spool: return now
        continue;
      }
      if (st != R2R_DRIVER_TIMEOUT) return st;
      if (proto::monotonic_ms() >= deadline) return shutting_down ? R2R_DRIVER_SHUTTING_DOWN : R2R_DRIVER_OK;
    }
  }
};

extern "C" {

r2r_driver* r2r_driver_open(const r2r_driver_config* c, char* err, size_t err_size) {
  auto say = [&](const char* m) {
    if (err != nullptr && err_size > 0) std::snprintf(err, err_size, "%s", m);
    return nullptr;
  };
  // A config of the first layout ends before `chain` (the appended field is then not read).
  if (c == nullptr || c->struct_size < offsetof(r2r_driver_config, chain))
    return say("r2r_driver_open: no config (or a struct_size older than any layout)");
  if (c->socket_path == nullptr || c->socket_path[0] == '\0') return say("r2r_driver_open: socket_path is empty");
  if (!(c->f_s > 0 && std::isfinite(c->f_s))) return say("r2r_driver_open: f_s must be a positive rate in Hz");
  if (c->samples == 0 || c->samples > proto::kMaxPayload / 16)
    return say("r2r_driver_open: samples must be in 1 .. 262144");
  r2r_driver* d = nullptr;
  try {  // no exception crosses the C interface
    d = new r2r_driver(*c);
    if (!d->load_spool()) {
      say(d->error);
      r2r_driver_close(d);
      return nullptr;
    }
  } catch (const std::exception& e) {
    r2r_driver_close(d);
    return say(e.what());
  }
  return d;
}

void r2r_driver_close(r2r_driver* d) {
  if (d == nullptr) return;
  d->drop();
  if (d->spool_fd >= 0) ::close(d->spool_fd);
  delete d;
}

int r2r_driver_request(r2r_driver* d, r2r_driver_profile* out, double timeout_s) {
  if (d == nullptr || out == nullptr) return R2R_DRIVER_ERROR;
  return d->request(out, timeout_s);
}

int r2r_driver_capture(r2r_driver* d, const r2r_driver_profile* profile, const r2r_driver_capture_data* c) {
  if (d == nullptr) return R2R_DRIVER_ERROR;
  return d->capture(profile, c);
}

int r2r_driver_fault(r2r_driver* d, int64_t operation, const char* message) {
  if (d == nullptr) return R2R_DRIVER_ERROR;
  if (d->fd < 0 || !d->welcomed) return R2R_DRIVER_DISCONNECTED;
  return d->send(d->writer.fault({proto::FaultCode::driver, operation, message != nullptr ? message : ""}))
             ? R2R_DRIVER_OK
             : R2R_DRIVER_DISCONNECTED;
}

int r2r_driver_poll(r2r_driver* d, double timeout_s) {
  if (d == nullptr) return R2R_DRIVER_ERROR;
  return d->poll_for(timeout_s);
}

int r2r_driver_get_welcome(const r2r_driver* d, r2r_driver_welcome* out) {
  if (d == nullptr || out == nullptr) return R2R_DRIVER_ERROR;
  if (!d->ever_connected) return R2R_DRIVER_DISCONNECTED;
  *out = d->welcome;
  return d->welcomed ? R2R_DRIVER_OK : R2R_DRIVER_DISCONNECTED;
}

void r2r_driver_get_stats(const r2r_driver* d, r2r_driver_stats* out) {
  if (d != nullptr && out != nullptr) *out = d->stats;
}

int r2r_driver_test_set_hooks(r2r_driver* d, const r2r_driver_test_hooks* hooks) {
  if (d == nullptr) return R2R_DRIVER_ERROR;
  d->hooks = hooks != nullptr ? *hooks : r2r_driver_test_hooks{};
  return R2R_DRIVER_OK;
}

int r2r_driver_test_wait_for_close(r2r_driver* d, double max_s) {
  if (d == nullptr) return R2R_DRIVER_ERROR;
  return d->wait_for_close(max_s);
}

const char* r2r_driver_last_error(const r2r_driver* d) { return d != nullptr ? d->error : "no driver"; }

const char* r2r_driver_version(void) { return R2R_DRIVER_VERSION_STRING; }

}  // extern "C"
