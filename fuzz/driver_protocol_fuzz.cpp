// Fuzz target `driver_protocol`: the frame reader and every message decoder of the driver protocol.
//
// Input: one mode byte, then wire bytes. Mode bit 0 set: before reading, the harness rewrites the CRC of each
// frame whose header it can walk, so that mutations reach the decoders instead of stopping at the checksum;
// bit 1 set: the bytes are fed in small pieces (reassembly across reads). The reader must then yield frames
// until it needs more bytes or reports a framing error; every frame of a known type is decoded, and what
// decodes must survive a round trip through the writer (decode(encode(m)) == m, field by field).
#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
#include <vector>

#include "crc32.hpp"
#include "driver_protocol.hpp"
#include "frame_io.hpp"
#include "fuzz_check.hpp"

namespace proto = r2r::daemon::proto;

namespace {

constexpr std::size_t kMaxSamples = proto::kMaxPayload / 8;

std::uint32_t le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}

void fix_crcs(std::vector<std::uint8_t>* b) {
  std::size_t at = 0;
  while (b->size() - at >= proto::kHeaderBytes) {
    std::uint8_t* h = b->data() + at;
    const std::uint32_t length = le32(h + 8);
    if (le32(h) != proto::kMagic || length > proto::kMaxPayload) return;
    const std::size_t total = proto::kHeaderBytes + length + proto::kTrailerBytes;
    if (b->size() - at < total) return;
    const std::uint32_t crc = r2r::daemon::crc32_of(h, proto::kHeaderBytes + length);
    for (int k = 0; k < 4; ++k) h[proto::kHeaderBytes + length + k] = static_cast<std::uint8_t>(crc >> (8 * k));
    at += total;
  }
}

bool same(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

// The payload of a frame the writer produced.
std::span<const std::uint8_t> payload_of(std::span<const std::uint8_t> frame) {
  R2R_FUZZ_CHECK(frame.size() >= proto::kHeaderBytes + proto::kTrailerBytes, "the writer produced a frame");
  return frame.subspan(proto::kHeaderBytes, frame.size() - proto::kHeaderBytes - proto::kTrailerBytes);
}

// Texts longer than the protocol's limit are cut by the writer: the round trip holds up to that.
bool text_fits(std::string_view s) { return s.size() <= proto::kMaxText; }

struct Buffers {
  proto::FrameReader reader{proto::kMaxPayload};
  proto::FrameWriter writer{kMaxSamples};
  std::vector<double> samples = std::vector<double>(kMaxSamples);
  std::vector<double> again = std::vector<double>(kMaxSamples);
};

void decode_frame(Buffers& b, const proto::Frame& f) {
  using proto::Type;
  if (!proto::known_type(f.type)) return;
  switch (static_cast<Type>(f.type)) {
    case Type::hello: {
      proto::Hello m, r;
      if (!proto::decode(f.payload, &m) || m.version != proto::kVersion || !text_fits(m.name)) return;
      R2R_FUZZ_CHECK(proto::decode(payload_of(b.writer.hello(m)), &r), "hello round trip decodes");
      R2R_FUZZ_CHECK(r.flags == m.flags && same(r.power_up_R_hat, m.power_up_R_hat) && r.name == m.name,
                     "hello round trip");
      return;
    }
    case Type::welcome: {
      proto::Welcome m, r;
      if (!proto::decode(f.payload, &m) || !text_fits(m.name)) return;
      R2R_FUZZ_CHECK(proto::decode(payload_of(b.writer.welcome(m)), &r), "welcome round trip decodes");
      R2R_FUZZ_CHECK(r.version == m.version && r.max_unacked == m.max_unacked && same(r.f_s, m.f_s) &&
                         r.samples == m.samples && r.flags == m.flags && r.last_durable == m.last_durable &&
                         same(r.capture_timeout, m.capture_timeout) &&
                         same(r.heartbeat_interval, m.heartbeat_interval) && r.name == m.name &&
                         same(r.limits.u_min, m.limits.u_min) && same(r.limits.u_max, m.limits.u_max) &&
                         same(r.limits.pull_in_voltage, m.limits.pull_in_voltage) &&
                         same(r.limits.pull_in_duration, m.limits.pull_in_duration) &&
                         same(r.limits.max_impact_speed, m.limits.max_impact_speed),
                     "welcome round trip");
      return;
    }
    case Type::profile_request:
      return;  // no payload to decode
    case Type::profile: {
      proto::ProfileHeader h, r;
      std::span<const std::uint8_t> bytes, rbytes;
      if (!proto::decode(f.payload, &h, &bytes)) return;
      R2R_FUZZ_CHECK(bytes.size() == 8ull * h.samples && h.samples <= kMaxSamples, "profile sample count");
      proto::decode_samples(bytes, b.samples.data());
      const std::span<const double> u(b.samples.data(), h.samples);
      R2R_FUZZ_CHECK(proto::decode(payload_of(b.writer.profile(h, u)), &r, &rbytes), "profile round trip decodes");
      R2R_FUZZ_CHECK(r.operation == h.operation && same(r.f_s, h.f_s) && r.samples == h.samples &&
                         r.profile_crc == h.profile_crc && std::memcmp(rbytes.data(), bytes.data(), bytes.size()) == 0,
                     "profile round trip");
      return;
    }
    case Type::pull_in: {
      proto::PullIn m, r;
      if (!proto::decode(f.payload, &m)) return;
      R2R_FUZZ_CHECK(proto::decode(payload_of(b.writer.pull_in(m)), &r), "pull_in round trip decodes");
      R2R_FUZZ_CHECK(r.operation == m.operation && same(r.voltage, m.voltage) && same(r.duration, m.duration),
                     "pull_in round trip");
      return;
    }
    case Type::capture: {
      proto::CaptureHeader h, r;
      std::span<const std::uint8_t> bytes, applied, rbytes, rapplied;
      if (!proto::decode(f.payload, &h, &bytes, &applied)) return;
      R2R_FUZZ_CHECK(bytes.size() == 8ull * h.samples && h.samples <= kMaxSamples, "capture sample count");
      const bool with_u = (h.flags & proto::kAppliedVoltage) != 0;
      R2R_FUZZ_CHECK(applied.size() == (with_u ? bytes.size() : 0u), "capture applied-voltage count");
      R2R_FUZZ_CHECK(with_u || h.clipped == 0, "a voltage capture's clipped word reads 0");
      // Current and applied voltage side by side in one buffer (each at most half of it: the payload limit).
      proto::decode_samples(bytes, b.samples.data());
      proto::decode_samples(applied, b.samples.data() + h.samples);
      const std::span<const double> i(b.samples.data(), h.samples);
      const std::span<const double> u(b.samples.data() + h.samples, with_u ? h.samples : 0u);
      R2R_FUZZ_CHECK(proto::decode(payload_of(b.writer.capture(h, i, u)), &r, &rbytes, &rapplied),
                     "capture round trip decodes");
      proto::decode_samples(rbytes, b.again.data());
      proto::decode_samples(rapplied, b.again.data() + h.samples);
      R2R_FUZZ_CHECK(r.operation == h.operation && r.profile_crc == h.profile_crc && r.flags == h.flags &&
                         same(r.f_s, h.f_s) && same(r.R_hat, h.R_hat) && same(r.v_c, h.v_c) &&
                         same(r.v_c_first, h.v_c_first) && r.samples == h.samples && r.clipped == h.clipped &&
                         std::memcmp(b.again.data(), b.samples.data(), (with_u ? 16ull : 8ull) * h.samples) == 0,
                     "capture round trip");
      return;
    }
    case Type::flux_profile: {
      proto::FluxProfileHeader h, r;
      std::span<const std::uint8_t> u_ff, x3, ru_ff, rx3;
      if (!proto::decode(f.payload, &h, &u_ff, &x3)) return;
      R2R_FUZZ_CHECK(u_ff.size() == 8ull * h.samples && x3.size() == u_ff.size() && 2ull * h.samples <= kMaxSamples,
                     "flux_profile sample count");
      proto::decode_samples(u_ff, b.samples.data());
      proto::decode_samples(x3, b.samples.data() + h.samples);
      const std::span<const double> a(b.samples.data(), h.samples), c(b.samples.data() + h.samples, h.samples);
      R2R_FUZZ_CHECK(proto::decode(payload_of(b.writer.flux_profile(h, a, c)), &r, &ru_ff, &rx3),
                     "flux_profile round trip decodes");
      R2R_FUZZ_CHECK(r.operation == h.operation && same(r.f_s, h.f_s) && r.samples == h.samples &&
                         r.profile_crc == h.profile_crc && same(r.R_hat, h.R_hat) &&
                         std::memcmp(ru_ff.data(), u_ff.data(), u_ff.size()) == 0 &&
                         std::memcmp(rx3.data(), x3.data(), x3.size()) == 0,
                     "flux_profile round trip");
      return;
    }
    case Type::ack: {
      proto::Ack m, r;
      if (!proto::decode(f.payload, &m) || !text_fits(m.reason)) return;
      R2R_FUZZ_CHECK(proto::decode(payload_of(b.writer.ack(m)), &r), "ack round trip decodes");
      R2R_FUZZ_CHECK(r.operation == m.operation && r.status == m.status && r.reason == m.reason, "ack round trip");
      (void)proto::to_string(m.status);
      return;
    }
    case Type::fault: {
      proto::Fault m, r;
      if (!proto::decode(f.payload, &m) || !text_fits(m.message)) return;
      R2R_FUZZ_CHECK(proto::decode(payload_of(b.writer.fault(m)), &r), "fault round trip decodes");
      R2R_FUZZ_CHECK(r.code == m.code && r.operation == m.operation && r.message == m.message, "fault round trip");
      (void)proto::to_string(m.code);
      return;
    }
    case Type::heartbeat: {
      proto::Heartbeat m, r;
      if (!proto::decode(f.payload, &m)) return;
      R2R_FUZZ_CHECK(proto::decode(payload_of(b.writer.heartbeat(m)), &r) && r.sequence == m.sequence,
                     "heartbeat round trip");
      return;
    }
  }
}

// Takes every complete frame out of the reader; false once the stream is broken (it cannot be resynced).
bool drain(Buffers& b) {
  proto::Frame f;
  proto::FrameError e = proto::FrameError::none;
  while (b.reader.next(&f, &e)) {
    R2R_FUZZ_CHECK(f.payload.size() <= proto::kMaxPayload, "a frame's payload is within the limit");
    decode_frame(b, f);
  }
  (void)proto::to_string(e);
  return e == proto::FrameError::none;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Buffers* b = new Buffers;  // sized once (megabytes), as in the daemon; never freed
  if (size == 0) return 0;
  const std::uint8_t mode = data[0];
  std::vector<std::uint8_t> wire(data + 1, data + size);
  if (mode & 1) fix_crcs(&wire);
  b->reader.clear();
  const std::size_t piece = (mode & 2) ? 1 + (mode >> 2) : wire.size();
  for (std::size_t at = 0; at < wire.size(); at += piece) {
    const std::size_t n = std::min(piece, wire.size() - at);
    R2R_FUZZ_CHECK(b->reader.feed(std::span<const std::uint8_t>(wire.data() + at, n)),
                   "the reader takes any input smaller than its buffer once drained");
    if (!drain(*b)) return 0;
  }
  R2R_FUZZ_CHECK(b->reader.pending() < proto::kHeaderBytes + proto::kMaxPayload + proto::kTrailerBytes,
                 "what stays buffered is less than one frame");
  return 0;
}
