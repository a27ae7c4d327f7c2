#include "driver_protocol.hpp"

#include <algorithm>
#include <bit>
#include <cstring>

#include "crc32.hpp"

namespace r2r::daemon::proto {

const char* to_string(Type t) {
  switch (t) {
    case Type::hello: return "hello";
    case Type::welcome: return "welcome";
    case Type::profile_request: return "profile_request";
    case Type::profile: return "profile";
    case Type::pull_in: return "pull_in";
    case Type::capture: return "capture";
    case Type::ack: return "ack";
    case Type::fault: return "fault";
    case Type::heartbeat: return "heartbeat";
    case Type::flux_profile: return "flux_profile";
  }
  return "unknown";
}

bool known_type(std::uint16_t t) { return t >= 1 && t <= 10; }

const char* to_string(AckStatus s) {
  switch (s) {
    case AckStatus::durable: return "durable";
    case AckStatus::duplicate: return "duplicate";
    case AckStatus::rejected: return "rejected";
  }
  return "unknown";
}

const char* to_string(FaultCode c) {
  switch (c) {
    case FaultCode::version: return "version";
    case FaultCode::malformed: return "malformed";
    case FaultCode::busy: return "busy";
    case FaultCode::not_ready: return "not_ready";
    case FaultCode::shutting_down: return "shutting_down";
    case FaultCode::timeout: return "timeout";
    case FaultCode::unexpected: return "unexpected";
    case FaultCode::refused: return "refused";
    case FaultCode::capability: return "capability";
    case FaultCode::implausible: return "implausible";
    case FaultCode::driver: return "driver";
  }
  return "unknown";
}

namespace {

// Little-endian byte order whatever the host's: the wire format is fixed.
inline void put_le(std::uint8_t* p, std::uint64_t v, int bytes) {
  for (int k = 0; k < bytes; ++k) p[k] = static_cast<std::uint8_t>(v >> (8 * k));
}
inline std::uint64_t get_le(const std::uint8_t* p, int bytes) {
  std::uint64_t v = 0;
  for (int k = 0; k < bytes; ++k) v |= static_cast<std::uint64_t>(p[k]) << (8 * k);
  return v;
}

}  // namespace

std::uint32_t profile_crc(std::span<const double> samples) {
  std::uint32_t crc = 0;
  std::uint8_t chunk[8 * 64];
  std::size_t k = 0;
  while (k < samples.size()) {
    const std::size_t n = std::min<std::size_t>(64, samples.size() - k);
    for (std::size_t j = 0; j < n; ++j) put_le(chunk + 8 * j, std::bit_cast<std::uint64_t>(samples[k + j]), 8);
    crc = crc32_update(crc, chunk, 8 * n);
    k += n;
  }
  return crc;
}

// ---- FrameWriter -------------------------------------------------------------------------------------------

FrameWriter::FrameWriter(std::size_t max_samples)
    : buf_(kHeaderBytes + kTrailerBytes + 128 + 16 * max_samples + 2 * kMaxText) {}  // two arrays (flux, u)

void FrameWriter::begin(Type t) {
  n_ = 0;
  overflow_ = false;
  u32(kMagic);
  u16(static_cast<std::uint16_t>(t));
  u16(0);
  u32(0);  // payload length, patched by finish()
}

void FrameWriter::u16(std::uint16_t v) {
  if (n_ + 2 > buf_.size()) return void(overflow_ = true);
  put_le(buf_.data() + n_, v, 2);
  n_ += 2;
}
void FrameWriter::u32(std::uint32_t v) {
  if (n_ + 4 > buf_.size()) return void(overflow_ = true);
  put_le(buf_.data() + n_, v, 4);
  n_ += 4;
}
void FrameWriter::u64(std::uint64_t v) {
  if (n_ + 8 > buf_.size()) return void(overflow_ = true);
  put_le(buf_.data() + n_, v, 8);
  n_ += 8;
}
void FrameWriter::f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }

void FrameWriter::text(std::string_view s) {
  const std::size_t n = std::min(s.size(), kMaxText);
  u16(static_cast<std::uint16_t>(n));
  if (n_ + n > buf_.size()) return void(overflow_ = true);
  std::memcpy(buf_.data() + n_, s.data(), n);
  n_ += n;
}

std::span<const std::uint8_t> FrameWriter::finish() {
  if (overflow_ || n_ + kTrailerBytes > buf_.size()) return {};  // a programming error: the writer is too small
  put_le(buf_.data() + 8, n_ - kHeaderBytes, 4);
  const std::uint32_t crc = crc32_of(buf_.data(), n_);
  put_le(buf_.data() + n_, crc, 4);
  n_ += kTrailerBytes;
  return {buf_.data(), n_};
}

std::span<const std::uint8_t> FrameWriter::hello(const Hello& m) {
  begin(Type::hello);
  u32(m.version);
  u32(m.flags);
  f64(m.power_up_R_hat);
  text(m.name);
  if ((m.flags & kReportsChain) != 0)
    for (double x : m.chain.v) f64(x);
  return finish();
}

const std::array<const char*, kChainFields>& HelloChain::names() {
  static const std::array<const char*, kChainFields> n{
      "current_sensor.gain",  "current_sensor.offset", "current_sensor.cutoff", "current_sensor.order",
      "current_sensor.q",     "current_sensor.delay",  "driver.gain",           "driver.drop", "driver.lag"};
  return n;
}

const std::array<const char*, kChainFields>& HelloChain::units() {
  static const std::array<const char*, kChainFields> u{"", "A", "Hz", "", "", "samples", "", "V", "s"};
  return u;
}

std::span<const std::uint8_t> FrameWriter::welcome(const Welcome& m) {
  begin(Type::welcome);
  u32(m.version);
  u32(m.max_unacked);
  f64(m.f_s);
  u32(m.samples);
  u32(m.flags);
  i64(m.last_durable);
  f64(m.capture_timeout);
  f64(m.heartbeat_interval);
  text(m.name);
  if ((m.flags & kWelcomeLimits) != 0) {
    f64(m.limits.u_min);
    f64(m.limits.u_max);
    f64(m.limits.pull_in_voltage);
    f64(m.limits.pull_in_duration);
    f64(m.limits.max_impact_speed);
  }
  return finish();
}

std::span<const std::uint8_t> FrameWriter::profile_request() {
  begin(Type::profile_request);
  return finish();
}

std::span<const std::uint8_t> FrameWriter::profile(const ProfileHeader& h, std::span<const double> u) {
  begin(Type::profile);
  i64(h.operation);
  f64(h.f_s);
  u32(static_cast<std::uint32_t>(u.size()));
  u32(h.profile_crc);
  for (double x : u) f64(x);
  return finish();
}

std::span<const std::uint8_t> FrameWriter::flux_profile(const FluxProfileHeader& h, std::span<const double> u_ff,
                                                        std::span<const double> x3_ref) {
  begin(Type::flux_profile);
  i64(h.operation);
  f64(h.f_s);
  u32(static_cast<std::uint32_t>(u_ff.size()));
  u32(h.profile_crc);
  f64(h.R_hat);
  if (x3_ref.size() != u_ff.size()) overflow_ = true;  // a programming error: no frame
  for (double x : u_ff) f64(x);
  for (double x : x3_ref) f64(x);
  return finish();
}

std::span<const std::uint8_t> FrameWriter::pull_in(const PullIn& m) {
  begin(Type::pull_in);
  i64(m.operation);
  f64(m.voltage);
  f64(m.duration);
  return finish();
}

std::span<const std::uint8_t> FrameWriter::capture(const CaptureHeader& h, std::span<const double> i,
                                                   std::span<const double> u) {
  begin(Type::capture);
  const bool applied = (h.flags & kAppliedVoltage) != 0;
  if (applied && u.size() != i.size()) overflow_ = true;  // a programming error: no frame
  i64(h.operation);
  u32(h.profile_crc);
  u32(h.flags);
  f64(h.f_s);
  f64(h.R_hat);
  f64(h.v_c);
  f64(h.v_c_first);
  u32(static_cast<std::uint32_t>(i.size()));
  u32(applied ? h.clipped : 0u);
  for (double x : i) f64(x);
  if (applied)
    for (double x : u) f64(x);
  return finish();
}

std::span<const std::uint8_t> FrameWriter::ack(const Ack& m) {
  begin(Type::ack);
  i64(m.operation);
  u32(static_cast<std::uint32_t>(m.status));
  text(m.reason);
  return finish();
}

std::span<const std::uint8_t> FrameWriter::fault(const Fault& m) {
  begin(Type::fault);
  u32(static_cast<std::uint32_t>(m.code));
  i64(m.operation);
  text(m.message);
  return finish();
}

std::span<const std::uint8_t> FrameWriter::heartbeat(const Heartbeat& m) {
  begin(Type::heartbeat);
  u64(m.sequence);
  return finish();
}

std::span<const std::uint8_t> FrameWriter::raw(std::uint16_t type, std::span<const std::uint8_t> payload) {
  begin(Type::hello);
  put_le(buf_.data() + 4, type, 2);
  if (n_ + payload.size() > buf_.size()) return {};
  std::memcpy(buf_.data() + n_, payload.data(), payload.size());
  n_ += payload.size();
  return finish();
}

// ---- PayloadReader -----------------------------------------------------------------------------------------

bool PayloadReader::need(std::size_t n) {
  if (!ok_ || p_.size() - pos_ < n) return ok_ = false;
  return true;
}
std::uint16_t PayloadReader::u16() {
  if (!need(2)) return 0;
  const auto v = static_cast<std::uint16_t>(get_le(p_.data() + pos_, 2));
  pos_ += 2;
  return v;
}
std::uint32_t PayloadReader::u32() {
  if (!need(4)) return 0;
  const auto v = static_cast<std::uint32_t>(get_le(p_.data() + pos_, 4));
  pos_ += 4;
  return v;
}
std::uint64_t PayloadReader::u64() {
  if (!need(8)) return 0;
  const std::uint64_t v = get_le(p_.data() + pos_, 8);
  pos_ += 8;
  return v;
}
double PayloadReader::f64() { return std::bit_cast<double>(u64()); }
std::string_view PayloadReader::text() {
  const std::uint16_t n = u16();
  if (!need(n)) return {};
  const std::string_view s(reinterpret_cast<const char*>(p_.data() + pos_), n);
  pos_ += n;
  return s;
}
void PayloadReader::doubles(double* out, std::size_t n) {
  if (!need(8 * n)) return;
  decode_samples(p_.subspan(pos_, 8 * n), out);
  pos_ += 8 * n;
}

void decode_samples(std::span<const std::uint8_t> bytes, double* out) {
  const std::size_t n = bytes.size() / 8;
  for (std::size_t k = 0; k < n; ++k) out[k] = std::bit_cast<double>(get_le(bytes.data() + 8 * k, 8));
}

// ---- decoders ----------------------------------------------------------------------------------------------

bool decode(std::span<const std::uint8_t> p, Hello* out) {
  PayloadReader r(p);
  out->version = r.u32();
  // A hello of another version may be laid out differently: only its version is read, so that the daemon can
  // say which version it got.
  if (r.ok() && out->version != kVersion) return true;
  out->flags = r.u32();
  out->power_up_R_hat = r.f64();
  out->name = r.text();
  out->chain = HelloChain{};
  if ((out->flags & kReportsChain) != 0)
    for (double& x : out->chain.v) x = r.f64();
  return r.ok() && r.at_end();
}

bool decode(std::span<const std::uint8_t> p, Welcome* out) {
  PayloadReader r(p);
  out->version = r.u32();
  out->max_unacked = r.u32();
  out->f_s = r.f64();
  out->samples = r.u32();
  out->flags = r.u32();
  out->last_durable = r.i64();
  out->capture_timeout = r.f64();
  out->heartbeat_interval = r.f64();
  out->name = r.text();
  out->limits = {};
  if ((out->flags & kWelcomeLimits) != 0) {
    out->limits.u_min = r.f64();
    out->limits.u_max = r.f64();
    out->limits.pull_in_voltage = r.f64();
    out->limits.pull_in_duration = r.f64();
    out->limits.max_impact_speed = r.f64();
  }
  return r.ok() && r.at_end();
}

bool decode(std::span<const std::uint8_t> p, PullIn* out) {
  PayloadReader r(p);
  out->operation = r.i64();
  out->voltage = r.f64();
  out->duration = r.f64();
  return r.ok() && r.at_end();
}

bool decode(std::span<const std::uint8_t> p, Ack* out) {
  PayloadReader r(p);
  out->operation = r.i64();
  const std::uint32_t s = r.u32();
  out->reason = r.text();
  if (s > 2) return false;
  out->status = static_cast<AckStatus>(s);
  return r.ok() && r.at_end();
}

bool decode(std::span<const std::uint8_t> p, Fault* out) {
  PayloadReader r(p);
  out->code = static_cast<FaultCode>(r.u32());
  out->operation = r.i64();
  out->message = r.text();
  return r.ok() && r.at_end();
}

bool decode(std::span<const std::uint8_t> p, Heartbeat* out) {
  PayloadReader r(p);
  out->sequence = r.u64();
  return r.ok() && r.at_end();
}

bool decode(std::span<const std::uint8_t> p, ProfileHeader* out, std::span<const std::uint8_t>* samples) {
  PayloadReader r(p);
  out->operation = r.i64();
  out->f_s = r.f64();
  out->samples = r.u32();
  out->profile_crc = r.u32();
  if (!r.ok() || r.remaining() != 8ull * out->samples) return false;
  *samples = p.subspan(p.size() - r.remaining());
  return true;
}

bool decode(std::span<const std::uint8_t> p, FluxProfileHeader* out, std::span<const std::uint8_t>* u_ff,
            std::span<const std::uint8_t>* x3_ref) {
  PayloadReader r(p);
  out->operation = r.i64();
  out->f_s = r.f64();
  out->samples = r.u32();
  out->profile_crc = r.u32();
  out->R_hat = r.f64();
  if (!r.ok() || r.remaining() != 16ull * out->samples) return false;
  const std::size_t at = p.size() - r.remaining(), n = 8ull * out->samples;
  *u_ff = p.subspan(at, n);
  *x3_ref = p.subspan(at + n, n);
  return true;
}

bool decode(std::span<const std::uint8_t> p, CaptureHeader* out, std::span<const std::uint8_t>* samples,
            std::span<const std::uint8_t>* applied) {
  PayloadReader r(p);
  out->operation = r.i64();
  out->profile_crc = r.u32();
  out->flags = r.u32();
  out->f_s = r.f64();
  out->R_hat = r.f64();
  out->v_c = r.f64();
  out->v_c_first = r.f64();
  out->samples = r.u32();
  out->clipped = r.u32();
  const bool with_u = (out->flags & kAppliedVoltage) != 0;
  if (!r.ok() || r.remaining() != (with_u ? 16ull : 8ull) * out->samples) return false;
  const std::size_t at = p.size() - r.remaining(), n = 8ull * out->samples;
  *samples = p.subspan(at, n);
  if (applied != nullptr) *applied = with_u ? p.subspan(at + n, n) : std::span<const std::uint8_t>();
  if (!with_u) out->clipped = 0;  // reserved in a voltage capture
  return true;
}

}  // namespace r2r::daemon::proto
