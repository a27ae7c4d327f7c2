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

FakeDriver::~FakeDriver() { r2r_driver_close(d_); }

void FakeDriver::log(const std::string& s) const {
  if (o_.verbose) std::fprintf(stderr, "r2r-fake-driver: %s\n", s.c_str());
}

bool FakeDriver::once(std::int64_t at, std::int64_t op, const char* name) {
  if (at < 0 || op != at || fired_.count(name)) return false;
  fired_.insert(name);
  std::fprintf(stderr, "r2r-fake-driver: injecting '%s' at operation %lld\n", name, static_cast<long long>(op));
  return true;
}

bool FakeDriver::no_hello() {
  fired_.insert("no-hello");
  const std::int64_t give_up = proto::monotonic_ms() + static_cast<std::int64_t>(o_.give_up * 1000.0);
  for (;;) {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    if (o_.socket.size() >= sizeof addr.sun_path) return false;
    std::memcpy(addr.sun_path, o_.socket.c_str(), o_.socket.size() + 1);
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return false;
    if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
      std::fprintf(stderr, "r2r-fake-driver: injecting 'no_hello' on the first connection\n");
      // Read (and drop) whatever comes until the daemon closes the connection (at most 60 s).
      proto::FrameReader reader(16 * static_cast<std::size_t>(samples_) + 4096);
      const std::int64_t deadline = proto::monotonic_ms() + 60000;
      for (std::int64_t left; (left = deadline - proto::monotonic_ms()) > 0;) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
        const auto r = reader.read_from(fd);
        if (r == proto::FrameReader::Read::closed || r == proto::FrameReader::Read::error) break;
        reader.clear();
      }
      ::close(fd);
      ++result_.reconnects;  // the library's first connection is this program's second
      sleep_s(o_.reconnect_delay);
      return true;
    }
    ::close(fd);
    if (proto::monotonic_ms() > give_up) return false;
    sleep_s(o_.reconnect_delay);
  }
}

void FakeDriver::tamper(r2r_driver_test_send* s) {
  const Kept& k = current_;
  const std::int64_t op = k.header.operation;
  if (s->operation != op) return;
  // The samples, their count and the applied voltage: a frame of the fake driver's own writer.
  std::vector<double> i = k.i;
  proto::CaptureHeader h = k.header;
  std::span<const double> samples(i);
  bool rewritten = false;
  if (once(o_.nan_at, op, "nan")) i[i.size() / 2] = std::nan(""), rewritten = true;
  if (once(o_.inf_at, op, "inf")) i[i.size() / 3] = std::numeric_limits<double>::infinity(), rewritten = true;
  if (once(o_.short_at, op, "short")) samples = samples.first(samples.size() - 10), rewritten = true;
  if (once(o_.long_at, op, "long")) {
    i.resize(i.size() + 10, i.back());
    samples = std::span<const double>(i);
    rewritten = true;
  }
  h.samples = static_cast<std::uint32_t>(samples.size());
  std::vector<double> u = k.u;  // flux actuation: as long as the current (also when injected short or long)
  if (!u.empty()) u.resize(samples.size(), u.back());
  if (!u.empty() && once(o_.no_voltage_at, op, "no_voltage")) {
    u.clear();
    h.flags &= ~proto::kAppliedVoltage;
    rewritten = true;
  }
  if (rewritten) {
    const auto frame = writer_.capture(h, samples, u);
    tampered_.assign(frame.begin(), frame.end());
    s->frame = tampered_.data();
    s->size = tampered_.size();
  }
  // Then what happens to the frame on the wire.
  if (once(o_.timeout_at, op, "timeout")) {
    r2r_driver_welcome w{};
    r2r_driver_get_welcome(d_, &w);
    sleep_s(o_.stall >= 0 ? o_.stall : 2.0 * w.capture_timeout);
  }
  if (once(o_.oversized_at, op, "oversized")) {
    // A header that claims a payload of ~4 GiB (the receiver must refuse it without allocating), then a
    // little of the real frame.
    tampered_.assign(s->frame, s->frame + 64);
    tampered_[8] = tampered_[9] = tampered_[10] = tampered_[11] = 0xff;
    s->frame = tampered_.data();
    s->size = tampered_.size();
  } else if (once(o_.corrupt_at, op, "corrupt")) {
    tampered_.assign(s->frame, s->frame + s->size);
    tampered_[tampered_.size() / 2] ^= 0x5a;
    s->frame = tampered_.data();
  } else if (once(o_.disconnect_at, op, "disconnect")) {
    s->size /= 2;  // half the frame, then the connection is closed
    s->action = R2R_DRIVER_TEST_SEND_THEN_DROP;
  } else if (once(o_.duplicate_at, op, "duplicate")) {
    s->action = R2R_DRIVER_TEST_SEND_TWICE;
  }
}

void FakeDriver::on_fault(std::uint32_t code, std::int64_t operation, std::string_view message, bool in_hello) {
  const char* name = proto::to_string(static_cast<proto::FaultCode>(code));
  if (in_hello) {
    refusal_ = code;
    result_.message = std::string(message);
    std::fprintf(stderr, "r2r-fake-driver: refused by the daemon (%s): %s\n", name, result_.message.c_str());
    return;
  }
  std::fprintf(stderr, "r2r-fake-driver: daemon fault %s (operation %lld): %.*s\n", name,
               static_cast<long long>(operation), static_cast<int>(message.size()), message.data());
}

void FakeDriver::on_ack(std::int64_t operation, std::uint32_t status, std::string_view reason) {
  const auto s = static_cast<proto::AckStatus>(status);
  if (s == proto::AckStatus::rejected)
    std::fprintf(stderr, "r2r-fake-driver: operation %lld rejected: %.*s\n", static_cast<long long>(operation),
                 static_cast<int>(reason.size()), reason.data());
  else
    log("operation " + std::to_string(operation) + " " + proto::to_string(s));
}

int FakeDriver::play(const r2r_driver_profile& p) {
  const std::int64_t op = p.operation;
  std::copy(p.u, p.u + samples_, u_.begin());
  if (std::all_of(u_.begin(), u_.end(), [this](double v) { return v == u_.front(); })) ++result_.safe_profiles;
  PlantFault fault;
  if (p.flux) {
    // The driver's flux loop closes on λ̂ at f_s: the same stage as the simulated relay's.
    std::copy(p.x3_ref, p.x3_ref + samples_, x3_ref_.begin());
    fault = relay_.execute(FluxReference{u_, x3_ref_, p.R_hat}, op, &capture_);
  } else {
    fault = relay_.execute(u_, op, &capture_);
  }
  if (!fault.ok) return r2r_driver_fault(d_, op, fault.reason.c_str());
  if (o_.realtime) sleep_s(config_.timeline.t_f + relay_.trace().pull_in_duration);
  Kept& k = current_;
  k.header = {};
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
  const bool with_u = p.flux && capture_.u.size() == static_cast<std::size_t>(samples_);
  if (with_u) flags |= proto::kAppliedVoltage;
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
  if (with_u) k.u = capture_.u;
  else k.u.clear();
  if (o_.r_hat_scale != 1.0) k.header.R_hat *= o_.r_hat_scale;
  if (once(o_.r_hat_at, op, "r_hat")) k.header.R_hat = o_.r_hat;
  if (once(o_.wrong_id_at, op, "wrong_id")) k.header.operation = op + 1;
  if (once(o_.fault_then_next_at, op, "fault_then_next")) {
    // A confused driver: it gives up on operation `op`, then claims to have played the one after it.
    if (const int st = r2r_driver_fault(d_, op, "injected fault"); st != R2R_DRIVER_OK) return st;
    k.header.operation = op + 1;
  }
  r2r_driver_profile claimed = p;
  claimed.operation = k.header.operation;
  r2r_driver_capture_data c{};
  c.flags = flags & ~proto::kAppliedVoltage;
  c.R_hat = k.header.R_hat;
  c.v_c = k.header.v_c;
  c.v_c_first = k.header.v_c_first;
  c.i = k.i.data();
  c.u = with_u ? k.u.data() : nullptr;
  c.clipped = k.header.clipped;
  if (p.flux && !with_u) claimed.flux = 0;  // no voltage to send: the capture of a voltage profile
  return r2r_driver_capture(d_, &claimed, &c);
}

Result FakeDriver::run() {
  if (o_.no_hello && !no_hello()) {
    result_.message = "no daemon at " + o_.socket + " for " + std::to_string(o_.give_up) + " s";
    result_.exit_code = o_.operations >= 0 ? 4 : 0;
    return result_;
  }
  r2r_driver_config c{};
  c.struct_size = sizeof c;
  c.socket_path = o_.socket.c_str();
  c.name = kName;
  c.spool_dir = nullptr;  // the captures are kept in memory: a fake driver that dies loses them
  c.capabilities = R2R_DRIVER_SENSES_CLOSED | (config_.plant.sensor.impact_sensor ? R2R_DRIVER_IMPACT_SENSOR : 0u) |
                   (o_.voltage_only ? 0u : R2R_DRIVER_TRACKS_FLUX);
  c.power_up_R_hat = relay_.power_up_resistance();
  c.f_s = config_.timeline.f_s;
  c.samples = static_cast<std::uint32_t>(samples_);
  c.reconnect_delay = o_.reconnect_delay;
  c.io_timeout = 2.0;
  c.welcome_timeout = 10.0;
  // What a datasheet says of this plant's chain: the simulator's own stages (a first-order filter).
  const PlantEffects& fx = config_.plant.effects;
  const r2r_driver_chain chain{fx.current_sensor.gain,
                               fx.current_sensor.offset,
                               fx.current_sensor.cutoff,
                               1.0,
                               std::nan(""),
                               static_cast<double>(fx.current_sensor.delay),
                               fx.driver.gain,
                               fx.driver.drop,
                               fx.driver.lag};
  if (o_.report_chain) c.chain = &chain;
  char err[600];
  d_ = r2r_driver_open(&c, err, sizeof err);
  if (d_ == nullptr) {
    result_.message = err;
    result_.exit_code = 1;
    return result_;
  }
  r2r_driver_test_hooks hooks{};
  hooks.hello_version = o_.protocol_version;
  hooks.ctx = this;
  hooks.before_capture_send = [](void* x, r2r_driver_test_send* s) { static_cast<FakeDriver*>(x)->tamper(s); };
  hooks.on_fault = [](void* x, std::uint32_t code, std::int64_t op, const char* m, std::size_t n, int in_hello) {
    static_cast<FakeDriver*>(x)->on_fault(code, op, std::string_view(m, n), in_hello != 0);
  };
  hooks.on_ack = [](void* x, std::int64_t op, std::uint32_t status, const char* m, std::size_t n) {
    static_cast<FakeDriver*>(x)->on_ack(op, status, std::string_view(m, n));
  };
  r2r_driver_test_set_hooks(d_, &hooks);

  std::int64_t last_connected = proto::monotonic_ms(), next_switch = 0;
  std::int64_t stopping = -1;  // the reconnect count at which the daemon said it is stopping (-1: it did not)
  r2r_driver_stats st{};
  const auto collect = [&] {
    r2r_driver_get_stats(d_, &st);
    result_.acknowledged = st.acknowledged;
    result_.duplicates_acked = st.duplicates;
    result_.rejected = st.rejected;
    result_.replayed = st.replayed;
  };
  const std::int64_t reconnects_before = result_.reconnects;
  bool was_up = false;
  for (;;) {
    collect();
    result_.reconnects = reconnects_before + st.reconnects;
    if (o_.operations >= 0 && result_.acknowledged >= o_.operations) return result_;
    r2r_driver_welcome w{};
    const bool up = r2r_driver_get_welcome(d_, &w) == R2R_DRIVER_OK;
    const std::int64_t now = proto::monotonic_ms();
    if (up) last_connected = now, refusal_ = 0;
    if (up && !was_up) {
      char m[240];
      if (w.has_limits)
        std::snprintf(m, sizeof m, "welcome: last durable operation %lld, rails %g .. %g V, pull-in %g V for %g s %s",
                      static_cast<long long>(w.last_durable), w.u_min, w.u_max, w.pull_in_voltage, w.pull_in_duration,
                      w.pull_in_follows ? "after every profile" : "never asked");
      else
        std::snprintf(m, sizeof m, "welcome: last durable operation %lld", static_cast<long long>(w.last_durable));
      log(m);
    }
    was_up = up;
    if (stopping >= 0 && st.reconnects != stopping) stopping = -1;  // a new daemon (or the same, started again)
    const std::int64_t limit = std::min<std::int64_t>(o_.pipeline, up ? std::max<std::uint32_t>(1, w.max_unacked) : 1);
    const bool want_more = o_.operations < 0 || result_.acknowledged + st.unacked < o_.operations;
    const bool room = up && stopping < 0 && want_more && st.unacked < limit;
    int rc;
    if (room && now >= next_switch) {
      r2r_driver_profile p;
      rc = r2r_driver_request(d_, &p, 60.0);
      if (rc == R2R_DRIVER_OK) {
        if (once(o_.silent_at, p.operation, "silent")) {
          // The profile is taken and never played: no capture, no heartbeat. The daemon's capture timeout
          // drops the connection; the operation is served again after the reconnect.
          r2r_driver_test_wait_for_close(d_, 60);
          rc = R2R_DRIVER_DISCONNECTED;
        } else {
          rc = play(p);
        }
        next_switch = proto::monotonic_ms() + static_cast<std::int64_t>(o_.period * 1000.0);
      }
    } else if (!up) {
      rc = r2r_driver_poll(d_, 0.001);  // connects (hello, welcome, replay) once
    } else {
      double wait = w.heartbeat_interval;
      if (room) wait = std::min(wait, static_cast<double>(next_switch - now) / 1000.0);
      rc = r2r_driver_poll(d_, std::max(wait, 0.001));  // returns at the first ack
    }
    switch (rc) {
      case R2R_DRIVER_OK:
      case R2R_DRIVER_TIMEOUT:
      case R2R_DRIVER_FULL:
        break;
      case R2R_DRIVER_SHUTTING_DOWN:
        collect();
        stopping = st.reconnects;  // no new profiles: wait for the daemon to close, then reconnect
        break;
      case R2R_DRIVER_DISCONNECTED:
        if (proto::monotonic_ms() - last_connected > static_cast<std::int64_t>(o_.give_up * 1000.0)) {
          if (refusal_ == 0) result_.message = "no daemon at " + o_.socket + " for " + std::to_string(o_.give_up) + " s";
          result_.exit_code = o_.operations >= 0 ? 4 : 0;
          collect();
          return result_;
        }
        sleep_s(o_.reconnect_delay);
        break;
      case R2R_DRIVER_REFUSED: {
        const auto code = static_cast<proto::FaultCode>(refusal_);
        result_.exit_code = code == proto::FaultCode::version ? 3 : code == proto::FaultCode::capability ? 5 : 1;
        if (refusal_ == 0) {  // the library refused r2rd's welcome: another window, or flux without a loop
          result_.message = r2r_driver_last_error(d_);
          std::fprintf(stderr, "r2r-fake-driver: %s\n", result_.message.c_str());
          if (result_.message.find("no flux loop") != std::string::npos) result_.exit_code = 5;
        }
        collect();
        return result_;
      }
      default:
        result_.message = r2r_driver_last_error(d_);
        result_.exit_code = 1;
        collect();
        return result_;
    }
  }
}

}  // namespace r2r::fake_driver
