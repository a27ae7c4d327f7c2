#include "fake_driver.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <thread>

namespace r2r::fake_driver {

namespace {

void sleep_s(double s) {
  if (s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(s));
}

constexpr const char* kName = "r2r-fake-driver " R2R_VERSION_STRING;

}  // namespace

FakeDriver::FakeDriver(Options options, const Config& config)
    : o_(std::move(options)),
      config_(config),
      relay_(config.device.resolve(), config.timeline, config.pull_in, config.plant),
      writer_(static_cast<std::size_t>(config.timeline.samples())),
      samples_(config.timeline.samples()),
      u_(static_cast<std::size_t>(samples_)),
      x3_ref_(static_cast<std::size_t>(samples_)) {
  capture_.i.resize(static_cast<std::size_t>(samples_));
}

void FakeDriver::log(const std::string& s) const {
  if (o_.verbose) std::fprintf(stderr, "r2r-fake-driver: %s\n", s.c_str());
}

bool FakeDriver::once(std::int64_t at, std::int64_t op, const char* name) {
  if (at < 0 || op != at || fired_.count(name)) return false;
  fired_.insert(name);
  std::fprintf(stderr, "r2r-fake-driver: injecting '%s' at operation %lld\n", name, static_cast<long long>(op));
  return true;
}

bool FakeDriver::wait_for_close(double max_s) {
  const std::int64_t deadline = proto::monotonic_ms() + static_cast<std::int64_t>(max_s * 1000.0);
  for (;;) {
    const std::int64_t left = deadline - proto::monotonic_ms();
    if (left <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
    const auto r = reader_.read_from(fd_);
    if (r == proto::FrameReader::Read::closed || r == proto::FrameReader::Read::error) return true;
    reader_.clear();
  }
}

bool FakeDriver::connect_socket() {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (o_.socket.size() >= sizeof addr.sun_path) return false;
  std::memcpy(addr.sun_path, o_.socket.c_str(), o_.socket.size() + 1);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return false;
  }
  fd_ = fd;
  reader_.clear();
  return true;
}

bool FakeDriver::send(std::span<const std::uint8_t> frame) {
  if (fd_ < 0) return false;
  if (!proto::send_frame(fd_, frame, proto::monotonic_ms() + 2000)) {
    ::close(fd_);  // the connection is gone (or stuck): reconnect and replay what is not acknowledged
    fd_ = -1;
    return false;
  }
  last_sent_ms_ = proto::monotonic_ms();
  return true;
}

bool FakeDriver::next_frame(proto::Frame* f, int timeout_ms, bool* lost) {
  *lost = false;
  const std::int64_t deadline = proto::monotonic_ms() + timeout_ms;
  for (;;) {
    proto::FrameError err = proto::FrameError::none;
    if (reader_.next(f, &err)) return true;
    if (err != proto::FrameError::none) {
      std::fprintf(stderr, "r2r-fake-driver: corrupt frame from the daemon: %s\n", proto::to_string(err));
      *lost = true;
      return false;
    }
    const std::int64_t left = deadline - proto::monotonic_ms();
    if (left <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
    const auto r = reader_.read_from(fd_);
    if (r == proto::FrameReader::Read::closed || r == proto::FrameReader::Read::error) {
      // Frames that arrived before the close are still delivered first.
      if (reader_.next(f, &err)) return true;
      *lost = true;
      return false;
    }
  }
}

bool FakeDriver::side_frame(const proto::Frame& f) {
  switch (static_cast<proto::Type>(f.type)) {
    case proto::Type::ack: {
      proto::Ack a;
      if (!proto::decode(f.payload, &a)) return true;
      const auto it = std::find_if(unacked_.begin(), unacked_.end(),
                                   [&a](const Kept& k) { return k.header.operation == a.operation; });
      if (it == unacked_.end()) return true;  // an ack for a capture this process does not hold (fine)
      unacked_.erase(it);
      if (a.status == proto::AckStatus::rejected) {
        ++result_.rejected;
        std::fprintf(stderr, "r2r-fake-driver: operation %lld rejected: %.*s\n", static_cast<long long>(a.operation),
                     static_cast<int>(a.reason.size()), a.reason.data());
      } else {
        ++result_.acknowledged;
        if (a.status == proto::AckStatus::duplicate) ++result_.duplicates_acked;
        log("operation " + std::to_string(a.operation) + " " + proto::to_string(a.status));
      }
      return true;
    }
    case proto::Type::fault: {
      proto::Fault fa;
      if (proto::decode(f.payload, &fa))
        std::fprintf(stderr, "r2r-fake-driver: daemon fault %s: %.*s\n", proto::to_string(fa.code),
                     static_cast<int>(fa.message.size()), fa.message.data());
      return true;
    }
    case proto::Type::pull_in:
      // The simulator already runs the pull-in guarantee itself (§5.4); a real driver applies the pulse here.
      return true;
    case proto::Type::heartbeat:
      return true;
    default:
      log(std::string("unexpected frame ") + proto::to_string(static_cast<proto::Type>(f.type)));
      return true;
  }
}

bool FakeDriver::send_capture(const Kept& k, bool inject) {
  const std::int64_t op = k.header.operation;
  std::vector<double> i = k.i;
  proto::CaptureHeader h = k.header;
  std::span<const double> samples(i);
  if (inject && once(o_.nan_at, op, "nan")) i[i.size() / 2] = std::nan("");
  if (inject && once(o_.inf_at, op, "inf")) i[i.size() / 3] = std::numeric_limits<double>::infinity();
  if (inject && once(o_.short_at, op, "short")) samples = samples.first(samples.size() - 10);
  if (inject && once(o_.long_at, op, "long")) {
    i.resize(i.size() + 10, i.back());
    samples = std::span<const double>(i);
  }
  h.samples = static_cast<std::uint32_t>(samples.size());
  std::vector<double> u = k.u;  // flux actuation: as long as the current (also when injected short or long)
  if (!u.empty()) u.resize(samples.size(), u.back());
  if (inject && !u.empty() && once(o_.no_voltage_at, op, "no_voltage")) {
    u.clear();
    h.flags &= ~proto::kAppliedVoltage;
  }
  const auto frame = writer_.capture(h, samples, u);
  if (inject && once(o_.timeout_at, op, "timeout")) sleep_s(o_.stall >= 0 ? o_.stall : 2.0 * capture_timeout_);
  if (inject && once(o_.oversized_at, op, "oversized")) {
    // A header that claims a payload of ~4 GiB (the receiver must refuse it without allocating), then a
    // little of the real frame.
    std::vector<std::uint8_t> bad(frame.begin(), frame.begin() + 64);
    bad[8] = bad[9] = bad[10] = bad[11] = 0xff;
    return send(bad);
  }
  if (inject && once(o_.corrupt_at, op, "corrupt")) {
    std::vector<std::uint8_t> bad(frame.begin(), frame.end());
    bad[bad.size() / 2] ^= 0x5a;
    return send(bad);
  }
  if (inject && once(o_.disconnect_at, op, "disconnect")) {
    send(frame.first(frame.size() / 2));
    ::close(fd_);
    fd_ = -1;
    return false;
  }
  if (!send(frame)) return false;
  if (inject && once(o_.duplicate_at, op, "duplicate")) return send(frame);
  return true;
}

bool FakeDriver::play(const Served& p) {
  const std::int64_t op = p.operation;
  if (p.samples != static_cast<std::uint32_t>(samples_)) {
    std::fprintf(stderr, "r2r-fake-driver: profile of %u samples, expected %d\n", p.samples, samples_);
    return false;
  }
  proto::decode_samples(p.u, u_.data());
  if (std::all_of(u_.begin(), u_.end(), [this](double v) { return v == u_.front(); })) ++result_.safe_profiles;
  PlantFault fault;
  if (p.flux) {
    // The driver's flux loop closes on λ̂ at f_s: the same stage as the simulated relay's.
    proto::decode_samples(p.x3_ref, x3_ref_.data());
    fault = relay_.execute(FluxReference{u_, x3_ref_, p.R_hat}, op, &capture_);
  } else {
    fault = relay_.execute(u_, op, &capture_);
  }
  if (!fault.ok) {
    send(writer_.fault({proto::FaultCode::driver, op, fault.reason}));
    return true;
  }
  if (o_.realtime) sleep_s(config_.timeline.t_f + relay_.trace().pull_in_duration);
  Kept k;
  k.header.operation = op;
  k.header.profile_crc = p.profile_crc;
  k.header.f_s = config_.timeline.f_s;
  k.header.R_hat = capture_.R_hat;
  k.header.v_c = capture_.v_c;
  k.header.v_c_first = capture_.v_c_first;
  bool closed = capture_.closed;
  const bool forced_open = o_.open_from >= 0 && op >= o_.open_from;
  if (forced_open) closed = false;
  std::uint32_t flags = proto::kFailureKnown;
  if (!o_.no_closed_flag || forced_open) flags |= proto::kClosedKnown;
  if (capture_.impact_measured) flags |= proto::kImpactMeasured;
  if (closed) flags |= proto::kClosed;
  if (capture_.pull_in_applied) flags |= proto::kPullInApplied;
  if (capture_.failure) flags |= proto::kFailure;
  if (p.flux) flags |= proto::kAppliedVoltage;
  k.header.flags = flags;
  k.header.samples = static_cast<std::uint32_t>(samples_);
  k.header.clipped = static_cast<std::uint32_t>(capture_.clipped);
  k.i = capture_.i;
  if (o_.preflux_noise_from >= 0 && op >= o_.preflux_noise_from) {
    // White noise on the samples the adequacy monitor estimates σ from, none on the rest (reproducible per id).
    std::mt19937_64 gen(static_cast<std::uint64_t>(op));
    std::normal_distribution<double> noise(0.0, o_.preflux_noise);
    const auto preflux = static_cast<std::size_t>(std::lround(config_.timeline.t_p * config_.timeline.f_s));
    for (std::size_t j = 0; j < std::min(preflux, k.i.size()); ++j) k.i[j] += noise(gen);
  }
  if (p.flux) k.u = capture_.u;
  if (once(o_.r_hat_at, op, "r_hat")) k.header.R_hat = o_.r_hat;
  if (once(o_.wrong_id_at, op, "wrong_id")) k.header.operation = op + 1;
  if (once(o_.fault_then_next_at, op, "fault_then_next")) {
    // A confused driver: it gives up on operation `op`, then claims to have played the one after it.
    if (!send(writer_.fault({proto::FaultCode::driver, op, "injected fault"}))) return false;
    k.header.operation = op + 1;
  }
  unacked_.push_back(k);
  return send_capture(unacked_.back(), true);
}

FakeDriver::Session FakeDriver::session() {
  proto::Hello hello;
  hello.version = o_.protocol_version;
  hello.flags = proto::kSensesClosed | (config_.plant.sensor.impact_sensor ? proto::kHasImpactSensor : 0u) |
                (o_.voltage_only ? 0u : proto::kTracksFlux) | proto::kReadsLimits;
  hello.power_up_R_hat = relay_.power_up_resistance();
  hello.name = kName;
  // A daemon that refuses the connection (busy) says why and closes at once: read that even if the hello
  // could not be sent.
  if (o_.no_hello && fired_.insert("no-hello").second) {
    std::fprintf(stderr, "r2r-fake-driver: injecting 'no_hello' on the first connection\n");
    wait_for_close(60);
    return Session::lost;
  }
  const bool sent = proto::send_frame(fd_, writer_.hello(hello), proto::monotonic_ms() + 2000);

  proto::Frame f;
  bool lost = false;
  for (;;) {
    if (!next_frame(&f, sent ? 10000 : 200, &lost)) return Session::lost;
    if (f.type == static_cast<std::uint16_t>(proto::Type::welcome)) break;
    if (f.type == static_cast<std::uint16_t>(proto::Type::fault)) {
      proto::Fault fa;
      proto::decode(f.payload, &fa);
      result_.message = std::string(fa.message);
      std::fprintf(stderr, "r2r-fake-driver: refused by the daemon (%s): %s\n", proto::to_string(fa.code),
                   result_.message.c_str());
      if (fa.code == proto::FaultCode::version) return result_.exit_code = 3, Session::fatal;
      if (fa.code == proto::FaultCode::capability) return result_.exit_code = 5, Session::fatal;
      return Session::refused;
    }
  }
  proto::Welcome w;
  if (!proto::decode(f.payload, &w)) return Session::lost;
  if (w.samples != static_cast<std::uint32_t>(samples_) || std::fabs(w.f_s - config_.timeline.f_s) > 1e-9 * w.f_s) {
    result_.message = "the daemon's window (" + std::to_string(w.samples) + " samples at " + std::to_string(w.f_s) +
                      " Hz) is not this driver's";
    std::fprintf(stderr, "r2r-fake-driver: %s\n", result_.message.c_str());
    return result_.exit_code = 1, Session::fatal;
  }
  max_unacked_ = std::max<std::uint32_t>(1, w.max_unacked);
  capture_timeout_ = w.capture_timeout;
  heartbeat_interval_ = w.heartbeat_interval;
  log("welcome from '" + std::string(w.name) + "', last durable operation " + std::to_string(w.last_durable));
  if ((w.flags & proto::kWelcomeLimits) != 0)
    log("rails " + std::to_string(w.limits.u_min) + " .. " + std::to_string(w.limits.u_max) + " V, pull-in " +
        ((w.flags & proto::kPullInFollows) != 0 ? "after every profile" : "never asked"));

  // Captures the daemon has not acknowledged are sent again, in order: it stores them once (by id).
  for (const Kept& k : std::vector<Kept>(unacked_.begin(), unacked_.end())) {
    ++result_.replayed;
    log("replaying operation " + std::to_string(k.header.operation));
    if (!send_capture(k, false)) return Session::lost;
  }

  std::int64_t next_switch = proto::monotonic_ms();
  for (;;) {
    if (o_.operations >= 0 && result_.acknowledged >= o_.operations) return Session::done;
    const std::size_t limit = std::min<std::size_t>(static_cast<std::size_t>(o_.pipeline), max_unacked_);
    const bool want_more = o_.operations < 0 ||
                           result_.acknowledged + static_cast<std::int64_t>(unacked_.size()) < o_.operations;
    const std::int64_t now = proto::monotonic_ms();
    if (want_more && unacked_.size() < limit && now >= next_switch) {
      if (!send(writer_.profile_request())) return Session::lost;
      for (;;) {
        if (!next_frame(&f, 60000, &lost)) return Session::lost;
        Served served;
        if (f.type == static_cast<std::uint16_t>(proto::Type::profile)) {
          proto::ProfileHeader h;
          if (!proto::decode(f.payload, &h, &served.u)) {
            std::fprintf(stderr, "r2r-fake-driver: malformed profile\n");
            return Session::lost;
          }
          served.operation = h.operation, served.samples = h.samples, served.profile_crc = h.profile_crc;
        } else if (f.type == static_cast<std::uint16_t>(proto::Type::flux_profile) && !o_.voltage_only) {
          proto::FluxProfileHeader h;
          if (!proto::decode(f.payload, &h, &served.u, &served.x3_ref)) {
            std::fprintf(stderr, "r2r-fake-driver: malformed flux profile\n");
            return Session::lost;
          }
          served.operation = h.operation, served.samples = h.samples, served.profile_crc = h.profile_crc;
          served.flux = true;
          served.R_hat = h.R_hat;
        } else {
          side_frame(f);
          continue;
        }
        if (once(o_.silent_at, served.operation, "silent")) {
          // The profile is taken and never played: no capture, no heartbeat. The daemon's capture timeout
          // drops the connection; the operation is served again after the reconnect.
          wait_for_close(60);
          return Session::lost;
        }
        if (!play(served)) return fd_ < 0 ? Session::lost : Session::fatal;
        break;
      }
      next_switch = proto::monotonic_ms() + static_cast<std::int64_t>(o_.period * 1000.0);
      continue;
    }
    std::int64_t wait = static_cast<std::int64_t>(heartbeat_interval_ * 1000.0);
    if (want_more && unacked_.size() < limit) wait = std::min<std::int64_t>(wait, std::max<std::int64_t>(0, next_switch - now));
    if (next_frame(&f, static_cast<int>(std::max<std::int64_t>(wait, 1)), &lost)) {
      side_frame(f);
    } else if (lost) {
      return Session::lost;
    } else if (proto::monotonic_ms() - last_sent_ms_ >= static_cast<std::int64_t>(heartbeat_interval_ * 1000.0)) {
      if (!send(writer_.heartbeat({++heartbeat_seq_}))) return Session::lost;
    }
  }
}

Result FakeDriver::run() {
  std::int64_t last_connected = proto::monotonic_ms();
  bool first = true;
  for (;;) {
    if (!connect_socket()) {
      if (proto::monotonic_ms() - last_connected > static_cast<std::int64_t>(o_.give_up * 1000.0)) {
        result_.message = "no daemon at " + o_.socket + " for " + std::to_string(o_.give_up) + " s";
        if (result_.exit_code == 0) result_.exit_code = o_.operations >= 0 ? 4 : 0;
        return result_;
      }
      sleep_s(o_.reconnect_delay);
      continue;
    }
    if (!first) ++result_.reconnects;
    first = false;
    const Session s = session();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    if (s != Session::refused) last_connected = proto::monotonic_ms();  // a refusal is no connection
    if (s == Session::done || s == Session::fatal) return result_;
    if (s == Session::refused &&
        proto::monotonic_ms() - last_connected > static_cast<std::int64_t>(o_.give_up * 1000.0)) {
      result_.exit_code = o_.operations >= 0 ? 4 : 0;
      return result_;
    }
    sleep_s(o_.reconnect_delay);
  }
}

}  // namespace r2r::fake_driver
