#include "driver_executor.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <utility>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "daemon_options.hpp"
#include "driver_chain.hpp"
#include "printable.hpp"
#include "r2r/config/config.hpp"
#include "unix_socket.hpp"

namespace r2r::daemon {

namespace {
constexpr std::int64_t kSendTimeoutMs = 1000;   // a driver that does not read for this long is gone
constexpr std::int64_t kReplayWaitMs = 5000;    // how long a replayed capture waits for the next plan
constexpr std::int64_t kStopAckWaitMs = 5000;   // SIGTERM: how long to wait for the last acks
// A connection that has not said hello within this (or driver.idle_timeout if shorter) is dropped: until then
// it holds the one driver place, so a stuck or stray client must not keep the real driver out for long.
constexpr std::int64_t kHelloTimeoutMs = 5000;
constexpr const char* kName = "r2rd " R2R_VERSION_STRING;
// Refused peers are logged at most once per this interval (with the count of those refused in between): a
// peer that connects in a loop cannot flood the journal.
constexpr std::int64_t kRefusalReportMs = 10'000;
// An applied voltage is the loop's command, clipped to the rails it was told: within them up to rounding.
constexpr double kRailSlack = 1e-9;
// A driver's name as logged and quoted (sanitised: no terminal escapes from a peer reach the journal).
using PeerText = Printable<160>;
// A flux loop that acts keeps its estimate λ̂ within this share of the reference's peak: rebuilt from its applied
// voltage and current, ≤ 0.6 % on the simulated driver (realistic bundle, devices 0..4 of seed 1; docs/
// driver-protocol.md), while the feedforward alone is 28–51 % off there.
constexpr double kFluxTrackingTolerance = 0.05;

struct FluxTracking {
  double error = 0.0;  // max_k |λ̂_k − x3_ref,k| / max_k |x3_ref,k|
  std::size_t at = 0;  // the sample of the largest
};

// λ̂ as the loop integrates it (plant/flux_loop.hpp): Λ_k = Σ_{j<k} h (u_j − R̂ (i_j + i_{j+1})/2), λ̂_0 = 0,
// against the reference. No allocation (the plant thread).
FluxTracking flux_tracking(const std::vector<double>& u, const std::vector<double>& i, const std::vector<double>& x3,
                           double R_hat, double f_s) {
  FluxTracking t;
  const std::size_t n = std::min({u.size(), i.size(), x3.size()});
  double peak = 0.0, worst = 0.0, lambda = 0.0;
  for (std::size_t k = 0; k < n; ++k) peak = std::max(peak, std::fabs(x3[k]));
  for (std::size_t k = 0; k + 1 < n; ++k) {
    lambda += (u[k] - R_hat * 0.5 * (i[k] + i[k + 1])) / f_s;
    if (const double e = std::fabs(lambda - x3[k + 1]); e > worst) worst = e, t.at = k + 1;
  }
  t.error = peak > 0.0 && std::isfinite(worst) ? worst / peak : 0.0;
  return t;
}
}  // namespace

bool strategy_needs_impact_sensor(const std::string& id) { return id == "r2r_dm"; }

DriverLimits make_driver_limits(const Config& config, const DaemonOptions& options) {
  DriverLimits l;
  l.u_min = config.supply.u_min;
  l.u_max = config.supply.u_max;
  l.max_impact_speed = options.max_impact_speed;
  l.R_nominal = config.device.resolve().R;
  l.R_hat_factor = options.R_hat_factor;
  l.needs_impact_sensor = strategy_needs_impact_sensor(config.strategy.id);
  l.strategy_id = config.strategy.id;
  return l;
}

DriverExecutor::DriverExecutor(Shared& shared, const ExecutorSettings& settings, int samples, int listen_fd,
                               std::string config_path, DriverLimits limits)
    : Executor(shared, settings, samples),
      listen_fd_(listen_fd),
      config_path_(std::move(config_path)),
      limits_(std::move(limits)),
      writer_(static_cast<std::size_t>(samples)) {}

DriverExecutor::~DriverExecutor() {
  if (fd_ >= 0) ::close(fd_);
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

bool DriverExecutor::send(std::span<const std::uint8_t> frame) {
  if (fd_ < 0) return false;
  if (proto::send_frame(fd_, frame, proto::monotonic_ms() + kSendTimeoutMs)) return true;
  char why[96];
  std::snprintf(why, sizeof why, "send failed: %s", std::strerror(errno));
  disconnect(why);
  return false;
}

void DriverExecutor::accept_driver() {
  const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
  if (fd < 0) return;
  // Whoever can connect is not yet a driver: the kernel's record of the peer (SO_PEERCRED, taken at connect())
  // must be the configured driver user or a member of the driver group.
  pid_t pid = -1;
  uid_t uid = static_cast<uid_t>(-1);
  gid_t gid = static_cast<gid_t>(-1);
  if (!peer_is_user_or_group(fd, settings_.driver_uid, settings_.driver_gid, &pid, &uid, &gid)) {
    proto::Fault f{proto::FaultCode::refused, 0, "this peer may not attach as the driver (daemon.driver.user/group)"};
    proto::send_frame(fd, writer_.fault(f), proto::monotonic_ms() + 100);
    ::close(fd);
    shared_.driver_refused.fetch_add(1, std::memory_order_relaxed);
    const std::int64_t now = proto::monotonic_ms();
    if (refusal_reported_ms_ == 0 || now - refusal_reported_ms_ >= kRefusalReportMs) {
      report(PlantEvent::Kind::error, 0,
             "refused a driver connection from pid %d uid %d gid %d: not user %d nor in group %d "
             "(daemon.driver.user, daemon.driver.group)%s",
             static_cast<int>(pid), static_cast<int>(uid), static_cast<int>(gid),
             static_cast<int>(settings_.driver_uid), static_cast<int>(settings_.driver_gid),
             refusals_unreported_ > 0 ? "; more refused since the last report" : "");
      refusal_reported_ms_ = now;
      refusals_unreported_ = 0;
    } else {
      ++refusals_unreported_;
      shared_.plant_errors.fetch_add(1, std::memory_order_relaxed);
    }
    return;
  }
  if (fd_ >= 0) {
    // One driver at a time: a second one is told why and closed; the first keeps its connection.
    proto::Fault f{proto::FaultCode::busy, 0, "another driver is attached to this r2rd"};
    proto::send_frame(fd, writer_.fault(f), proto::monotonic_ms() + 100);
    ::close(fd);
    report(PlantEvent::Kind::error, 0, "refused a second driver connection (one is attached)");
    return;
  }
  fd_ = fd;
  reader_.clear();
  hello_done_ = welcome_pending_ = request_pending_ = false;
  last_frame_ms_ = proto::monotonic_ms();
}

void DriverExecutor::disconnect(const char* why) {
  if (fd_ < 0) return;
  const std::size_t partial = reader_.pending();
  if (in_flight_ != nullptr) {
    report(PlantEvent::Kind::error, in_flight_->operation,
           "driver connection lost with operation %lld in flight (%s%s): it is served again when the driver "
           "returns",
           static_cast<long long>(in_flight_->operation), why, partial > 0 ? ", mid-frame" : "");
    keep_for_retry(in_flight_);
    in_flight_ = nullptr;
    shared_.in_flight.store(0, std::memory_order_relaxed);
  } else if (hello_done_) {
    report(PlantEvent::Kind::disconnected, 0, "driver disconnected (%s)", why);
  } else {
    report(PlantEvent::Kind::error, 0, "driver connection closed before a hello (%s)", why);
  }
  if (replay_ != nullptr) {  // the driver replays it again on its next connection
    release(replay_);
    replay_ = nullptr;
  }
  ::close(fd_);
  fd_ = -1;
  reader_.clear();
  hello_done_ = welcome_pending_ = request_pending_ = false;
  shared_.driver_connected.store(false);
}

bool DriverExecutor::refuse_hello(proto::FaultCode code, const char* m) {
  report(PlantEvent::Kind::error, 0, "%s", m);
  send(writer_.fault({code, 0, m}));
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
    reader_.clear();
  }
  return false;
}

bool DriverExecutor::on_hello(const proto::Frame& f) {
  proto::Hello h;
  if (!proto::decode(f.payload, &h)) {
    send(writer_.fault({proto::FaultCode::malformed, 0, "malformed hello"}));
    disconnect("malformed hello");
    return false;
  }
  if (h.version != proto::kVersion) {
    char m[160];
    std::snprintf(m, sizeof m, "unsupported driver protocol version %u: this r2rd speaks version %u", h.version,
                  proto::kVersion);
    report(PlantEvent::Kind::error, 0, "%s", m);
    send(writer_.fault({proto::FaultCode::version, 0, m}));
    if (fd_ >= 0) {
      ::close(fd_);
      fd_ = -1;
      reader_.clear();
    }
    return false;
  }
  const PeerText name(h.name.substr(0, 120));
  char m[900];
  // A power-up R̂ is a measurement or NaN ("not measured"); anything else would become θ7 of the first profile.
  const double R0 = h.power_up_R_hat, factor = limits_.R_hat_factor, Rn = limits_.R_nominal;
  if (!std::isnan(R0) && !(std::isfinite(R0) && R0 > 0.0)) {
    std::snprintf(m, sizeof m,
                  "driver '%s' sent a power-up R_hat of %g ohm, which is not a resistance (send NaN when not "
                  "measured)", name.c_str(), R0);
    return refuse_hello(proto::FaultCode::implausible, m);
  }
  if (!std::isnan(R0) && Rn > 0.0 && !(R0 >= Rn / factor && R0 <= Rn * factor)) {
    std::snprintf(m, sizeof m,
                  "driver '%s' sent a power-up R_hat of %.6g ohm, outside the plausible %.6g .. %.6g ohm "
                  "(daemon.safety.R_hat_factor %g around the configured device's R %.6g ohm in %.200s)",
                  name.c_str(), R0, Rn / factor, Rn * factor, factor, Rn, config_path_.c_str());
    return refuse_hello(proto::FaultCode::implausible, m);
  }
  if (settings_.flux_actuation && (h.flags & proto::kTracksFlux) == 0) {
    // Refused with the reason, before anything is served: a voltage-only driver would play the feedforward
    // alone, without the loop the profile was computed for. The config file and key first: a log line is cut
    // at 240 characters.
    std::snprintf(m, sizeof m,
                  "%.300s: actuation: flux needs a driver that tracks a flux reference, and driver '%.80s' cannot (its "
                  "hello lacks the tracks_flux flag): attach a driver with a flux loop, or set actuation: voltage",
                  config_path_.c_str(), name.c_str());
    return refuse_hello(proto::FaultCode::capability, m);
  }
  if (limits_.needs_impact_sensor && (h.flags & proto::kHasImpactSensor) == 0) {
    // Its cost is the measured impact speed: without a sensor every update would fail and θ̂ stay nominal.
    std::snprintf(m, sizeof m,
                  "%.300s: strategy.id: %.40s needs a measured impact speed, and driver '%.80s' has no impact sensor "
                  "(its hello lacks the impact-sensor flag): attach a driver with one, or choose another strategy "
                  "(nelder_mead needs only the current)",
                  config_path_.c_str(), limits_.strategy_id.c_str(), name.c_str());
    return refuse_hello(proto::FaultCode::capability, m);
  }
  // A chain the driver reports becomes the model's where the config does not set it: a value that is not physics
  // would shape every profile and prediction.
  const bool reports_chain = (h.flags & proto::kReportsChain) != 0;
  if (reports_chain) {
    const std::string bad = check_hello_chain(h.chain, samples_);
    if (!bad.empty()) {
      std::snprintf(m, sizeof m, "driver '%s' reported in its hello's chain %.300s", name.c_str(), bad.c_str());
      return refuse_hello(proto::FaultCode::implausible, m);
    }
  }
  hello_done_ = true;
  limits_told_ = (h.flags & proto::kReadsLimits) != 0;
  hello_flags_ = h.flags;
  shared_.driver_connected.store(true);
  report(PlantEvent::Kind::connected, 0, "driver '%s' attached (power-up R_hat %.6g ohm)", name.c_str(),
         h.power_up_R_hat);
  {
    // Every hello says what it knows of its chain (nothing, without the flag): a driver replaced by one that
    // reports less does not leave the first one's chain in the model. Before the power-up R̂, which starts the
    // first plan: that plan is made with this chain.
    ExecutorMessage m;
    m.kind = ExecutorMessage::Kind::driver_chain;
    m.chain = h.chain;
    shared_.to_worker.push(m);
    shared_.wake_worker.signal();
  }
  if (std::isfinite(h.power_up_R_hat) && h.power_up_R_hat > 0.0) {
    ExecutorMessage m;
    m.kind = ExecutorMessage::Kind::power_up_resistance;
    m.R_hat = h.power_up_R_hat;
    shared_.to_worker.push(m);
    shared_.wake_worker.signal();
  }
  welcome_pending_ = true;
  try_welcome();
  return fd_ >= 0;
}

void DriverExecutor::apply_reconfig() {
  const bool follows = settings_.pull_in_always;
  const double pull_v = settings_.pull_in_voltage, pull_s = settings_.pull_in_duration;
  ExecutorReconfig* r = take_reconfig();  // the new settings_
  if (r == nullptr) return;
  if (r->has_limits) {
    const DriverLimits& n = r->limits;
    const bool told = limits_told_ && (n.u_min != limits_.u_min || n.u_max != limits_.u_max ||
                                       n.max_impact_speed != limits_.max_impact_speed ||
                                       pull_v != settings_.pull_in_voltage || pull_s != settings_.pull_in_duration);
    const bool lacks = n.needs_impact_sensor && (hello_flags_ & proto::kHasImpactSensor) == 0;
    std::swap(limits_, r->limits);
    if (fd_ >= 0 && hello_done_ && (told || lacks || follows != settings_.pull_in_always)) {
      send(writer_.fault({proto::FaultCode::not_ready, 0,
                          "r2rd's config was reloaded and changes what this driver's welcome said (rails, pull-in, "
                          "impact-speed bound or a capability the strategy needs): reconnect"}));
      disconnect("config reloaded: the driver reconnects for the new welcome");
    }
  }
  give_back(r);
}

void DriverExecutor::try_welcome() {
  // The welcome waits for something to serve (the very first plan needs the driver's power-up R̂).
  if (!welcome_pending_ || (!next_ready() && !have_best())) return;
  welcome_pending_ = false;
  proto::Welcome w;
  w.max_unacked = static_cast<std::uint32_t>(settings_.max_unacked);
  w.f_s = settings_.f_s;
  w.samples = static_cast<std::uint32_t>(samples_);
  w.flags = (settings_.flux_actuation ? proto::kFluxActuation : 0u) |
            (settings_.pull_in_always ? proto::kPullInFollows : 0u);
  if (limits_told_) {
    // Only to a driver that said it reads them: an older one checks that the welcome ends after the name.
    w.flags |= proto::kWelcomeLimits;
    w.limits.u_min = limits_.u_min;
    w.limits.u_max = limits_.u_max;
    w.limits.pull_in_voltage = settings_.pull_in_voltage;
    w.limits.pull_in_duration = settings_.pull_in_duration;
    w.limits.max_impact_speed = limits_.max_impact_speed;
  }
  w.last_durable = shared_.last_durable.load();
  w.capture_timeout = settings_.capture_timeout;
  w.heartbeat_interval = settings_.heartbeat_interval;
  w.name = kName;
  send(writer_.welcome(w));
}

void DriverExecutor::try_serve() {
  if (!request_pending_ || fd_ < 0 || welcome_pending_) return;
  const std::int64_t now = proto::monotonic_ms();
  OpSlot* s = nullptr;
  if (in_flight_ != nullptr) {
    // Asked again without a capture: the driver abandoned that switching (or restarted). Same id, same profile.
    s = in_flight_;
    ++s->attempts;
    report(PlantEvent::Kind::info, s->operation, "driver asked again before sending the capture of operation %lld",
           static_cast<long long>(s->operation));
  } else {
    if (unacked_count_ >= static_cast<std::size_t>(settings_.max_unacked)) return;  // wait for acks
    s = serve();
    if (s == nullptr) return;  // nothing ready yet (or the operation limit): the request waits
  }
  request_pending_ = false;
  in_flight_ = s;
  shared_.in_flight.store(s->operation, std::memory_order_relaxed);
  capture_deadline_ms_ = now + static_cast<std::int64_t>(settings_.capture_timeout * 1000.0);
  const Profile& pr = s->planned.profile;
  if (served_flux(*s)) {
    // Flux actuation: the feedforward (the profile's u, whose CRC identifies it), the reference and θ̂7.
    proto::FluxProfileHeader h;
    h.operation = s->operation;
    h.f_s = settings_.f_s;
    h.profile_crc = s->crc;
    h.R_hat = s->planned.used(7);
    if (!send(writer_.flux_profile(h, pr.u, pr.x3_ref))) return;
  } else {
    proto::ProfileHeader h;
    h.operation = s->operation;
    h.f_s = settings_.f_s;
    h.profile_crc = s->crc;
    if (!send(writer_.profile(h, pr.u))) return;
  }
  if (settings_.pull_in_always)
    send(writer_.pull_in({s->operation, settings_.pull_in_voltage, settings_.pull_in_duration}));
}

bool DriverExecutor::served_flux(const OpSlot& s) const {
  return settings_.flux_actuation && s.kind != PlayedKind::safe;
}

bool DriverExecutor::take_capture(const proto::CaptureHeader& h, std::span<const std::uint8_t> samples,
                                  std::span<const std::uint8_t> applied, OpSlot* slot, bool flux_served,
                                  FixedText* why) const {
  char m[200];
  if (h.samples != static_cast<std::uint32_t>(samples_)) {
    std::snprintf(m, sizeof m, "short or long capture: %u samples, the window has %d", h.samples, samples_);
    return why->set(m), false;
  }
  if (!(std::fabs(h.f_s - settings_.f_s) <= 1e-9 * settings_.f_s)) {
    std::snprintf(m, sizeof m, "capture sampled at %.9g Hz, the profile at %.9g Hz", h.f_s, settings_.f_s);
    return why->set(m), false;
  }
  if (h.clipped > h.samples) {
    std::snprintf(m, sizeof m, "clipped counts %u samples of a window of %u", h.clipped, h.samples);
    return why->set(m), false;
  }
  if ((h.flags & proto::kImpactMeasured) != 0) {
    // NaN: no impact. Otherwise a speed: finite, not negative, below the configured bound; the largest is at
    // least the first.
    const double vmax = limits_.max_impact_speed;
    for (const double v : {h.v_c, h.v_c_first})
      if (!std::isnan(v) && !(v >= 0.0 && v <= vmax)) {
        std::snprintf(m, sizeof m,
                      "impact speed %s = %g m/s is not physics: a measured speed is NaN (no impact) or in 0 .. %g "
                      "m/s (daemon.driver.max_impact_speed)",
                      v == h.v_c ? "v_c" : "v_c_first", v, vmax);
        return why->set(m), false;
      }
    if (!std::isnan(h.v_c_first) && !(h.v_c >= h.v_c_first)) {
      std::snprintf(m, sizeof m, "v_c = %g m/s is the largest impact speed, below v_c_first = %g m/s", h.v_c,
                    h.v_c_first);
      return why->set(m), false;
    }
  }
  if (flux_served && applied.empty())
    return why->set("the capture of a flux profile must carry the voltage the driver applied (capture flag bit 6)"),
           false;
  Capture& c = slot->capture;
  proto::decode_samples(samples, c.i.data());
  for (int k = 0; k < samples_; ++k)
    if (!std::isfinite(c.i[static_cast<std::size_t>(k)])) {
      std::snprintf(m, sizeof m, "non-finite current at sample %d", k);
      return why->set(m), false;
    }
  // Flux actuation: what the loop applied (within the capacity reserved for it: no allocation here).
  c.u.resize(applied.size() / 8);
  const double rail_scale = std::max({1.0, std::fabs(limits_.u_min), std::fabs(limits_.u_max)});
  proto::decode_samples(applied, c.u.data());
  for (std::size_t k = 0; k < c.u.size(); ++k)
    if (!std::isfinite(c.u[k])) {
      std::snprintf(m, sizeof m, "non-finite applied voltage at sample %zu", k);
      return why->set(m), false;
    } else if (c.u[k] < limits_.u_min - kRailSlack * rail_scale || c.u[k] > limits_.u_max + kRailSlack * rail_scale) {
      std::snprintf(m, sizeof m, "applied voltage %g V at sample %zu is outside the supply rails %g .. %g V", c.u[k],
                    k, limits_.u_min, limits_.u_max);
      return why->set(m), false;
    }
  c.clipped = static_cast<int>(std::min<std::uint32_t>(h.clipped, static_cast<std::uint32_t>(samples_)));
  c.operation = h.operation;
  c.R_hat = h.R_hat;
  c.impact_measured = (h.flags & proto::kImpactMeasured) != 0;
  c.v_c = c.impact_measured ? h.v_c : Capture::kNaN;
  c.v_c_first = c.impact_measured ? h.v_c_first : Capture::kNaN;
  c.closed_known = (h.flags & proto::kClosedKnown) != 0;
  c.closed = (h.flags & proto::kClosed) != 0;
  c.pull_in_applied = (h.flags & proto::kPullInApplied) != 0;
  c.failure = (h.flags & proto::kFailureKnown) != 0 && (h.flags & proto::kFailure) != 0;
  slot->has_truth = false;
  return true;
}

void DriverExecutor::check_loop_acted(const OpSlot& s) {
  // A loop with any gain moves the command off the feedforward as soon as λ̂ leaves the reference: a capture
  // whose applied voltage is the feedforward in every sample was played without the loop the hello claimed.
  const std::vector<double>& u = s.capture.u;
  const std::vector<double>& u_ff = s.planned.profile.u;
  if (u.empty() || u.size() != u_ff.size()) return;
  if (std::equal(u.begin(), u.end(), u_ff.begin())) {
    report(PlantEvent::Kind::error, s.operation,
           "operation %lld: the driver claims a flux loop (tracks_flux) but applied exactly the feedforward in all "
           "%zu samples: its loop did not act (gains of 0?); the capture is stored as played",
           static_cast<long long>(s.operation), u.size());
    return;
  }
  // Its voltage against the loop it claims: λ̂ rebuilt from u and i with the R̂ it was sent must follow x3_ref.
  // A loop held at a rail cannot track, so a capture with clipped samples is not judged.
  if (s.capture.clipped > 0) return;
  const double R_hat = s.planned.used(7);
  const FluxTracking t = flux_tracking(u, s.capture.i, s.planned.profile.x3_ref, R_hat, settings_.f_s);
  if (t.error <= kFluxTrackingTolerance) return;
  report(PlantEvent::Kind::error, s.operation,
         "operation %lld: the driver's applied voltage does not follow the flux loop it claims (tracks_flux): the "
         "flux linkage rebuilt from it and the current (R_hat %.6g ohm) is %.1f %% of the reference's peak off "
         "x3_ref at sample %zu (a loop that acts: below %.0f %%); the capture is stored as played",
         static_cast<long long>(s.operation), R_hat, 100.0 * t.error, t.at, 100.0 * kFluxTrackingTolerance);
}

void DriverExecutor::reject(std::int64_t operation, const FixedText& why) {
  report(PlantEvent::Kind::error, operation, "capture of operation %lld rejected: %s",
         static_cast<long long>(operation), why.s.data());
  send(writer_.ack({operation, proto::AckStatus::rejected, why.view()}));
}

void DriverExecutor::accepted(OpSlot* slot) {
  if (unacked_count_ < unacked_.size()) unacked_[unacked_count_++] = slot->operation;
  hand_to_worker(slot);
}

bool DriverExecutor::on_capture(const proto::Frame& f) {
  proto::CaptureHeader h;
  std::span<const std::uint8_t> samples, applied;
  if (!proto::decode(f.payload, &h, &samples, &applied)) {
    FixedText why;
    why.set("malformed capture payload (its sample count does not match its length)");
    proto::PayloadReader r(f.payload);
    const std::int64_t op = r.i64();
    if (in_flight_ != nullptr && op == in_flight_->operation) {
      keep_for_retry(in_flight_);
      in_flight_ = nullptr;
      shared_.in_flight.store(0, std::memory_order_relaxed);
    }
    reject(op, why);
    return fd_ >= 0;
  }
  const std::int64_t op = h.operation;
  const std::int64_t durable = shared_.last_durable.load();
  if (op < 1) {
    // No operation has such an id: it is not "already durable", whatever last_durable is.
    char m[120];
    std::snprintf(m, sizeof m, "operation %lld does not exist: operation ids start at 1", static_cast<long long>(op));
    FixedText why;
    why.set(m);
    reject(op, why);
    return fd_ >= 0;
  }
  if (op <= durable) {
    report(PlantEvent::Kind::info, op, "duplicate capture of operation %lld (already durable): acknowledged again",
           static_cast<long long>(op));
    return send(writer_.ack({op, proto::AckStatus::duplicate, "already durable"}));
  }
  if (std::find(unacked_.begin(), unacked_.begin() + static_cast<std::ptrdiff_t>(unacked_count_), op) !=
      unacked_.begin() + static_cast<std::ptrdiff_t>(unacked_count_)) {
    report(PlantEvent::Kind::info, op, "duplicate capture of operation %lld (being stored): ignored",
           static_cast<long long>(op));
    return true;
  }
  FixedText why;
  OpSlot* target = nullptr;
  if (in_flight_ != nullptr && op == in_flight_->operation) {
    target = in_flight_;
    in_flight_ = nullptr;
    shared_.in_flight.store(0, std::memory_order_relaxed);
  } else if (retry_ != nullptr && op == retry_->operation) {
    // The capture of an operation whose connection was lost (a timeout: it came late; a disconnect), sent
    // again on this connection: the same id and, checked below, the same profile, so it is that operation's
    // measurement, counted once and flagged as replayed.
    target = retry_;
    retry_ = nullptr;
    target->replayed = true;
  }
  if (target != nullptr) {
    if (h.profile_crc != target->crc) {
      char m[160];
      std::snprintf(m, sizeof m, "the capture is of another profile (crc %08x, served %08x)", h.profile_crc,
                    target->crc);
      why.set(m);
    } else if (take_capture(h, samples, applied, target, served_flux(*target), &why)) {
      if (served_flux(*target)) check_loop_acted(*target);
      accepted(target);
      return true;
    }
    keep_for_retry(target);
    reject(op, why);
    return fd_ >= 0;
  }
  if (op == shared_.next_operation.load() && replay_ == nullptr && in_flight_ == nullptr && retry_ == nullptr) {
    // A capture this daemon did not serve but whose id is the next one: the driver kept it across a daemon
    // restart. It is matched to what the restored strategy would have served (try_replay). Only while this
    // daemon has no operation of its own in flight or waiting to be served again: a driver that has been served
    // operation k cannot hold a capture of k + 1 (no one served it), and storing one would put k + 1 before k.
    OpSlot* s = free_slot();
    if (s == nullptr) {
      why.set("no free operation slot");
      reject(op, why);
      return fd_ >= 0;
    }
    if (!take_capture(h, samples, applied, s, false, &why)) {
      release(s);
      reject(op, why);
      return fd_ >= 0;
    }
    s->operation = op;
    s->crc = h.profile_crc;
    s->replayed = true;
    s->attempts = 1;
    s->served_ns = proto::monotonic_ns();
    replay_ = s;
    replay_deadline_ms_ = proto::monotonic_ms() + kReplayWaitMs;
    try_replay();
    return fd_ >= 0;
  }
  // Rejected without touching anything: an operation in flight stays in flight (its own capture may follow),
  // one waiting to be served again stays waiting.
  const OpSlot* expected = in_flight_ != nullptr ? in_flight_ : retry_;
  char m[200];
  if (expected != nullptr)
    std::snprintf(m, sizeof m, "operation %lld is not one this daemon served or expects (operation %lld is %s)",
                  static_cast<long long>(op), static_cast<long long>(expected->operation),
                  expected == in_flight_ ? "in flight" : "to be served again");
  else
    std::snprintf(m, sizeof m, "operation %lld is not one this daemon served or expects (next is %lld)",
                  static_cast<long long>(op), static_cast<long long>(shared_.next_operation.load()));
  why.set(m);
  reject(op, why);
  return fd_ >= 0;
}

void DriverExecutor::try_replay() {
  OpSlot* s = replay_;
  if (s == nullptr) return;
  collect();
  const std::uint32_t crc = s->crc;
  const PlanSlot* next = peek_next();
  if (next == nullptr && proto::monotonic_ms() < replay_deadline_ms_) return;  // the worker is still planning
  const PlanSlot* from = nullptr;
  PlayedKind kind = PlayedKind::unknown;
  if (next != nullptr && next->crc == crc) {
    from = next, kind = PlayedKind::planned;
  } else if (best_ != nullptr && best_->crc == crc) {
    from = best_, kind = PlayedKind::late;
  } else if (safe_ != nullptr && safe_->crc == crc) {
    from = safe_, kind = PlayedKind::safe;
  } else {
    from = best_ != nullptr ? best_ : next;
  }
  if (from != nullptr) copy_plan(*from, s);
  s->crc = crc;
  s->kind = kind;
  s->planned.operation = s->operation;
  if (kind == PlayedKind::planned) take_next();
  if (kind == PlayedKind::unknown)
    report(PlantEvent::Kind::error, s->operation,
           "replayed capture of operation %lld matches no profile this daemon can reconstruct: recorded, not told",
           static_cast<long long>(s->operation));
  else
    report(PlantEvent::Kind::info, s->operation, "replayed capture of operation %lld accepted (%s)",
           static_cast<long long>(s->operation), to_string(kind));
  shared_.next_operation.store(s->operation + 1);
  replay_ = nullptr;
  accepted(s);
}

void DriverExecutor::send_acks() {
  Ack a;
  while (shared_.acks.pop(&a)) {
    // Acks come in operation order, as the records are persisted.
    std::size_t drop = 0;
    while (drop < unacked_count_ && unacked_[drop] <= a.operation) ++drop;
    std::move(unacked_.begin() + static_cast<std::ptrdiff_t>(drop),
              unacked_.begin() + static_cast<std::ptrdiff_t>(unacked_count_), unacked_.begin());
    unacked_count_ -= drop;
    if (fd_ >= 0 && hello_done_) send(writer_.ack({a.operation, proto::AckStatus::durable, ""}));
  }
}

bool DriverExecutor::handle(const proto::Frame& f) {
  last_frame_ms_ = proto::monotonic_ms();
  const auto type = static_cast<proto::Type>(f.type);
  if (!hello_done_ && type != proto::Type::hello) {
    send(writer_.fault({proto::FaultCode::unexpected, 0, "the first frame must be a hello"}));
    disconnect("first frame was not a hello");
    return false;
  }
  switch (type) {
    case proto::Type::hello:
      if (hello_done_) {
        report(PlantEvent::Kind::error, in_flight_ != nullptr ? in_flight_->operation : 0,
               "protocol error: a second hello on the same driver connection (closed)");
        send(writer_.fault({proto::FaultCode::unexpected, 0, "a second hello"}));
        disconnect("second hello");
        return false;
      }
      return on_hello(f);
    case proto::Type::profile_request:
      if (shared_.stop.load()) return send(writer_.fault({proto::FaultCode::shutting_down, 0, "r2rd is stopping"}));
      request_pending_ = true;
      try_serve();
      return fd_ >= 0;
    case proto::Type::capture:
      return on_capture(f);
    case proto::Type::heartbeat: {
      proto::Heartbeat hb;
      if (!proto::decode(f.payload, &hb)) hb.sequence = ++heartbeat_seq_;
      return send(writer_.heartbeat(hb));
    }
    case proto::Type::fault: {
      proto::Fault fa;
      if (!proto::decode(f.payload, &fa)) fa.message = "(malformed fault)";
      report(PlantEvent::Kind::driver_fault, fa.operation, "driver fault %u (operation %lld): %s",
             static_cast<unsigned>(fa.code), static_cast<long long>(fa.operation),
             PeerText(fa.message.substr(0, 160)).c_str());
      if (in_flight_ != nullptr && fa.operation == in_flight_->operation) {
        keep_for_retry(in_flight_);
        in_flight_ = nullptr;
        shared_.in_flight.store(0);
      }
      return true;
    }
    default: {
      char m[96];
      std::snprintf(m, sizeof m, "unexpected frame type %u (%s) from a driver", f.type,
                    proto::to_string(static_cast<proto::Type>(f.type)));
      report(PlantEvent::Kind::error, 0, "%s", m);
      send(writer_.fault({proto::FaultCode::unexpected, 0, m}));
      disconnect(m);
      return false;
    }
  }
}

void DriverExecutor::read_driver() {
  // Several reads per wake-up, but bounded, so that acks and timeouts are not starved by a chatty driver.
  for (int round = 0; round < 8 && fd_ >= 0 && replay_ == nullptr; ++round) {
    const auto r = reader_.read_from(fd_);
    if (r == proto::FrameReader::Read::closed) {
      // Frames already buffered are still handled (a capture sent just before closing counts).
      proto::Frame f;
      proto::FrameError err;
      while (fd_ >= 0 && replay_ == nullptr && reader_.next(&f, &err)) handle(f);
      disconnect("closed by the driver");
      return;
    }
    if (r == proto::FrameReader::Read::error) {
      disconnect(std::strerror(errno));
      return;
    }
    proto::Frame f;
    proto::FrameError err = proto::FrameError::none;
    while (fd_ >= 0 && replay_ == nullptr && reader_.next(&f, &err))
      if (!handle(f)) return;
    if (err != proto::FrameError::none) {
      char m[96];
      std::snprintf(m, sizeof m, "corrupt frame from the driver: %s", proto::to_string(err));
      report(PlantEvent::Kind::error, in_flight_ != nullptr ? in_flight_->operation : 0, "%s", m);
      send(writer_.fault({proto::FaultCode::malformed, 0, m}));
      disconnect(m);
      return;
    }
    if (r == proto::FrameReader::Read::would_block) return;
  }
}

void DriverExecutor::check_timeouts(std::int64_t now) {
  if (in_flight_ != nullptr && now > capture_deadline_ms_) {
    const std::int64_t op = in_flight_->operation;
    report(PlantEvent::Kind::error, op, "timeout: no capture of operation %lld within %.3f s",
           static_cast<long long>(op), settings_.capture_timeout);
    send(writer_.fault({proto::FaultCode::timeout, op, "capture timeout"}));
    disconnect("capture timeout");  // the driver's state is unknown: it reconnects and replays what it has
  }
  const auto idle_ms = static_cast<std::int64_t>(settings_.idle_timeout * 1000.0);
  if (fd_ >= 0 && !hello_done_ && now - last_frame_ms_ > std::min(kHelloTimeoutMs, idle_ms)) {
    char m[96];
    std::snprintf(m, sizeof m, "no hello within %.1f s of connecting",
                  static_cast<double>(std::min(kHelloTimeoutMs, idle_ms)) / 1000.0);
    send(writer_.fault({proto::FaultCode::timeout, 0, m}));
    disconnect(m);
  }
  if (fd_ >= 0 && now - last_frame_ms_ > idle_ms) disconnect("silent for longer than driver.idle_timeout");
}

bool DriverExecutor::stopping_done(std::int64_t now) const {
  if (in_flight_ != nullptr && now <= capture_deadline_ms_) return false;
  if (replay_ != nullptr) return false;
  return unacked_count_ == 0 || now > stop_deadline_ms_;
}

void DriverExecutor::run() {
  begin_audit();
  for (;;) {
    beat();
    collect();
    send_acks();
    if (in_flight_ == nullptr) apply_reconfig();
    const std::int64_t now = proto::monotonic_ms();
    if (replay_ != nullptr) try_replay();
    try_welcome();
    try_serve();
    check_timeouts(now);
    if (shared_.stop.load(std::memory_order_acquire)) {
      if (stop_deadline_ms_ == 0) stop_deadline_ms_ = now + kStopAckWaitMs;
      if (stopping_done(now)) break;
    }

    pollfd p[3];
    nfds_t n = 0;
    p[n++] = {shared_.wake_executor.fd(), POLLIN, 0};
    p[n++] = {listen_fd_, POLLIN, 0};
    const bool reading = fd_ >= 0 && replay_ == nullptr;  // a pending replay pauses reading (backpressure)
    if (reading) p[n++] = {fd_, POLLIN, 0};
    std::int64_t timeout = 250;
    if (in_flight_ != nullptr) timeout = std::min<std::int64_t>(timeout, std::max<std::int64_t>(0, capture_deadline_ms_ - now + 1));
    if (replay_ != nullptr) timeout = std::min<std::int64_t>(timeout, 10);
    std::int64_t until = proto::monotonic_ns() + timeout * 1'000'000;
    // A profile request held back for the strategy's next plan is served at the end of the budget at the latest.
    if (request_pending_ && awaiting_next(proto::monotonic_ns())) until = std::min(until, deadline_ns());
    if (poll_until(p, n, until) <= 0) continue;
    if (p[0].revents & POLLIN) shared_.wake_executor.drain();
    if (p[1].revents & POLLIN) accept_driver();
    if (reading && (p[2].revents & (POLLIN | POLLHUP | POLLERR))) read_driver();
  }
  if (fd_ >= 0) {
    send_acks();
    ::close(fd_);
    fd_ = -1;
  }
  shared_.driver_connected.store(false);
  shared_.executor_done.store(true);
  shared_.wake_supervisor.signal();
  shared_.wake_worker.signal();
}

}  // namespace r2r::daemon
