// Writes the seed corpus of the driver_protocol fuzz target: one valid frame of each type (and one stream of
// a whole operation), each prefixed with the harness's mode byte. Run from scripts or by hand:
//   build/fuzz/fuzz_seed_driver_protocol fuzz/corpus/driver_protocol
// The output is deterministic; the committed seeds are what this writes.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>
#include <vector>

#include "driver_protocol.hpp"

namespace proto = r2r::daemon::proto;

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes with_mode(std::uint8_t mode, std::initializer_list<std::span<const std::uint8_t>> frames) {
  Bytes out{mode};
  for (const auto& f : frames) out.insert(out.end(), f.begin(), f.end());
  return out;
}

Bytes copy(std::span<const std::uint8_t> f) { return Bytes(f.begin(), f.end()); }

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  const std::filesystem::path dir(argv[1]);
  std::filesystem::create_directories(dir);
  proto::FrameWriter w(64);
  std::vector<double> u(16), i(16);
  for (std::size_t k = 0; k < u.size(); ++k) {
    u[k] = 24.0 * static_cast<double>(k) / 15.0;
    i[k] = 0.01 * static_cast<double>(k);
  }
  const std::uint32_t crc = proto::profile_crc(u);

  const Bytes hello = copy(w.hello({proto::kVersion, proto::kHasImpactSensor | proto::kSensesClosed, 68.5,
                                    "r2r-fake-driver 0.1.0"}));
  const Bytes welcome = copy(w.welcome({proto::kVersion, 4, 100e3, 16, 41, 1.0, 1.0, "r2rd 0.1.0"}));
  proto::Welcome with_limits{proto::kVersion, 4, 100e3, 16, 41, 1.0, 1.0, "r2rd 0.1.0"};
  with_limits.flags = proto::kPullInFollows | proto::kWelcomeLimits;
  with_limits.limits = {-30.0, 30.0, 30.0, 10e-3, 10.0};
  const Bytes welcome_limits = copy(w.welcome(with_limits));
  const Bytes request = copy(w.profile_request());
  const Bytes profile = copy(w.profile({42, 100e3, 16, crc}, u));
  const Bytes pull_in = copy(w.pull_in({42, 30.0, 10e-3}));
  const Bytes capture = copy(w.capture(
      {42, crc, proto::kImpactMeasured | proto::kClosedKnown | proto::kClosed, 100e3, 68.4, 0.05, 0.04, 16}, i));
  // Flux actuation: the flux profile (feedforward, reference, R̂) and the capture with the applied voltage.
  std::vector<double> x3(16), applied(16);
  for (std::size_t k = 0; k < x3.size(); ++k) {
    x3[k] = 1e-3 * static_cast<double>(k);
    applied[k] = u[k] + 0.5;
  }
  const Bytes flux_profile = copy(w.flux_profile({42, 100e3, 16, crc, 68.4}, u, x3));
  proto::CaptureHeader flux_capture_header{
      42, crc, proto::kClosedKnown | proto::kClosed | proto::kAppliedVoltage, 100e3, 68.4, 0.05, 0.04, 16};
  flux_capture_header.clipped = 2;
  const Bytes flux_capture = copy(w.capture(flux_capture_header, i, applied));
  const Bytes ack = copy(w.ack({42, proto::AckStatus::rejected, "non-finite sample"}));
  const Bytes fault = copy(w.fault({proto::FaultCode::driver, 42, "coil open"}));
  const Bytes heartbeat = copy(w.heartbeat({7}));

  struct Seed {
    const char* name;
    Bytes bytes;
  };
  // Mode 1: CRCs repaired after mutation (reaches the decoders); 0: raw; 3 and 0x1f: repaired and fed in
  // pieces of 1 and 8 bytes.
  const std::vector<Seed> seeds = {
      {"hello", with_mode(1, {hello})},
      {"welcome", with_mode(1, {welcome})},
      {"welcome_limits", with_mode(1, {welcome_limits})},
      {"profile_request", with_mode(1, {request})},
      {"profile", with_mode(1, {profile})},
      {"pull_in", with_mode(1, {pull_in})},
      {"capture", with_mode(1, {capture})},
      {"ack", with_mode(1, {ack})},
      {"fault", with_mode(1, {fault})},
      {"heartbeat", with_mode(1, {heartbeat})},
      {"flux_profile", with_mode(1, {flux_profile})},
      {"flux_capture", with_mode(1, {flux_capture})},
      {"operation_raw", with_mode(0, {hello, welcome, request, profile, pull_in, capture, ack})},
      {"operation_bytewise", with_mode(3, {hello, request, capture, heartbeat})},
      {"operation_pieces", with_mode(0x1f, {welcome, profile, pull_in, ack, fault})},
  };
  for (const auto& s : seeds) {
    std::ofstream out(dir / s.name, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(s.bytes.data()), static_cast<std::streamsize>(s.bytes.size()));
    if (!out) {
      std::fprintf(stderr, "cannot write %s\n", (dir / s.name).c_str());
      return 1;
    }
  }
  std::printf("wrote %zu seeds to %s\n", seeds.size(), dir.c_str());
  return 0;
}
