// r2r-driver-check: a conformance checker for relay drivers. It stands in for r2rd, starts the driver given
// after `--` ("{socket}" in its arguments becomes the checker's socket) and drives it through the protocol's
// cases (docs/driver-protocol.md, "Checking a driver").
#include <cstdio>

#include <CLI/CLI.hpp>

#include "checker.hpp"

int main(int argc, char** argv) {
  using namespace r2r::driver_check;
  CLI::App app{"r2r-driver-check: checks a relay driver against the driver protocol. It listens on a socket of "
               "its own in place of r2rd, starts the driver command given after `--` (every \"{socket}\" in its "
               "arguments replaced by that socket's path) and drives it through the protocol's cases: hello, "
               "profile and capture, an ack lost (the capture must be replayed after a reconnect), a corrupt "
               "frame (the driver must close and reconnect), a duplicate ack (forget it), a rejected ack (ask "
               "again), heartbeats while idle, the welcome with limits, and flux profiles when the driver claims "
               "a flux loop. Every capture is checked against the served profile and against physics. The first "
               "rule the driver breaks ends the run.",
               "r2r-driver-check"};
  app.set_version_flag("--version", R2R_VERSION_STRING);
  Options o;
  app.add_option("--samples", o.samples, "Samples per window served (the driver's window)")->check(CLI::Range(1, 262144));
  app.add_option("--f-s", o.f_s, "Sample rate served, Hz")->check(CLI::PositiveNumber);
  app.add_option("--capture-timeout", o.capture_timeout, "capture_timeout told in the welcome, s")
      ->check(CLI::PositiveNumber);
  app.add_option("--heartbeat-interval", o.heartbeat_interval, "heartbeat_interval told in the welcome, s")
      ->check(CLI::PositiveNumber);
  app.add_option("--frame-timeout", o.frame_timeout, "Seconds to wait for a frame the driver owes")
      ->check(CLI::PositiveNumber);
  app.add_flag("-v,--verbose", o.verbose, "Log each case as it passes");
  app.add_option("--flux-tolerance", o.flux_tolerance,
                 "A flux driver's capture fails when its flux (lambda_hat from its u and i by the protocol's "
                 "integrator) is off the served reference by more than this share of the reference's peak, rms over "
                 "the window's second half")
      ->check(CLI::PositiveNumber);
  app.add_option("command", o.command, "The driver command (after --)")->required();
  app.footer("Exit codes: 0 the driver passed every case; 1 it broke a rule (the case and the problem are "
             "printed); 2 usage or the checker itself failed (socket, spawning the driver).");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    const Outcome out = check_driver(o);
    for (const std::string& c : out.passed_cases) std::printf("pass  %s\n", c.c_str());
    if (out.passed) {
      if (out.skipped == 0)
        std::printf("r2r-driver-check: the driver passed all %zu cases\n", out.passed_cases.size());
      else
        std::printf("r2r-driver-check: the driver passed %zu cases (%d of them skipped as not applicable)\n",
                    out.passed_cases.size(), out.skipped);
      return 0;
    }
    std::printf("FAIL  %s: %s\n", out.failed_case.c_str(), out.problem.c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "r2r-driver-check: %s\n", e.what());
    return 2;
  }
}
