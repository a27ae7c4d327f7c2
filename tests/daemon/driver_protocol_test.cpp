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
