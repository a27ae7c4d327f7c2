#include "checker.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cerrno>
#include <cstdarg>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <thread>

#include "driver_protocol.hpp"
#include "frame_io.hpp"

extern char** environ;

namespace r2r::driver_check {

namespace proto = r2r::daemon::proto;
namespace fs = std::filesystem;

namespace {

// The driver broke a rule: the run stops here.
struct Violation : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string format(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string format(const char* f, ...) {
  char b[1024];
  va_list a;
  va_start(a, f);
  std::vsnprintf(b, sizeof b, f, a);
  va_end(a);
  return b;
}

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// One frame the driver sent, copied out of the reader.
struct Got {
  proto::Type type{};
  std::vector<std::uint8_t> payload;
  double at = 0;  // now_s() when it was complete
};

class Connection {
 public:
  Connection(int fd, std::uint32_t samples) : fd_(fd), reader_(16 * samples + 4096), writer_(samples) {}
  ~Connection() { close(); }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  proto::FrameWriter& w() { return writer_; }
  void send(std::span<const std::uint8_t> f) {
    if (fd_ < 0 || proto::send_frame(fd_, f, proto::monotonic_ms() + 2000)) return;
    // A driver that closed its end is found out by the next read (with what it sent before closing).
    if (errno == EPIPE || errno == ECONNRESET) return;
    throw Violation(format("the driver does not read what is sent to it (%s)", std::strerror(errno)));
  }
  // The next frame within timeout_s. False on a timeout; *closed (and false) when the driver closed the
  // connection (*mid_frame: with a partial frame buffered). A corrupt frame is a violation.
  bool next(Got* g, double timeout_s, bool* closed = nullptr, bool* mid_frame = nullptr) {
    const double end = now_s() + timeout_s;
    if (closed) *closed = false;
    for (;;) {
      proto::Frame f;
      proto::FrameError e = proto::FrameError::none;
      if (reader_.next(&f, &e)) {
        g->type = static_cast<proto::Type>(f.type);
        g->payload.assign(f.payload.begin(), f.payload.end());
        g->at = now_s();
        return true;
      }
      if (e != proto::FrameError::none) throw Violation(format("corrupt frame from the driver: %s", proto::to_string(e)));
      if (eof_) {
        if (closed) *closed = true;
        if (mid_frame) *mid_frame = reader_.pending() > 0;
        return false;
      }
      const double left = end - now_s();
      if (left <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left * 1000) + 1) <= 0) continue;
      const auto r = reader_.read_from(fd_);
      if (r == proto::FrameReader::Read::closed || r == proto::FrameReader::Read::error) eof_ = true;
    }
  }

 private:
  int fd_;
  bool eof_ = false;
  proto::FrameReader reader_;
  proto::FrameWriter writer_;
};

class Checker {
 public:
  explicit Checker(const Options& o) : o_(o) {}
  ~Checker() { stop_driver(); }

  Outcome run() {
    Outcome out;
    try {
      setup();
      for (const auto& [name, body] : cases()) {
        case_ = name;
        skipped_.clear();
        (this->*body)();
        out.passed_cases.push_back(skipped_.empty() ? std::string(name) : std::string(name) + " (skipped: " + skipped_ + ")");
        if (!skipped_.empty()) ++out.skipped;
        log("case '%s' %s", name, skipped_.empty() ? "passed" : "skipped");
      }
      out.passed = true;
    } catch (const Violation& v) {
      out.failed_case = case_;
      out.problem = v.what();
    }
    stop_driver();
    return out;
  }

 private:
  using Case = void (Checker::*)();
  std::vector<std::pair<const char*, Case>> cases() {
    return {{"hello", &Checker::case_hello},
            {"profile and capture", &Checker::case_capture},
            {"ack lost: replay after a reconnect", &Checker::case_ack_lost},
            {"corrupt frame: close and reconnect", &Checker::case_corrupt},
            {"duplicate ack: forget the capture", &Checker::case_duplicate},
            {"rejected ack: the operation served again", &Checker::case_rejected},
            {"heartbeats while idle", &Checker::case_heartbeat},
            {"welcome with limits", &Checker::case_limits},
            {"flux profile", &Checker::case_flux}};
  }

  void log(const char* f, ...) __attribute__((format(printf, 2, 3))) {
    if (!o_.verbose) return;
    va_list a;
    va_start(a, f);
    std::fprintf(stderr, "r2r-driver-check: ");
    std::vfprintf(stderr, f, a);
    std::fprintf(stderr, "\n");
    va_end(a);
  }

  // ---- the driver process and the socket

  void setup() {
    char t[] = "/tmp/r2r-driver-check-XXXXXX";
    if (::mkdtemp(t) == nullptr) throw std::runtime_error("mkdtemp failed");
    dir_ = t;
    socket_ = (dir_ / "driver.sock").string();
    listen_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, socket_.c_str(), sizeof a.sun_path - 1);
    if (::bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_, 4) != 0)
      throw std::runtime_error("cannot listen on " + socket_ + ": " + std::strerror(errno));
    std::vector<std::string> args = o_.command;
    for (std::string& s : args)
      for (std::size_t at; (at = s.find("{socket}")) != std::string::npos;) s.replace(at, 8, socket_);
    std::vector<char*> argv;
    for (std::string& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    if (::posix_spawnp(&pid_, argv[0], nullptr, nullptr, argv.data(), environ) != 0)
      throw std::runtime_error("cannot start the driver " + args[0]);
  }

  void stop_driver() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      for (int k = 0; k < 100; ++k) {
        if (::waitpid(pid_, nullptr, WNOHANG) == pid_) {
          pid_ = -1;
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      if (pid_ > 0) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, nullptr, 0);
        pid_ = -1;
      }
    }
    conn_.reset();
    if (listen_ >= 0) ::close(listen_);
    listen_ = -1;
    if (!dir_.empty()) {
      std::error_code ec;
      fs::remove_all(dir_, ec);
      dir_.clear();
    }
  }

  void accept_connection() {
    conn_.reset();
    pollfd p{listen_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(o_.frame_timeout * 1000)) <= 0)
      throw Violation(format("the driver did not (re)connect within %.0f s", o_.frame_timeout));
    const int fd = ::accept4(listen_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (fd < 0) throw Violation("accept failed");
    conn_ = std::make_unique<Connection>(fd, o_.samples);
  }

  // The next frame that is not a heartbeat (heartbeats are echoed; a driver fault is noted).
  Got expect_frame(const char* what, double timeout_s) {
    for (;;) {
      Got g;
      bool closed = false, mid = false;
      if (!conn_->next(&g, timeout_s, &closed, &mid)) {
        if (closed)
          throw Violation(format("the driver closed the connection%s where %s was due", mid ? " in the middle of a frame" : "",
                                 what));
        throw Violation(format("no %s from the driver within %.1f s", what, timeout_s));
      }
      if (g.type == proto::Type::heartbeat) {
        proto::Heartbeat hb;
        if (!proto::decode(g.payload, &hb)) throw Violation("malformed heartbeat");
        conn_->send(conn_->w().heartbeat(hb));
        last_heartbeat_ = g.at;
        continue;
      }
      if (g.type == proto::Type::fault) {
        proto::Fault fa;
        if (!proto::decode(g.payload, &fa)) throw Violation("malformed fault from the driver");
        log("driver fault for operation %lld: %.*s", static_cast<long long>(fa.operation),
            static_cast<int>(fa.message.size()), fa.message.data());
        faulted_ = fa.operation;
        continue;
      }
      return g;
    }
  }

  void expect_type(const Got& g, proto::Type t, const char* when) {
    if (g.type != t)
      throw Violation(format("%s: expected a %s, the driver sent a %s (type %u)", when, proto::to_string(t),
                             proto::to_string(g.type), static_cast<unsigned>(g.type)));
  }

  // ---- protocol steps

  void hello() {
    const Got g = expect_frame("hello", std::min(5.0, o_.frame_timeout));
    expect_type(g, proto::Type::hello, "the first frame of a connection");
    proto::Hello h;
    if (!proto::decode(g.payload, &h)) throw Violation("malformed hello");
    if (h.version != proto::kVersion)
      throw Violation(format("hello of protocol version %u: r2rd speaks version %u", h.version, proto::kVersion));
    if (h.name.empty()) throw Violation("the hello carries no driver name");
    const double R0 = h.power_up_R_hat;
    if (!std::isnan(R0) && !(std::isfinite(R0) && R0 > 0))
      throw Violation(format("the hello's power-up R_hat %g is not a resistance (NaN when not measured)", R0));
    flags_ = h.flags;
    R0_ = R0;
    name_.assign(h.name);
  }

  void welcome(bool limits, bool flux) {
    proto::Welcome w;
    w.max_unacked = 1;
    w.f_s = o_.f_s;
    w.samples = o_.samples;
    w.last_durable = last_durable_;
    w.capture_timeout = o_.capture_timeout;
    w.heartbeat_interval = o_.heartbeat_interval;
    w.name = "r2r-driver-check";
    w.flags = proto::kPullInFollows | (flux ? proto::kFluxActuation : 0u);
    if (limits) {
      w.flags |= proto::kWelcomeLimits;
      w.limits = {kUmin, kUmax, 30.0, 10e-3, o_.max_impact_speed};
    }
    conn_->send(conn_->w().welcome(w));
  }

  void connect_and_welcome(bool flux = false) {
    accept_connection();
    hello();
    welcome((flags_ & proto::kReadsLimits) != 0, flux);
  }

  // The profile of operation `op` (the same bytes every time it is served).
  std::vector<double> profile_of(std::int64_t op) const {
    std::vector<double> u(o_.samples);
    for (std::uint32_t k = 0; k < o_.samples; ++k)
      u[k] = k < o_.samples / 2 ? 20.0 + 0.001 * static_cast<double>(op) : 12.0;
    return u;
  }

  void expect_request(const char* when) {
    const Got g = expect_frame("profile_request", o_.frame_timeout);
    if (g.type == proto::Type::capture) {
      proto::CaptureHeader h;
      std::span<const std::uint8_t> i, u;
      proto::decode(g.payload, &h, &i, &u);
      throw Violation(format("%s: a capture of operation %lld where a profile_request was due (already acknowledged, "
                             "or sent twice)",
                             when, static_cast<long long>(h.operation)));
    }
    expect_type(g, proto::Type::profile_request, when);
  }

  // Serves `op` (a voltage profile, or a flux profile) and the pull-in; returns the CRC.
  std::uint32_t serve(std::int64_t op, bool flux = false) {
    const std::vector<double> u = profile_of(op);
    const std::uint32_t crc = proto::profile_crc(u);
    if (flux) {
      conn_->send(conn_->w().flux_profile({op, o_.f_s, o_.samples, crc, flux_R_hat()}, u, flux_reference()));
    } else {
      conn_->send(conn_->w().profile({op, o_.f_s, o_.samples, crc}, u));
    }
    served_at_ = now_s();
    conn_->send(conn_->w().pull_in({op, 30.0, 10e-3}));
    return crc;
  }

  // The capture of `op` (served with `crc`), checked field by field against physics and the served profile.
  Got expect_capture(std::int64_t op, std::uint32_t crc, bool flux, const char* when, bool timed = true) {
    const Got g = expect_frame("capture", timed ? o_.capture_timeout + 1.0 : o_.frame_timeout);
    if (g.type == proto::Type::profile_request && faulted_ == op)
      throw Violation(format("%s: the driver gave up operation %lld (driver fault) and asked again", when,
                             static_cast<long long>(op)));
    expect_type(g, proto::Type::capture, when);
    proto::CaptureHeader h;
    std::span<const std::uint8_t> ib, ub;
    if (!proto::decode(g.payload, &h, &ib, &ub)) throw Violation("malformed capture (its n does not match its length)");
    if (h.operation != op)
      throw Violation(format("%s: a capture of operation %lld, but operation %lld was served", when,
                             static_cast<long long>(h.operation), static_cast<long long>(op)));
    if (h.profile_crc != crc)
      throw Violation(format("the capture of operation %lld echoes profile_crc %08x, the profile's is %08x",
                             static_cast<long long>(op), h.profile_crc, crc));
    if (h.samples != o_.samples)
      throw Violation(format("the capture of operation %lld has %u samples, the window %u",
                             static_cast<long long>(op), h.samples, o_.samples));
    if (!(std::fabs(h.f_s - o_.f_s) <= 1e-9 * o_.f_s))
      throw Violation(format("the capture says f_s = %.9g Hz, the window's is %.9g Hz", h.f_s, o_.f_s));
    std::vector<double> i(h.samples), u(ub.size() / 8);
    proto::decode_samples(ib, i.data());
    proto::decode_samples(ub, u.data());
    for (std::size_t k = 0; k < i.size(); ++k)
      if (!std::isfinite(i[k])) throw Violation(format("non-finite current %g at sample %zu", i[k], k));
    if (!std::isnan(h.R_hat)) {
      if (!(std::isfinite(h.R_hat) && h.R_hat > 0))
        throw Violation(format("the capture's R_hat %g is not a resistance", h.R_hat));
      if (std::isfinite(R0_) && !(h.R_hat >= R0_ / o_.R_hat_factor && h.R_hat <= R0_ * o_.R_hat_factor))
        throw Violation(format("the capture's R_hat %.6g ohm is not within a factor %g of the power-up %.6g ohm",
                               h.R_hat, o_.R_hat_factor, R0_));
    }
    if ((h.flags & proto::kImpactMeasured) != 0) {
      if ((flags_ & proto::kHasImpactSensor) == 0)
        throw Violation("the capture says impact_measured, the hello has no impact sensor");
      for (const double v : {h.v_c, h.v_c_first})
        if (!std::isnan(v) && !(v >= 0 && v <= o_.max_impact_speed))
          throw Violation(format("impact speed %g m/s is not physics (NaN or 0 .. %g)", v, o_.max_impact_speed));
      if (!std::isnan(h.v_c_first) && !(h.v_c >= h.v_c_first))
        throw Violation(format("v_c %g (the largest impact) is below v_c_first %g", h.v_c, h.v_c_first));
    }
    const bool applied = (h.flags & proto::kAppliedVoltage) != 0;
    if (flux && !applied) throw Violation("the capture of a flux profile lacks the applied voltage (flag bit 6)");
    if (!flux && applied) throw Violation("the capture of a voltage profile carries an applied voltage");
    if (applied) {
      if (h.clipped > h.samples) throw Violation(format("clipped = %u of %u samples", h.clipped, h.samples));
      for (std::size_t k = 0; k < u.size(); ++k)
        if (!std::isfinite(u[k]) || u[k] < kUmin || u[k] > kUmax)
          throw Violation(format("applied voltage %g V at sample %zu is outside the rails %g .. %g V", u[k], k, kUmin,
                                 kUmax));
    }
    if (timed && g.at - served_at_ > o_.capture_timeout)
      throw Violation(format("the capture of operation %lld came %.2f s after its profile: capture_timeout is %.2f s",
                             static_cast<long long>(op), g.at - served_at_, o_.capture_timeout));
    return g;
  }

  void ack(std::int64_t op, proto::AckStatus s, std::string_view reason = "") {
    conn_->send(conn_->w().ack({op, s, reason}));
    if (s != proto::AckStatus::rejected && op > last_durable_) last_durable_ = op;
  }

  // After a capture is acked, the driver must not send it again on this connection: the next frame is a request.
  std::uint32_t play(std::int64_t op, bool flux = false) {
    expect_request("asking for a profile");
    const std::uint32_t crc = serve(op, flux);
    expect_capture(op, crc, flux, "after a profile");
    return crc;
  }

  // ---- the cases

  void case_hello() { connect_and_welcome(); }

  void case_capture() {
    play(1);
    ack(1, proto::AckStatus::durable);
  }

  void case_ack_lost() {
    const std::uint32_t crc = play(2);
    conn_->close();  // no ack: r2rd died before persisting
    connect_and_welcome();
    expect_capture(2, crc, false, "after a reconnect the driver must first replay the unacknowledged capture",
                   false);
    ack(2, proto::AckStatus::durable);
  }

  void case_corrupt() {
    expect_request("asking for a profile");
    const std::vector<double> u = profile_of(3);
    const auto f = conn_->w().profile({3, o_.f_s, o_.samples, proto::profile_crc(u)}, u);
    std::vector<std::uint8_t> bad(f.begin(), f.end());
    bad[bad.size() / 2] ^= 0x5a;
    conn_->send(bad);
    // The driver must close (framing cannot be recovered) and come back; a capture of 3 would be wrong.
    Got g;
    bool closed = false;
    while (conn_->next(&g, o_.frame_timeout, &closed)) {
      if (g.type == proto::Type::capture)
        throw Violation("the driver played a profile whose frame failed its CRC");
      if (g.type == proto::Type::heartbeat) continue;
    }
    if (!closed) throw Violation(format("the driver kept the connection %.0f s after a corrupt frame", o_.frame_timeout));
    connect_and_welcome();
  }

  void case_duplicate() {
    play(3);
    ack(3, proto::AckStatus::duplicate, "already durable");
    conn_->close();
    connect_and_welcome();
    expect_request("after a duplicate ack the capture is forgotten (not replayed)");
    served_pending_ = true;
  }

  void case_rejected() {
    // The request of the previous case is answered here.
    if (!served_pending_) expect_request("asking for a profile");
    served_pending_ = false;
    std::uint32_t crc = serve(4);
    expect_capture(4, crc, false, "after a profile");
    ack(4, proto::AckStatus::rejected, "rejected by r2r-driver-check");
    expect_request("after a rejected ack the driver forgets the capture and asks again");
    crc = serve(4);
    expect_capture(4, crc, false, "operation 4 served again");
    ack(4, proto::AckStatus::durable);
  }

  void case_heartbeat() {
    // max_unacked is 1: with the ack withheld the driver has nothing to do but keep the connection alive.
    play(5);
    const double hold = 5 * o_.heartbeat_interval, from = now_s();
    last_heartbeat_ = 0;
    Got g;
    while (now_s() - from < hold) {
      if (!conn_->next(&g, hold - (now_s() - from))) break;
      if (g.type == proto::Type::heartbeat) {
        proto::Heartbeat hb;
        if (!proto::decode(g.payload, &hb)) throw Violation("malformed heartbeat");
        conn_->send(conn_->w().heartbeat(hb));
        last_heartbeat_ = g.at;
        continue;
      }
      throw Violation(format("with max_unacked captures waiting the driver sent a %s", proto::to_string(g.type)));
    }
    if (last_heartbeat_ == 0)
      throw Violation(format("idle for %.1f s without a heartbeat (heartbeat_interval %.1f s)", hold,
                             o_.heartbeat_interval));
    ack(5, proto::AckStatus::durable);
  }

  void case_limits() {
    if ((flags_ & proto::kReadsLimits) == 0) {
      skipped_ = "the hello lacks reads_limits: the welcome had the first layout";
      return;
    }
    play(6);
    ack(6, proto::AckStatus::durable);
  }

  // The flux profile's reference (Wb at t_k) and the R̂ it says to integrate λ̂ with (Ω).
  std::vector<double> flux_reference() const {
    std::vector<double> x3(o_.samples);
    for (std::uint32_t k = 0; k < o_.samples; ++k) x3[k] = 0.02 * static_cast<double>(k) / o_.samples;
    return x3;
  }
  double flux_R_hat() const { return std::isnan(R0_) ? 50.0 : R0_; }

  // How far the flux the capture shows strays from the reference: λ̂ from the capture's applied voltage and current
  // with the protocol's integrator (docs/driver-protocol.md, "The flux estimate's integrator") and the profile's
  // R̂, as the driver's loop closes on it; the rms of λ̂ − x3_ref over the window's second half (the loop's start
  // transient left out) as a share of the reference's largest value.
  double flux_tracking_error(const Got& g) const {
    proto::CaptureHeader h;
    std::span<const std::uint8_t> ib, ub;
    proto::decode(g.payload, &h, &ib, &ub);
    std::vector<double> i(h.samples), v(h.samples);
    proto::decode_samples(ib, i.data());
    proto::decode_samples(ub, v.data());
    const std::vector<double> x3 = flux_reference();
    const double dt = 1.0 / o_.f_s, R = flux_R_hat();
    double Lambda = 0.0, sum = 0.0, peak = 0.0;
    int n = 0;
    for (std::uint32_t k = 1; k < h.samples; ++k) {
      const double i2 = k >= 2 ? i[k - 2] : i[0];
      const double lambda = Lambda + dt * v[k - 1] - R * dt * (3.0 * i[k - 1] - i2) / 2.0;  // λ̂_k
      Lambda += dt * v[k - 1] - R * dt * (i[k - 1] + i[k]) / 2.0;                          // Λ_k
      peak = std::max(peak, std::fabs(x3[k]));
      if (k >= h.samples / 2) {
        sum += (lambda - x3[k]) * (lambda - x3[k]);
        ++n;
      }
    }
    return n > 0 && peak > 0.0 ? std::sqrt(sum / n) / peak : 0.0;
  }

  void case_flux() {
    if ((flags_ & proto::kTracksFlux) == 0) {
      skipped_ = "the hello lacks tracks_flux";
      return;
    }
    conn_->close();
    connect_and_welcome(true);
    expect_request("asking for a flux profile");
    const std::uint32_t crc = serve(7, true);
    const Got g = expect_capture(7, crc, true, "after a flux profile");
    const double e = flux_tracking_error(g);
    if (o_.verbose) std::printf("  flux: rms(lambda_hat - x3_ref) over the window's second half %.3g of the peak\n", e);
    if (!(e <= o_.flux_tolerance))
      throw Violation(format("the flux loop does not track: the capture's flux (lambda_hat from its u and i, the "
                             "protocol's integrator, R_hat %.6g ohm) is off the reference by %.1f %% rms of its "
                             "peak over the window's second half (allowed %.1f %%)",
                             flux_R_hat(), 100.0 * e, 100.0 * o_.flux_tolerance));
    ack(7, proto::AckStatus::durable);
  }

  static constexpr double kUmin = -48.0, kUmax = 48.0;

  const Options o_;
  fs::path dir_;
  std::string socket_;
  int listen_ = -1;
  pid_t pid_ = -1;
  std::unique_ptr<Connection> conn_;
  const char* case_ = "";
  std::uint32_t flags_ = 0;
  double R0_ = std::nan("");
  std::string name_;
  std::int64_t last_durable_ = 0;
  std::int64_t faulted_ = 0;
  double served_at_ = 0, last_heartbeat_ = 0;
  bool served_pending_ = false;
  std::string skipped_;  // why the running case does not apply to this driver ("" : it ran)
};

}  // namespace

Outcome check_driver(const Options& o) {
  Checker c(o);
  return c.run();
}

}  // namespace r2r::driver_check
