// What r2rd checks of a driver (docs/driver-protocol.md, "What r2rd checks"): every value a driver sends is
// held against physics (the hello's power-up R̂, impact speeds, applied voltages against the rails it was told,
// clipped counts, operation ids), a strategy's needs are refused at the hello when the driver cannot meet them,
// the welcome tells the rails and the pull-in to a driver that asks (and keeps the first layout for one that
// does not), and a driver's name reaches the log without its terminal escapes. A raw connection plays the
// driver, so each frame is exactly the one under test.
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>

#include <cmath>
#include <limits>

#include "daemon_test_support.hpp"
#include "frame_io.hpp"
#include "r2r/control/timeline.hpp"

using namespace r2r::daemon_test;
namespace proto = r2r::daemon::proto;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// One driver connection; frames built with the protocol's own writer.
class Wire {
 public:
  explicit Wire(const fs::path& socket) : writer(4096) {
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, socket.c_str(), sizeof a.sun_path - 1);
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) ::close(fd_), fd_ = -1;
  }
  ~Wire() {
    if (fd_ >= 0) ::close(fd_);
  }
  Wire(const Wire&) = delete;
  Wire& operator=(const Wire&) = delete;
  bool send(std::span<const std::uint8_t> frame) {
    return fd_ >= 0 && proto::send_frame(fd_, frame, proto::monotonic_ms() + 2000);
  }
  bool hello(std::uint32_t flags, double R0, std::string_view name = "driver-check test") {
    return send(writer.hello({proto::kVersion, flags, R0, name}));
  }
  // The next frame of `type` (others are skipped); false when the daemon closed the connection or nothing came
  // within timeout_s. A fault when another type was awaited is returned in *fault.
  bool expect(proto::Type type, std::vector<std::uint8_t>* payload, proto::Fault* fault = nullptr,
              double timeout_s = 10) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
      proto::Frame f;
      proto::FrameError e;
      while (reader_.next(&f, &e)) {
        if (f.type == static_cast<std::uint16_t>(type)) {
          payload->assign(f.payload.begin(), f.payload.end());
          return true;
        }
        if (f.type == static_cast<std::uint16_t>(proto::Type::fault) && fault != nullptr) {
          fault_text_.assign(f.payload.begin(), f.payload.end());
          proto::decode(fault_text_, fault);
        }
      }
      if (closed_ || std::chrono::steady_clock::now() >= end) return false;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const auto r = reader_.read_from(fd_);
      if (r == proto::FrameReader::Read::closed || r == proto::FrameReader::Read::error) closed_ = true;
    }
  }
  bool closed() const { return closed_; }
  // A welcome, decoded.
  bool welcome(proto::Welcome* w, proto::Fault* fault = nullptr) {
    return expect(proto::Type::welcome, &welcome_, fault) && proto::decode(welcome_, w);
  }
  // Asks for a profile and returns its header (a profile or a flux profile; of a flux profile also u_ff, x3_ref and
  // the R̂ to integrate with, when asked).
  bool profile(proto::ProfileHeader* h, bool flux = false, std::vector<double>* u_ff = nullptr,
               std::vector<double>* x3_ref = nullptr, double* R_hat = nullptr) {
    if (!send(writer.profile_request())) return false;
    std::vector<std::uint8_t> p;
    std::span<const std::uint8_t> a, b;
    if (flux) {
      proto::FluxProfileHeader fh;
      if (!expect(proto::Type::flux_profile, &p) || !proto::decode(p, &fh, &a, &b)) return false;
      *h = {fh.operation, fh.f_s, fh.samples, fh.profile_crc};
      if (u_ff != nullptr) {
        u_ff->resize(fh.samples);
        proto::decode_samples(a, u_ff->data());
      }
      if (x3_ref != nullptr) {
        x3_ref->resize(fh.samples);
        proto::decode_samples(b, x3_ref->data());
      }
      if (R_hat != nullptr) *R_hat = fh.R_hat;
      return true;
    }
    return expect(proto::Type::profile, &p) && proto::decode(p, h, &a);
  }
  // Sends a capture and returns its ack.
  bool capture(const proto::CaptureHeader& h, std::span<const double> i, std::span<const double> u,
               proto::Ack* ack) {
    if (!send(writer.capture(h, i, u))) return false;
    for (;;) {
      if (!expect(proto::Type::ack, &ack_)) return false;
      if (!proto::decode(ack_, ack)) return false;
      if (ack->operation == h.operation) return true;
    }
  }

  proto::FrameWriter writer;

 private:
  int fd_ = -1;
  proto::FrameReader reader_;
  bool closed_ = false;
  std::vector<std::uint8_t> welcome_, ack_, fault_text_;
};

struct SocketDaemon {
  explicit SocketDaemon(const std::string& shipped = "configs/r2rd.yaml",
                        std::vector<std::pair<std::string, std::string>> replace = {})
      : daemon{d, config(shipped, std::move(replace))} {
    daemon.start({"--plant", "socket"});
    ready = daemon.ready();
  }
  std::string config(const std::string& shipped, std::vector<std::pair<std::string, std::string>> replace) {
    replace.insert(replace.begin(), {{"fsync: true ", "fsync: false"}, kPatient});
    return config_from(source(shipped), d / "r2rd.yaml", replace);
  }
  // r2rd serves one driver at a time: after a connection closes, the next is "busy" until r2rd has seen it go.
  bool wait_disconnected() {
    Control c;
    if (!c.connect(daemon.control())) return false;
    return wait_until([&] { return !c.result("status")["plant"]["connected"].get<bool>(); }, 10);
  }
  int plant_errors() {
    Control c;
    if (!c.connect(daemon.control())) return -1;
    return c.result("status")["plant"]["errors"].get<int>();
  }
  TempDir d;
  Daemon daemon;
  bool ready = false;
};

// A capture of `h`'s operation that r2rd accepts: a settled current, closed, R̂ measured, no impact sensor.
struct GoodCapture {
  explicit GoodCapture(const proto::ProfileHeader& p, std::uint32_t samples) : i(samples, 0.3), u(samples, 15.0) {
    h.operation = p.operation;
    h.profile_crc = p.profile_crc;
    h.flags = proto::kClosedKnown | proto::kClosed | proto::kFailureKnown | proto::kPullInApplied;
    h.f_s = p.f_s;
    h.R_hat = 50.0;
    h.v_c = h.v_c_first = std::nan("");
    h.samples = samples;
  }
  proto::CaptureHeader h;
  std::vector<double> i, u;
};

}  // namespace

TEST(DriverChecks, AHelloWhosePowerUpRHatIsNotAResistanceIsRefused) {
  SocketDaemon s;
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  // Before: each of these was taken as θ7 of the first profile (or silently ignored). 4 Ω is a resistance but
  // not this relay's (the configured device has ~50 Ω; daemon.safety.R_hat_factor 2).
  int refused = 0;
  for (const double R0 : {-50.0, 0.0, kInf, 1e300, 4.0}) {
    SCOPED_TRACE(R0);
    Wire w(s.daemon.driver());
    ASSERT_TRUE(w.hello(proto::kSensesClosed, R0));
    proto::Welcome welcome;
    proto::Fault fault;
    EXPECT_FALSE(w.welcome(&welcome, &fault)) << "welcomed";
    EXPECT_TRUE(w.closed());
    EXPECT_EQ(fault.code, proto::FaultCode::implausible);
    EXPECT_NE(std::string(fault.message).find("power-up R_hat"), std::string::npos) << fault.message;
    ++refused;
  }
  // The supervisor counts the plant thread's events as it drains them: wait for it.
  EXPECT_TRUE(wait_until([&] { return s.plant_errors() >= refused; }, 10)) << "each refusal is a plant error";
  // A plausible one is welcomed; afterwards NaN ("not measured") is too.
  for (const double R0 : {51.0, std::nan("")}) {
    SCOPED_TRACE(R0);
    ASSERT_TRUE(s.wait_disconnected());
    Wire w(s.daemon.driver());
    ASSERT_TRUE(w.hello(proto::kSensesClosed, R0));
    proto::Welcome welcome;
    EXPECT_TRUE(w.welcome(&welcome));
  }
}

// The chain a driver reports in its hello (docs/driver-protocol.md, "The driver's chain"): a value that is not
// physics is refused naming the field and the value; a plausible one becomes the model's where the config is
// silent, and status says so.
TEST(DriverChecks, AHellosChainIsRefusedWhenNotPhysicsAndUsedWhereTheConfigIsSilent) {
  SocketDaemon s;
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  proto::Hello h{proto::kVersion, proto::kSensesClosed | proto::kReportsChain, 50.0, "chain test"};
  h.chain.v[2] = -5.0;  // current_sensor.cutoff
  {
    Wire w(s.daemon.driver());
    ASSERT_TRUE(w.send(w.writer.hello(h)));
    proto::Welcome welcome;
    proto::Fault fault;
    EXPECT_FALSE(w.welcome(&welcome, &fault)) << "welcomed";
    EXPECT_EQ(fault.code, proto::FaultCode::implausible);
    EXPECT_NE(std::string(fault.message).find("current_sensor.cutoff = -5 Hz: must be in [0, 1e7] Hz, got -5"),
              std::string::npos)
        << fault.message;
  }
  ASSERT_TRUE(s.wait_disconnected());
  h.chain.v[2] = 50e3;
  h.chain.v[7] = 0.3;  // driver.drop
  Wire w(s.daemon.driver());
  ASSERT_TRUE(w.send(w.writer.hello(h)));
  proto::Welcome welcome;
  ASSERT_TRUE(w.welcome(&welcome));
  Control c;
  ASSERT_TRUE(c.connect(s.daemon.control()));
  nlohmann::json chain;
  EXPECT_TRUE(wait_until(
      [&] {
        chain = c.result("status")["chain"];
        return chain["in_use"] == "current_sensor(cutoff=50000 Hz) driver(drop=0.3 V)";
      },
      10))
      << chain.dump();
  EXPECT_EQ(chain["sources"], "current_sensor.cutoff=driver driver.drop=driver");
}

TEST(DriverChecks, TheWelcomeTellsRailsAndPullInToADriverThatAsksAndKeepsTheOldLayoutOtherwise) {
  SocketDaemon s;
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  const r2r::SupplyLimits supply;  // configs/r2rd.yaml keeps the defaults
  const r2r::PullIn pull_in;
  {
    Wire w(s.daemon.driver());
    ASSERT_TRUE(w.hello(proto::kSensesClosed | proto::kReadsLimits, 50.0));
    proto::Welcome welcome;
    ASSERT_TRUE(w.welcome(&welcome));
    EXPECT_NE(welcome.flags & proto::kPullInFollows, 0u) << "daemon.driver.pull_in: always";
    ASSERT_NE(welcome.flags & proto::kWelcomeLimits, 0u);
    EXPECT_EQ(welcome.limits.u_min, supply.u_min);
    EXPECT_EQ(welcome.limits.u_max, supply.u_max);
    EXPECT_EQ(welcome.limits.pull_in_voltage, pull_in.rated_voltage);
    EXPECT_EQ(welcome.limits.pull_in_duration, pull_in.driver_pulse);
    EXPECT_EQ(welcome.limits.max_impact_speed, 10.0);
  }
  {
    // A driver of the first protocol decodes a welcome that ends after the name: it gets exactly that.
    ASSERT_TRUE(s.wait_disconnected());
    Wire w(s.daemon.driver());
    ASSERT_TRUE(w.hello(proto::kSensesClosed, 50.0));
    proto::Welcome welcome;
    ASSERT_TRUE(w.welcome(&welcome));
    EXPECT_EQ(welcome.flags & proto::kWelcomeLimits, 0u);
    EXPECT_NE(welcome.flags & proto::kPullInFollows, 0u) << "a flag bit: the layout is unchanged";
  }
}

TEST(DriverChecks, ImpactSpeedsAndOperationIdsAreCheckedAgainstPhysics) {
  SocketDaemon s;
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  Wire w(s.daemon.driver());
  ASSERT_TRUE(w.hello(proto::kSensesClosed | proto::kHasImpactSensor, 50.0));
  proto::Welcome welcome;
  ASSERT_TRUE(w.welcome(&welcome));
  const int errors_before = s.plant_errors();
  struct Bad {
    double v_c, v_c_first;
    const char* reason;
  };
  // Before: each was stored, and v_c = −5 became R2R-DM's best for good.
  const Bad bad[] = {{-5.0, -5.0, "v_c = -5 m/s is not physics"},
                     {0.2, kInf, "v_c_first = inf m/s is not physics"},
                     {50.0, 0.1, "0 .. 10 m/s (daemon.driver.max_impact_speed)"},
                     {0.1, 0.3, "below v_c_first"}};
  proto::ProfileHeader p;
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.reason);
    ASSERT_TRUE(w.profile(&p));
    EXPECT_EQ(p.operation, 1) << "a rejected operation is served again";
    GoodCapture g(p, welcome.samples);
    g.h.flags |= proto::kImpactMeasured;
    g.h.v_c = b.v_c;
    g.h.v_c_first = b.v_c_first;
    proto::Ack a;
    ASSERT_TRUE(w.capture(g.h, g.i, {}, &a));
    EXPECT_EQ(a.status, proto::AckStatus::rejected);
    EXPECT_NE(std::string(a.reason).find(b.reason), std::string::npos) << a.reason;
  }
  ASSERT_TRUE(w.profile(&p));
  // Ids 0 and below were acked "duplicate, already durable": no operation has them.
  for (const std::int64_t id : {0LL, -3LL}) {
    GoodCapture g(p, welcome.samples);
    g.h.operation = id;
    proto::Ack a;
    ASSERT_TRUE(w.capture(g.h, g.i, {}, &a));
    EXPECT_EQ(a.status, proto::AckStatus::rejected) << id;
    EXPECT_NE(std::string(a.reason).find("operation ids start at 1"), std::string::npos) << a.reason;
  }
  // The operation in flight stayed in flight: its good capture (no impact: NaN) is stored.
  GoodCapture g(p, welcome.samples);
  g.h.flags |= proto::kImpactMeasured;
  proto::Ack a;
  ASSERT_TRUE(w.capture(g.h, g.i, {}, &a));
  EXPECT_EQ(a.status, proto::AckStatus::durable) << a.reason;
  EXPECT_TRUE(wait_until([&] { return s.plant_errors() >= errors_before + 6; }, 10));
  EXPECT_EQ(s.plant_errors(), errors_before + 6) << "one plant error per rejected capture";
  const auto h = history_on_disk(s.daemon.state());
  ASSERT_EQ(h.size(), 1u);
  EXPECT_EQ(h[0]["k"], 1);
}

TEST(DriverChecks, AFluxDriversAppliedVoltageMustStayWithinTheRailsAndComeFromItsLoop) {
  SocketDaemon s("configs/r2rd.yaml", {{"mapping: stops ", "actuation: flux\nmapping: stops "}});
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  Wire w(s.daemon.driver());
  ASSERT_TRUE(w.hello(proto::kSensesClosed | proto::kTracksFlux | proto::kReadsLimits, 50.0));
  proto::Welcome welcome;
  ASSERT_TRUE(w.welcome(&welcome));
  ASSERT_NE(welcome.flags & proto::kFluxActuation, 0u);
  ASSERT_NE(welcome.flags & proto::kWelcomeLimits, 0u);
  proto::ProfileHeader p;
  ASSERT_TRUE(w.profile(&p, true));
  {
    GoodCapture g(p, welcome.samples);
    g.h.flags |= proto::kAppliedVoltage;
    g.u[17] = 1e6;  // before: stored as what the loop applied
    proto::Ack a;
    ASSERT_TRUE(w.capture(g.h, g.i, g.u, &a));
    EXPECT_EQ(a.status, proto::AckStatus::rejected);
    EXPECT_NE(std::string(a.reason).find("applied voltage 1e+06 V at sample 17 is outside the supply rails"),
              std::string::npos)
        << a.reason;
  }
  ASSERT_TRUE(w.profile(&p, true));
  {
    GoodCapture g(p, welcome.samples);
    g.h.flags |= proto::kAppliedVoltage;
    g.h.clipped = 0xffffffffu;  // before: clamped silently to the window
    proto::Ack a;
    ASSERT_TRUE(w.capture(g.h, g.i, g.u, &a));
    EXPECT_EQ(a.status, proto::AckStatus::rejected);
    EXPECT_NE(std::string(a.reason).find("clipped counts 4294967295 samples"), std::string::npos) << a.reason;
  }
  ASSERT_TRUE(w.profile(&p, true));
  {
    GoodCapture g(p, welcome.samples);
    g.h.flags |= proto::kAppliedVoltage;
    g.u.assign(welcome.samples, welcome.limits.u_max);  // at the rail is within it
    g.h.clipped = welcome.samples;
    proto::Ack a;
    ASSERT_TRUE(w.capture(g.h, g.i, g.u, &a));
    EXPECT_EQ(a.status, proto::AckStatus::durable) << a.reason;
  }
  // A driver that claims the loop and plays the feedforward alone: stored as played, reported.
  std::vector<double> u_ff;
  ASSERT_TRUE(w.profile(&p, true, &u_ff));
  EXPECT_EQ(p.operation, 2);
  GoodCapture g(p, welcome.samples);
  g.h.flags |= proto::kAppliedVoltage;
  g.u = u_ff;
  proto::Ack a;
  ASSERT_TRUE(w.capture(g.h, g.i, g.u, &a));
  EXPECT_EQ(a.status, proto::AckStatus::durable) << a.reason;
  Control c;
  ASSERT_TRUE(c.connect(s.daemon.control()));
  json st;
  const auto reported = [&] {
    st = c.result("status");
    return st["plant"]["last_error"].is_object() &&
           st["plant"]["last_error"]["message"].get<std::string>().find("its loop did not act") != std::string::npos;
  };
  EXPECT_TRUE(wait_until(reported, 10)) << st["plant"].dump();

  // The voltage against the loop it claims: the flux linkage rebuilt from the applied voltage and the current
  // (trapezoid, with the R̂ sent) must follow x3_ref within 5 % of its peak. A driver whose current makes it
  // follow (built here from x3_ref): not reported. One whose voltage is a millivolt off the feedforward (so not
  // the feedforward exactly) on a coil that carries no current: far off (∫R̂ ŷ2); reported, stored as played.
  std::vector<double> x3;
  double R_sent = 0;
  const int errors = s.plant_errors();
  for (const bool tracks : {true, false}) {
    ASSERT_TRUE(w.profile(&p, true, &u_ff, &x3, &R_sent));
    GoodCapture t(p, welcome.samples);
    t.h.flags |= proto::kAppliedVoltage;
    t.u = u_ff;
    for (double& v : t.u) v += 1e-3;
    const double h = 1.0 / p.f_s;
    t.i.assign(welcome.samples, 0.0);
    if (tracks)
      for (std::size_t k = 0; k + 1 < t.i.size(); ++k)
        t.i[k + 1] = 2.0 * (t.u[k] - (x3[k + 1] - x3[k]) / h) / R_sent - t.i[k];
    ASSERT_TRUE(w.capture(t.h, t.i, t.u, &a));
    EXPECT_EQ(a.status, proto::AckStatus::durable) << a.reason;
  }
  const auto not_followed = [&] {
    st = c.result("status");
    return st["plant"]["last_error"].is_object() &&
           st["plant"]["last_error"]["message"].get<std::string>().find("does not follow the flux loop") !=
               std::string::npos;
  };
  ASSERT_TRUE(wait_until(not_followed, 10)) << st["plant"].dump();
  EXPECT_EQ(st["plant"]["errors"].get<int>(), errors + 1) << "the tracking driver is not reported";
  EXPECT_NE(st["plant"]["last_error"]["message"].get<std::string>().find("% of the reference's peak off x3_ref"),
            std::string::npos)
      << st["plant"]["last_error"].dump();
}

TEST(DriverChecks, R2rDmOnADriverWithoutAnImpactSensorIsRefusedAtTheHello) {
  // Before: accepted, then every update failed with a plugin error and θ̂ stayed nominal for ever.
  SocketDaemon s("configs/r2rd-dm.yaml");
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  {
    Wire w(s.daemon.driver());
    ASSERT_TRUE(w.hello(proto::kSensesClosed, 50.0));
    proto::Welcome welcome;
    proto::Fault fault;
    EXPECT_FALSE(w.welcome(&welcome, &fault));
    EXPECT_EQ(fault.code, proto::FaultCode::capability);
    EXPECT_NE(std::string(fault.message)
                  .find(s.daemon.config + ": strategy.id: r2r_dm needs a measured impact speed, and driver "
                                          "'driver-check test' has no impact sensor"),
              std::string::npos)
        << fault.message;
  }
  Wire w(s.daemon.driver());
  ASSERT_TRUE(w.hello(proto::kSensesClosed | proto::kHasImpactSensor, 50.0));
  proto::Welcome welcome;
  EXPECT_TRUE(w.welcome(&welcome));
}

TEST(DriverChecks, ADriversNameAndFaultReachTheLogWithoutTerminalEscapes) {
  SocketDaemon s;
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  Wire w(s.daemon.driver());
  ASSERT_TRUE(w.hello(proto::kSensesClosed, 50.0, "evil\x1b]0;owned\x07\x1b[2J\r\xc2\x9b" "31m"));
  proto::Welcome welcome;
  ASSERT_TRUE(w.welcome(&welcome));
  ASSERT_TRUE(w.send(w.writer.fault({proto::FaultCode::driver, 0, "coil \x1b[31mopen"})));
  ASSERT_TRUE(wait_until(
      [&] { return read_text(s.d / "r2rd.err").find("coil \\x1b[31mopen") != std::string::npos; }, 10))
      << read_text(s.d / "r2rd.err");
  const std::string log = read_text(s.d / "r2rd.err");
  EXPECT_NE(log.find("driver 'evil\\x1b]0;owned\\x07\\x1b[2J\\x0d\\xc2\\x9b31m' attached"), std::string::npos) << log;
  EXPECT_EQ(log.find('\x1b'), std::string::npos) << "a raw escape reached the log";
  EXPECT_EQ(log.find("\xc2\x9b"), std::string::npos) << "a raw C1 control reached the log";
}
