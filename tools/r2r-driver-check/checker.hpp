// r2r-driver-check: stands in for r2rd on a driver socket and drives a relay driver through the cases of the
// driver protocol (docs/driver-protocol.md), in one scripted sequence over several connections. The first rule
// the driver breaks ends the run and is reported (what was expected, what came).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace r2r::driver_check {

struct Options {
  std::vector<std::string> command;  // the driver; "{socket}" in an argument is replaced by the socket path
  std::uint32_t samples = 800;       // the window the checker serves
  double f_s = 100e3;
  double capture_timeout = 2.0;      // s, told in the welcome
  double heartbeat_interval = 0.3;   // s, told in the welcome
  double frame_timeout = 10.0;       // s the checker waits for the driver's next frame where one is due
  double max_impact_speed = 10.0;    // m/s
  double R_hat_factor = 2.0;         // a capture's R̂ within this of the hello's power-up R̂
  double flux_tolerance = 0.05;      // a flux capture's λ̂ within this share (rms, of the reference's peak) of x3_ref
  bool verbose = false;
};

struct Outcome {
  bool passed = false;
  std::vector<std::string> passed_cases;  // with " (skipped: why)" for those that do not apply to the driver
  int skipped = 0;
  std::string failed_case;  // "" when passed
  std::string problem;      // what the driver did wrong
};

Outcome check_driver(const Options& o);

}  // namespace r2r::driver_check
