// The relay driver protocol (docs/driver-protocol.md): what r2rd and a relay driver process say to each other
// over a Unix stream socket. Length-prefixed frames with a type and a CRC-32; integers and IEEE doubles
// little-endian. This file is the codec only: no I/O, no threads; encoding and decoding do not allocate once
// the writer is sized, so the daemon's plant thread can use them.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>
#include <vector>

namespace r2r::daemon::proto {

inline constexpr std::uint32_t kVersion = 1;
inline constexpr std::uint32_t kMagic = 0x44523252u;   // the bytes 'R' '2' 'R' 'D' on the wire
inline constexpr std::size_t kHeaderBytes = 12;        // magic u32, type u16, reserved u16, payload length u32
inline constexpr std::size_t kTrailerBytes = 4;        // CRC-32 of header and payload
inline constexpr std::uint32_t kMaxPayload = 4u << 20; // 4 MiB: a window of up to ~500 000 samples
inline constexpr std::size_t kMaxText = 1024;          // names, reasons, fault messages (longer ones are cut)

enum class Type : std::uint16_t {
  hello = 1,            // driver → daemon, first frame of a connection
  welcome = 2,          // daemon → driver, the answer to a hello it accepts
  profile_request = 3,  // driver → daemon: "I am about to switch; what do I play?"
  profile = 4,          // daemon → driver: the voltage samples of one operation
  pull_in = 5,          // daemon → driver: apply the rated-voltage pulse after that operation's window
  capture = 6,          // driver → daemon: the sampled current of one operation
  ack = 7,              // daemon → driver: what became of a capture (durable, duplicate, rejected)
  fault = 8,            // either way: something went wrong (the daemon closes after its own faults)
  heartbeat = 9,        // either way; the daemon answers each one with its own
  flux_profile = 10,    // daemon → driver (flux actuation): feedforward, flux reference and R̂ of one operation
};
const char* to_string(Type t);  // "hello", ...; "unknown" for others
bool known_type(std::uint16_t t);

// Capture flags (bit set = true).
inline constexpr std::uint32_t kImpactMeasured = 1u << 0;  // v_c, v_c_first are measurements
inline constexpr std::uint32_t kClosedKnown = 1u << 1;     // the driver senses whether the armature closed
inline constexpr std::uint32_t kClosed = 1u << 2;          // held closed at t_f
inline constexpr std::uint32_t kPullInApplied = 1u << 3;   // the pull-in pulse ran after the window
inline constexpr std::uint32_t kFailureKnown = 1u << 4;    // the driver knows whether pull-in closed it
inline constexpr std::uint32_t kFailure = 1u << 5;         // still not closed after the pull-in phase
inline constexpr std::uint32_t kAppliedVoltage = 1u << 6;  // u[n] follows i[n]: the voltage the driver's loop
                                                           // commanded (flux actuation); `clipped` counts rails

// Hello flags.
inline constexpr std::uint32_t kHasImpactSensor = 1u << 0;
inline constexpr std::uint32_t kSensesClosed = 1u << 1;
inline constexpr std::uint32_t kTracksFlux = 1u << 2;      // runs a flux loop: can play flux_profile frames
inline constexpr std::uint32_t kReadsLimits = 1u << 3;     // reads the welcome's limits (WelcomeLimits)
inline constexpr std::uint32_t kReportsChain = 1u << 4;    // the hello's name is followed by its chain (HelloChain)

// Welcome flags.
inline constexpr std::uint32_t kFluxActuation = 1u << 0;   // this r2rd sends flux_profile frames (actuation: flux)
inline constexpr std::uint32_t kPullInFollows = 1u << 1;   // a pull_in follows every profile (daemon.driver.pull_in)
inline constexpr std::uint32_t kWelcomeLimits = 1u << 2;   // the limits follow the name (only to kReadsLimits)

enum class AckStatus : std::uint32_t {
  durable = 0,    // the operation's record is on disk: forget the capture
  duplicate = 1,  // that operation was already durable: forget the capture
  rejected = 2,   // the capture is unusable (reason given); forget it, the operation will be served again
};
const char* to_string(AckStatus s);

enum class FaultCode : std::uint32_t {
  version = 1,        // unsupported protocol version (the connection is closed)
  malformed = 2,      // a frame or payload that does not parse (closed)
  busy = 3,           // another driver is attached (closed)
  not_ready = 4,      // nothing can be served yet
  shutting_down = 5,  // the daemon is stopping: no new profiles
  timeout = 6,        // the capture did not come in time (closed)
  unexpected = 7,     // a frame that makes no sense now (e.g. a capture before hello; closed)
  refused = 8,        // the peer is not the configured driver user or group (closed)
  capability = 9,     // the driver lacks what this r2rd needs (a flux loop under actuation: flux, an impact
                      // sensor for r2r_dm; closed)
  implausible = 10,   // a value of the hello that is not physics (a power-up R̂ ≤ 0, infinite, far off; closed)
  driver = 100,       // driver → daemon: a hardware or driver-side problem
};
const char* to_string(FaultCode c);

// What a driver knows of its own measurement chain (docs/driver-protocol.md, "The driver's chain"), in this
// order after the hello's name with kReportsChain; each NaN when not known. The names are the model.chain keys.
inline constexpr std::size_t kChainFields = 9;
struct HelloChain {
  static const std::array<const char*, kChainFields>& names();  // "current_sensor.gain", ..., "driver.lag"
  static const std::array<const char*, kChainFields>& units();  // "", "A", "Hz", "", "", "samples", "", "V", "s"
  std::array<double, kChainFields> v{};
  HelloChain() { v.fill(std::numeric_limits<double>::quiet_NaN()); }
};

struct Hello {
  std::uint32_t version = kVersion;
  std::uint32_t flags = 0;
  double power_up_R_hat = 0;  // Ω, the coil resistance measured at power-up; NaN if the driver cannot
  std::string_view name;      // e.g. "r2r-fake-driver 0.1.0"
  HelloChain chain = {};      // with kReportsChain
};

// What a welcome with kWelcomeLimits carries after its name: what the driver needs for clipping, anti-windup
// and the pull-in, and the bound r2rd checks impact speeds against.
struct WelcomeLimits {
  double u_min = 0;             // V, the supply rails profiles are clipped to (config `supply`): a flux loop's
  double u_max = 0;             //    command must stay within them
  double pull_in_voltage = 0;   // V, of the pull_in that follows every profile (with kPullInFollows)
  double pull_in_duration = 0;  // s
  double max_impact_speed = 0;  // m/s, daemon.driver.max_impact_speed
};

struct Welcome {
  std::uint32_t version = kVersion;
  std::uint32_t max_unacked = 1;       // captures the driver may hold unacknowledged (at least 1)
  double f_s = 0;                      // Hz, sample rate of profiles and captures
  std::uint32_t samples = 0;           // samples per window
  std::int64_t last_durable = 0;       // the last operation whose record is durable
  double capture_timeout = 0;          // s from the profile to the end of its capture frame
  double heartbeat_interval = 0;       // s: send a heartbeat when idle this long
  std::string_view name;               // "r2rd 0.1.0"
  std::uint32_t flags = 0;             // kFluxActuation, kPullInFollows, kWelcomeLimits (on the wire after
                                       // `samples`, where the first r2rd had 0)
  WelcomeLimits limits = {};           // on the wire after the name, with kWelcomeLimits only
};

struct ProfileHeader {
  std::int64_t operation = 0;
  double f_s = 0;
  std::uint32_t samples = 0;
  std::uint32_t profile_crc = 0;  // CRC-32 of the sample bytes as sent; the capture echoes it
};

// flux_profile: the header; u_ff[n] and x3_ref[n] follow (decode_flux_profile gives both).
struct FluxProfileHeader {
  std::int64_t operation = 0;
  double f_s = 0;
  std::uint32_t samples = 0;
  std::uint32_t profile_crc = 0;  // CRC-32 of the u_ff bytes as sent (profile_crc(u_ff)); the capture echoes it
  double R_hat = 0;               // Ω: the coil resistance to integrate λ̂ with (θ̂7 of the profile)
};

struct PullIn {
  std::int64_t operation = 0;
  double voltage = 0;   // V
  double duration = 0;  // s
};

struct CaptureHeader {
  std::int64_t operation = 0;
  std::uint32_t profile_crc = 0;  // of the profile that was played
  std::uint32_t flags = 0;
  double f_s = 0;                 // Hz, the rate the current was sampled at
  double R_hat = 0;               // Ω, measured after the hold; NaN if not
  double v_c = 0;                 // m/s, largest impact speed when measured; NaN otherwise or no impact
  double v_c_first = 0;           // m/s
  std::uint32_t samples = 0;
  std::uint32_t clipped = 0;      // with kAppliedVoltage: samples whose commanded voltage hit a rail (else 0)
};

struct Ack {
  std::int64_t operation = 0;
  AckStatus status = AckStatus::durable;
  std::string_view reason;
};

struct Fault {
  FaultCode code = FaultCode::malformed;
  std::int64_t operation = 0;  // 0: not about one operation
  std::string_view message;
};

struct Heartbeat {
  std::uint64_t sequence = 0;
};

// CRC-32 of samples as encoded on the wire (8 little-endian bytes each).
std::uint32_t profile_crc(std::span<const double> samples);

// Encodes frames into one buffer sized at construction; each call returns the frame, valid until the next.
// Move-only (it owns the buffer).
class FrameWriter {
 public:
  explicit FrameWriter(std::size_t max_samples);
  FrameWriter(FrameWriter&&) = default;
  FrameWriter& operator=(FrameWriter&&) = default;
  FrameWriter(const FrameWriter&) = delete;
  FrameWriter& operator=(const FrameWriter&) = delete;

  std::span<const std::uint8_t> hello(const Hello& m);
  std::span<const std::uint8_t> welcome(const Welcome& m);
  std::span<const std::uint8_t> profile_request();
  std::span<const std::uint8_t> profile(const ProfileHeader& h, std::span<const double> u);
  std::span<const std::uint8_t> flux_profile(const FluxProfileHeader& h, std::span<const double> u_ff,
                                             std::span<const double> x3_ref);
  std::span<const std::uint8_t> pull_in(const PullIn& m);
  // With kAppliedVoltage in h.flags, `u` (of i's length) follows the current.
  std::span<const std::uint8_t> capture(const CaptureHeader& h, std::span<const double> i,
                                        std::span<const double> u = {});
  std::span<const std::uint8_t> ack(const Ack& m);
  std::span<const std::uint8_t> fault(const Fault& m);
  std::span<const std::uint8_t> heartbeat(const Heartbeat& m);
  // A frame of any type with raw payload bytes (tests build broken frames with it).
  std::span<const std::uint8_t> raw(std::uint16_t type, std::span<const std::uint8_t> payload);

 private:
  void begin(Type t);
  void u16(std::uint16_t v);
  void u32(std::uint32_t v);
  void u64(std::uint64_t v);
  void i64(std::int64_t v) { u64(static_cast<std::uint64_t>(v)); }
  void f64(double v);
  void text(std::string_view s);  // u16 length + bytes, cut at kMaxText
  std::span<const std::uint8_t> finish();

  std::vector<std::uint8_t> buf_;
  std::size_t n_ = 0;
  bool overflow_ = false;
};

// One decoded frame: its type and payload bytes (a view into the reader's buffer).
struct Frame {
  std::uint16_t type = 0;
  std::span<const std::uint8_t> payload;
};

// Reads a payload field by field; any read past the end clears ok() and returns zeros.
class PayloadReader {
 public:
  explicit PayloadReader(std::span<const std::uint8_t> p) : p_(p) {}
  std::uint16_t u16();
  std::uint32_t u32();
  std::uint64_t u64();
  std::int64_t i64() { return static_cast<std::int64_t>(u64()); }
  double f64();
  std::string_view text();
  // n doubles into out[0..n) (out must hold n).
  void doubles(double* out, std::size_t n);
  bool ok() const { return ok_; }
  bool at_end() const { return pos_ == p_.size(); }
  std::size_t remaining() const { return p_.size() - pos_; }

 private:
  bool need(std::size_t n);
  std::span<const std::uint8_t> p_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

// Decoders: false when the payload is too short, too long or inconsistent. Text fields are views into the
// payload.
bool decode(std::span<const std::uint8_t> p, Hello* out);
bool decode(std::span<const std::uint8_t> p, Welcome* out);
bool decode(std::span<const std::uint8_t> p, PullIn* out);
bool decode(std::span<const std::uint8_t> p, Ack* out);
bool decode(std::span<const std::uint8_t> p, Fault* out);
bool decode(std::span<const std::uint8_t> p, Heartbeat* out);
// Header only; the samples follow it (use decode_samples). False if the declared count does not match the
// payload's length.
bool decode(std::span<const std::uint8_t> p, ProfileHeader* out, std::span<const std::uint8_t>* samples);
// A capture with kAppliedVoltage carries u[n] after i[n]: its bytes go to *applied when given (else empty).
bool decode(std::span<const std::uint8_t> p, CaptureHeader* out, std::span<const std::uint8_t>* samples,
            std::span<const std::uint8_t>* applied = nullptr);
bool decode(std::span<const std::uint8_t> p, FluxProfileHeader* out, std::span<const std::uint8_t>* u_ff,
            std::span<const std::uint8_t>* x3_ref);
// Little-endian doubles of `bytes` into out[0..bytes.size()/8).
void decode_samples(std::span<const std::uint8_t> bytes, double* out);

}  // namespace r2r::daemon::proto
