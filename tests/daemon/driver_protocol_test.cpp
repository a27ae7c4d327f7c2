// The driver protocol's codec (daemon/src/driver_protocol.hpp, docs/driver-protocol.md): every message round
// trips, the frame layout is the documented one, and broken input is detected rather than misread.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "crc32.hpp"
#include "driver_protocol.hpp"
#include "frame_io.hpp"

namespace proto = r2r::daemon::proto;

namespace {

proto::Frame only_frame(proto::FrameReader& r) {
  proto::Frame f;
  proto::FrameError e;
  EXPECT_TRUE(r.next(&f, &e));
  EXPECT_EQ(e, proto::FrameError::none);
  return f;
}

}  // namespace

TEST(DriverProtocol, FrameLayoutIsTheDocumentedOne) {
  proto::FrameWriter w(16);
  const auto f = w.heartbeat({0x0102030405060708ull});
  ASSERT_EQ(f.size(), proto::kHeaderBytes + 8 + proto::kTrailerBytes);
  // magic "R2RD", type 9 (LE u16), reserved 0, payload length 8 (LE u32)
  EXPECT_EQ(std::vector<std::uint8_t>(f.begin(), f.begin() + 12),
            (std::vector<std::uint8_t>{'R', '2', 'R', 'D', 9, 0, 0, 0, 8, 0, 0, 0}));
  EXPECT_EQ(f[12], 0x08);  // little-endian payload
  EXPECT_EQ(f[19], 0x01);
  const std::uint32_t crc = r2r::daemon::crc32_of(f.data(), 20);
  EXPECT_EQ(f[20], crc & 0xff);
  EXPECT_EQ(f[23], crc >> 24);
  // CRC-32 is zlib's (IEEE): the check value of "123456789".
  EXPECT_EQ(r2r::daemon::crc32_of("123456789", 9), 0xCBF43926u);
}

TEST(DriverProtocol, EveryMessageRoundTrips) {
  proto::FrameWriter w(800);
  proto::FrameReader r;
  std::vector<double> u(800);
  for (std::size_t k = 0; k < u.size(); ++k) u[k] = std::sin(0.01 * static_cast<double>(k)) * 24.0;

  ASSERT_TRUE(r.feed(w.hello({proto::kVersion, proto::kSensesClosed, 50.25, "drv"})));
  proto::Hello h;
  ASSERT_TRUE(proto::decode(only_frame(r).payload, &h));
  EXPECT_EQ(h.version, proto::kVersion);
  EXPECT_EQ(h.flags, proto::kSensesClosed);
  EXPECT_EQ(h.power_up_R_hat, 50.25);
  EXPECT_EQ(h.name, "drv");

  ASSERT_TRUE(r.feed(w.welcome({proto::kVersion, 4, 1e5, 800, 41, 1.5, 0.5, "r2rd"})));
  proto::Welcome wl;
  ASSERT_TRUE(proto::decode(only_frame(r).payload, &wl));
  EXPECT_EQ(wl.max_unacked, 4u);
  EXPECT_EQ(wl.samples, 800u);
  EXPECT_EQ(wl.last_durable, 41);
  EXPECT_EQ(wl.capture_timeout, 1.5);

  const std::uint32_t crc = proto::profile_crc(u);
  ASSERT_TRUE(r.feed(w.profile({42, 1e5, 800, crc}, u)));
  proto::ProfileHeader ph;
  std::span<const std::uint8_t> bytes;
  const proto::Frame pf = only_frame(r);
  EXPECT_EQ(pf.type, static_cast<std::uint16_t>(proto::Type::profile));
  ASSERT_TRUE(proto::decode(pf.payload, &ph, &bytes));
  EXPECT_EQ(ph.operation, 42);
  EXPECT_EQ(ph.profile_crc, crc);
  std::vector<double> back(800);
  proto::decode_samples(bytes, back.data());
  EXPECT_EQ(back, u);  // bit for bit
  EXPECT_EQ(r2r::daemon::crc32_of(bytes.data(), bytes.size()), crc);  // the CRC is of the wire bytes

  proto::CaptureHeader ch;
  ch.operation = 42;
  ch.profile_crc = crc;
  ch.flags = proto::kClosedKnown | proto::kClosed;
  ch.f_s = 1e5;
  ch.R_hat = 50.1;
  ch.v_c = std::nan("");
  ch.v_c_first = 0.01;
  ASSERT_TRUE(r.feed(w.capture(ch, u)));
  proto::CaptureHeader cb;
  ASSERT_TRUE(proto::decode(only_frame(r).payload, &cb, &bytes));
  EXPECT_EQ(cb.operation, 42);
  EXPECT_EQ(cb.samples, 800u);
  EXPECT_TRUE(std::isnan(cb.v_c));
  EXPECT_EQ(cb.flags, ch.flags);

  ASSERT_TRUE(r.feed(w.ack({42, proto::AckStatus::rejected, "short"})));
  proto::Ack a;
  ASSERT_TRUE(proto::decode(only_frame(r).payload, &a));
  EXPECT_EQ(a.status, proto::AckStatus::rejected);
  EXPECT_EQ(a.reason, "short");

  ASSERT_TRUE(r.feed(w.fault({proto::FaultCode::version, 0, "no"})));
  proto::Fault fa;
  ASSERT_TRUE(proto::decode(only_frame(r).payload, &fa));
  EXPECT_EQ(fa.code, proto::FaultCode::version);

  ASSERT_TRUE(r.feed(w.pull_in({42, 30.0, 0.01})));
  proto::PullIn pi;
  ASSERT_TRUE(proto::decode(only_frame(r).payload, &pi));
  EXPECT_EQ(pi.voltage, 30.0);
}

TEST(DriverProtocol, FramesArriveInPieces) {
  proto::FrameWriter w(8);
  proto::FrameReader r;
  const auto f = w.heartbeat({7});
  const std::vector<std::uint8_t> bytes(f.begin(), f.end());
  proto::Frame out;
  proto::FrameError e;
  for (std::size_t k = 0; k + 1 < bytes.size(); ++k) {
    ASSERT_TRUE(r.feed({&bytes[k], 1}));
    EXPECT_FALSE(r.next(&out, &e));
    EXPECT_EQ(e, proto::FrameError::none);
  }
  ASSERT_TRUE(r.feed({&bytes.back(), 1}));
  EXPECT_TRUE(r.next(&out, &e));
}

TEST(DriverProtocol, CorruptionIsDetected) {
  proto::FrameWriter w(8);
  proto::Frame out;
  proto::FrameError e;
  {
    proto::FrameReader r;
    auto f = w.heartbeat({7});
    std::vector<std::uint8_t> bad(f.begin(), f.end());
    bad[14] ^= 1;
    r.feed(bad);
    EXPECT_FALSE(r.next(&out, &e));
    EXPECT_EQ(e, proto::FrameError::bad_crc);
  }
  {
    proto::FrameReader r;
    const std::vector<std::uint8_t> junk{'G', 'E', 'T', ' ', '/', ' ', 'H', 'T', 'T', 'P', '/', '1'};
    r.feed(junk);
    EXPECT_FALSE(r.next(&out, &e));
    EXPECT_EQ(e, proto::FrameError::bad_magic);
  }
  {
    proto::FrameReader r(1024);
    auto f = w.heartbeat({7});
    std::vector<std::uint8_t> big(f.begin(), f.end());
    big[10] = 0x7f;  // declares a payload of ~8 MB
    r.feed(big);
    EXPECT_FALSE(r.next(&out, &e));
    EXPECT_EQ(e, proto::FrameError::too_long);
  }
}

TEST(DriverProtocol, InconsistentPayloadsAreRefused) {
  proto::FrameWriter w(16);
  std::vector<double> i(10, 0.1);
  proto::CaptureHeader ch;
  ch.operation = 3;
  const auto f = w.capture(ch, i);
  std::vector<std::uint8_t> payload(f.begin() + proto::kHeaderBytes, f.end() - proto::kTrailerBytes);
  proto::CaptureHeader out;
  std::span<const std::uint8_t> s;
  EXPECT_TRUE(proto::decode(payload, &out, &s));
  payload.pop_back();  // a sample cut short
  EXPECT_FALSE(proto::decode(payload, &out, &s));
  proto::Hello h;
  EXPECT_FALSE(proto::decode(std::span<const std::uint8_t>(payload.data(), 2), &h));
  // A hello of another version: only the version is read (so the daemon can say which one it got).
  const std::vector<std::uint8_t> v9{9, 0, 0, 0, 0xff, 0xff};
  ASSERT_TRUE(proto::decode(v9, &h));
  EXPECT_EQ(h.version, 9u);
}

// Flux actuation: the flux profile carries the feedforward, the reference and R̂; its capture carries the voltage
// the driver's loop applied after the current (flag bit 6) and the count of clipped samples in the formerly
// reserved word; the welcome's formerly reserved word says flux actuation. Layout by bytes where documented.
TEST(DriverProtocol, FluxActuationFramesRoundTrip) {
  proto::FrameWriter w(800);
  proto::FrameReader r;
  std::vector<double> u_ff(800), x3(800), u(800), i(800);
  for (std::size_t k = 0; k < u_ff.size(); ++k) {
    u_ff[k] = 20.0 * std::sin(0.01 * static_cast<double>(k));
    x3[k] = 0.02 * std::cos(0.013 * static_cast<double>(k));
    u[k] = u_ff[k] + 0.5;
    i[k] = 0.1 + 1e-4 * static_cast<double>(k);
  }
  proto::FluxProfileHeader fh;
  fh.operation = 7;
  fh.f_s = 1e5;
  fh.profile_crc = proto::profile_crc(u_ff);
  fh.R_hat = 51.25;
  const auto frame = w.flux_profile(fh, u_ff, x3);
  ASSERT_EQ(frame.size(), proto::kHeaderBytes + 32 + 16 * 800 + proto::kTrailerBytes);
  EXPECT_EQ(frame[4], 10);  // type flux_profile
  ASSERT_TRUE(r.feed(frame));
  const proto::Frame f = only_frame(r);
  EXPECT_EQ(f.type, static_cast<std::uint16_t>(proto::Type::flux_profile));
  EXPECT_TRUE(proto::known_type(f.type));
  proto::FluxProfileHeader back;
  std::span<const std::uint8_t> a, b;
  ASSERT_TRUE(proto::decode(f.payload, &back, &a, &b));
  EXPECT_EQ(back.operation, 7);
  EXPECT_EQ(back.samples, 800u);
  EXPECT_EQ(back.R_hat, 51.25);
  EXPECT_EQ(back.profile_crc, r2r::daemon::crc32_of(a.data(), a.size()));  // the CRC of the u_ff bytes
  std::vector<double> u_back(800), x3_back(800);
  proto::decode_samples(a, u_back.data());
  proto::decode_samples(b, x3_back.data());
  EXPECT_EQ(u_back, u_ff);
  EXPECT_EQ(x3_back, x3);
  // One sample short of the two arrays: refused.
  std::vector<std::uint8_t> cut(f.payload.begin(), f.payload.end() - 8);
  EXPECT_FALSE(proto::decode(cut, &back, &a, &b));

  proto::CaptureHeader ch;
  ch.operation = 7;
  ch.profile_crc = fh.profile_crc;
  ch.flags = proto::kClosedKnown | proto::kAppliedVoltage;
  ch.f_s = 1e5;
  ch.clipped = 3;
  const auto cf = w.capture(ch, i, u);
  ASSERT_EQ(cf.size(), proto::kHeaderBytes + 56 + 16 * 800 + proto::kTrailerBytes);
  ASSERT_TRUE(r.feed(cf));
  const proto::Frame c = only_frame(r);
  proto::CaptureHeader cb;
  std::span<const std::uint8_t> ib, ub;
  ASSERT_TRUE(proto::decode(c.payload, &cb, &ib, &ub));
  EXPECT_EQ(cb.clipped, 3u);
  std::vector<double> i_back(800), v_back(800);
  ASSERT_EQ(ib.size(), 8u * 800);
  ASSERT_EQ(ub.size(), 8u * 800);
  proto::decode_samples(ib, i_back.data());
  proto::decode_samples(ub, v_back.data());
  EXPECT_EQ(i_back, i);
  EXPECT_EQ(v_back, u);
  // The flag without the voltages is a payload of the wrong length.
  std::vector<std::uint8_t> no_u(c.payload.begin(), c.payload.end() - 8 * 800);
  EXPECT_FALSE(proto::decode(no_u, &cb, &ib, &ub));
  // A voltage capture: no voltage bytes, and the word that counts clipped samples reads 0.
  ch.flags = proto::kClosedKnown;
  ASSERT_TRUE(r.feed(w.capture(ch, i)));
  ASSERT_TRUE(proto::decode(only_frame(r).payload, &cb, &ib, &ub));
  EXPECT_TRUE(ub.empty());
  EXPECT_EQ(cb.clipped, 0u);

  proto::Welcome wl{proto::kVersion, 4, 1e5, 800, 41, 1.5, 0.5, "r2rd"};
  wl.flags = proto::kFluxActuation;
  const auto wf = w.welcome(wl);
  EXPECT_EQ(wf[proto::kHeaderBytes + 20], 1);  // u32 version, u32 max_unacked, f64 f_s, u32 samples, then flags
  ASSERT_TRUE(r.feed(wf));
  proto::Welcome wb;
  ASSERT_TRUE(proto::decode(only_frame(r).payload, &wb));
  EXPECT_EQ(wb.flags, proto::kFluxActuation);
  EXPECT_EQ(wb.last_durable, 41);
}

TEST(DriverProtocol, TheWelcomesLimitsFollowTheNameOnlyWithTheirFlag) {
  proto::FrameWriter w(16);
  proto::FrameReader r;
  proto::Welcome wl{proto::kVersion, 4, 1e5, 800, 41, 1.5, 0.5, "r2rd"};
  wl.flags = proto::kPullInFollows;
  wl.limits = {-48.0, 48.0, 30.0, 10e-3, 10.0};  // not sent without kWelcomeLimits
  const std::size_t first_layout = 4 + 4 + 8 + 4 + 4 + 8 + 8 + 8 + 2 + 4;
  EXPECT_EQ(w.welcome(wl).size(), proto::kHeaderBytes + first_layout + proto::kTrailerBytes)
      << "the layout of the first r2rd, byte for byte";
  wl.flags |= proto::kWelcomeLimits;
  const auto f = w.welcome(wl);
  EXPECT_EQ(f.size(), proto::kHeaderBytes + first_layout + 5 * 8 + proto::kTrailerBytes);
  ASSERT_TRUE(r.feed(f));
  const proto::Frame got = only_frame(r);
  proto::Welcome back;
  ASSERT_TRUE(proto::decode(got.payload, &back));
  EXPECT_EQ(back.flags, proto::kPullInFollows | proto::kWelcomeLimits);
  EXPECT_EQ(back.name, "r2rd");
  EXPECT_EQ(back.limits.u_min, -48.0);
  EXPECT_EQ(back.limits.u_max, 48.0);
  EXPECT_EQ(back.limits.pull_in_voltage, 30.0);
  EXPECT_EQ(back.limits.pull_in_duration, 10e-3);
  EXPECT_EQ(back.limits.max_impact_speed, 10.0);
  // The flag without the numbers is a payload of the wrong length.
  std::vector<std::uint8_t> cut(got.payload.begin(), got.payload.end() - 8);
  EXPECT_FALSE(proto::decode(cut, &back));
}
