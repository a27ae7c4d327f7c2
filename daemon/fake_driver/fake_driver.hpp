// r2r-fake-driver: a relay driver process built on the simulated relay and on libr2r-driver
// (include/r2r/driver.h). It is the daemon's test partner across a real process boundary and the reference
// for writers of real drivers: the library does the protocol (connect and reconnect, hello, welcome, profiles,
// captures, the spool of unacknowledged captures and their replay, heartbeats, faults); this program keeps the
// physics (r2r's simulated relay) and its fault injection, which breaks exactly one operation each (by the
// daemon's operation id) through the library's test-only hooks (driver/src/test_hooks.h).
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "driver_protocol.hpp"
#include "frame_io.hpp"
#include "r2r/driver.h"
#include "test_hooks.h"
#include "r2r/config/config.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r::fake_driver {

namespace proto = r2r::daemon::proto;

struct Options {
  std::string socket;
  std::int64_t operations = -1;       // stop after this many acknowledged operations (-1: until the daemon goes)
  double period = 0.0;                // s between switchings
  int pipeline = 1;                   // captures held unacknowledged before the next request (≤ max_unacked)
  double reconnect_delay = 0.2;       // s
  double give_up = 10.0;              // s without a connection before exiting (4)
  bool realtime = false;              // take as long as the window (and pull-in pulse) really last
  bool verbose = false;
  // fault injection, each once, at the daemon's operation id
  std::int64_t timeout_at = -1;       // hold the capture past the daemon's capture timeout
  double stall = -1;                  // s the timeout fault holds it (default 2 × capture_timeout)
  std::int64_t disconnect_at = -1;    // close the connection in the middle of the capture frame
  std::int64_t nan_at = -1;           // a NaN sample in the capture
  std::int64_t short_at = -1;         // 10 samples too few
  std::int64_t duplicate_at = -1;     // send the capture twice
  std::int64_t corrupt_at = -1;       // flip a byte of the capture frame (CRC mismatch)
  std::int64_t inf_at = -1;           // a +Inf sample in the capture
  std::int64_t long_at = -1;          // 10 samples too many
  std::int64_t oversized_at = -1;     // a frame header declaring a payload beyond the protocol's maximum
  std::int64_t silent_at = -1;        // take the profile, then send nothing until the daemon closes
  bool no_hello = false;              // first connection: send nothing (no hello) until the daemon closes
  std::int64_t open_from = -1;        // report "not closed in the window" from this operation on
  bool no_closed_flag = false;        // no position sensor: send no closed flag (r2rd reads the current)
  std::int64_t fault_then_next_at = -1;  // send a driver fault for it, then a capture claiming the next id
  std::int64_t wrong_id_at = -1;      // send its capture tagged with the next operation's id
  std::int64_t r_hat_at = -1;         // report R_hat = r_hat in its capture
  double r_hat = 1e12;                // Ω
  std::int64_t preflux_noise_from = -1;  // from this operation on, add white noise to the pre-flux samples
  double preflux_noise = 0.05;        // A: its σ (a driver talking the adequacy alarm out of it)
  double r_hat_scale = 1.0;           // every capture's R̂ times this (a driver whose R̂ is off, e.g. unsettled)
  std::uint32_t protocol_version = proto::kVersion;
  bool voltage_only = false;          // say no flux loop in the hello (a driver that cannot track flux)
  bool report_chain = false;          // say the plant's sensor and driver stages in the hello (a datasheet)
  std::int64_t no_voltage_at = -1;    // flux actuation: send that capture without the applied voltage
};

struct Result {
  int exit_code = 0;
  std::int64_t acknowledged = 0, rejected = 0, duplicates_acked = 0, reconnects = 0, replayed = 0;
  std::int64_t safe_profiles = 0;     // constant-voltage profiles received (the daemon's alarm)
  std::string message;
};

class FakeDriver {
 public:
  FakeDriver(Options options, const Config& config);
  ~FakeDriver();
  FakeDriver(const FakeDriver&) = delete;
  FakeDriver& operator=(const FakeDriver&) = delete;
  Result run();

 private:
  // The capture of the operation being played, as measured (the spool holds its frame; an injected fault
  // changes only what its first send puts on the wire).
  struct Kept {
    proto::CaptureHeader header;
    std::vector<double> i;
    std::vector<double> u;  // flux actuation: what the loop applied (kAppliedVoltage)
  };

  // Plays a profile (voltage) or a flux profile (the loop of plant/flux_loop.hpp, as the simulator runs it) and
  // hands the capture to the library: its status.
  int play(const r2r_driver_profile& p);
  bool once(std::int64_t at, std::int64_t op, const char* name);
  // --no-hello: the first connection says nothing until the daemon closes it (false: no daemon in time).
  bool no_hello();
  // The library's test hooks (test_hooks.h).
  void tamper(r2r_driver_test_send* s);
  void on_fault(std::uint32_t code, std::int64_t operation, std::string_view message, bool in_hello);
  void on_ack(std::int64_t operation, std::uint32_t status, std::string_view reason);
  void log(const std::string& s) const;

  Options o_;
  Config config_;
  SimulatedRelay relay_;
  proto::FrameWriter writer_;  // the injected frames
  r2r_driver* d_ = nullptr;
  int samples_;
  std::set<std::string> fired_;
  std::vector<double> u_, x3_ref_;
  Capture capture_;
  Kept current_;
  std::vector<std::uint8_t> tampered_;
  Result result_;
  std::uint32_t refusal_ = 0;  // the fault code of the daemon's last refusal of the hello (0: none)
};

}  // namespace r2r::fake_driver
