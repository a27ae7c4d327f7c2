// r2r-fake-driver: a relay driver process on the simulated relay, for tests and as the reference for driver
// writers (docs/driver-protocol.md).
#include <cstdio>

#include <CLI/CLI.hpp>

#include "fake_driver.hpp"
#include "r2r/model/device.hpp"

int main(int argc, char** argv) {
  using namespace r2r::fake_driver;
  CLI::App app{"r2r-fake-driver: a relay driver process built on r2r's simulated relay and libr2r-driver. It "
               "attaches to r2rd's driver socket, asks for a profile before each switching, plays it on the "
               "simulator and sends the sampled current back, keeping each capture (in memory) until r2rd "
               "acknowledges that its record is durable (and replaying it after a reconnect); the protocol is the "
               "library's. Fault-injection flags break one operation each.",
               "r2r-fake-driver"};
  app.set_version_flag("--version", R2R_VERSION_STRING);
  Options o;
  std::string config_path;
  std::uint64_t seed = 0, index = 0;
  bool have_seed = false;
  app.add_option("-s,--socket", o.socket, "r2rd's driver socket")->required();
  app.add_option("-c,--config", config_path,
                 "YAML config giving the device, timeline, pull-in and simulator options (the same file r2rd reads; "
                 "its daemon section is ignored). Default: the nominal device and the case study's defaults.");
  app.add_option("--seed", seed, "Play Monte Carlo device --index of this seed instead of the config's device")
      ->each([&have_seed](const std::string&) { have_seed = true; });
  app.add_option("--index", index, "Device index with --seed");
  app.add_option("-n,--operations", o.operations, "Exit 0 after this many acknowledged operations");
  app.add_option("--period", o.period, "Seconds between switchings (default 0: as fast as acknowledged)");
  app.add_option("--pipeline", o.pipeline,
                 "Captures held unacknowledged before asking for the next profile (1..max_unacked of the daemon)")
      ->check(CLI::Range(1, 64));
  app.add_option("--reconnect-delay", o.reconnect_delay, "Seconds between connection attempts");
  app.add_option("--give-up", o.give_up, "Exit after this many seconds without a daemon (4 with --operations, else 0)");
  app.add_flag("--realtime", o.realtime, "Take as long as the window and the pull-in phase really last");
  app.add_flag("-v,--verbose", o.verbose, "Log every acknowledgement and replay");
  auto* faults = app.add_option_group("fault injection", "Each breaks the operation with that id once");
  faults->add_option("--timeout-at", o.timeout_at, "Hold the capture past the daemon's capture timeout");
  faults->add_option("--stall", o.stall, "Seconds --timeout-at holds it (default: twice the capture timeout)");
  faults->add_option("--disconnect-at", o.disconnect_at, "Close the connection in the middle of the capture frame");
  faults->add_option("--nan-at", o.nan_at, "Send a NaN sample");
  faults->add_option("--short-at", o.short_at, "Send 10 samples too few");
  faults->add_option("--duplicate-at", o.duplicate_at, "Send the capture twice");
  faults->add_option("--corrupt-at", o.corrupt_at, "Flip a byte of the capture frame (CRC mismatch)");
  faults->add_option("--inf-at", o.inf_at, "Send an infinite sample");
  faults->add_option("--long-at", o.long_at, "Send 10 samples too many");
  faults->add_option("--oversized-at", o.oversized_at,
                     "Send a frame header that declares a payload beyond the protocol's maximum");
  faults->add_option("--silent-at", o.silent_at,
                     "Take that operation's profile, then send nothing until the daemon closes the connection");
  faults->add_flag("--no-hello", o.no_hello, "On the first connection send nothing (no hello) until it is closed");
  faults->add_option("--open-from", o.open_from, "Report 'not closed in the window' from this operation on");
  faults->add_flag("--no-closed-flag", o.no_closed_flag,
                   "A driver without a position sensor: send no closed flag (r2rd's closed detector reads the "
                   "current); --open-from still reports 'not closed' from its operation on");
  faults->add_option("--fault-then-next-at", o.fault_then_next_at,
                     "Report a driver fault for that operation, then send a capture claiming the next id");
  faults->add_option("--wrong-id-at", o.wrong_id_at, "Send that operation's capture tagged with the next id");
  faults->add_option("--r-hat-at", o.r_hat_at, "Report the resistance --r-hat in that operation's capture");
  faults->add_option("--r-hat", o.r_hat, "Ohm reported by --r-hat-at (default 1e12)");
  faults->add_option("--preflux-noise-from", o.preflux_noise_from,
                     "From this operation on, add white noise of --preflux-noise to the pre-flux samples only");
  faults->add_option("--preflux-noise", o.preflux_noise, "A: the sigma of --preflux-noise-from (default 0.05)");
  faults->add_option("--r-hat-scale", o.r_hat_scale,
                     "Report every capture's R_hat times this factor (0.93: 7 % low, as a driver that takes R_hat "
                     "on an unsettled current; r2rd disputes it against the capture)")
      ->check(CLI::PositiveNumber);
  faults->add_option("--protocol-version", o.protocol_version, "Say this protocol version in the hello");
  faults->add_option("--no-voltage-at", o.no_voltage_at,
                     "Flux actuation: send that operation's capture without the voltage the loop applied");
  app.add_flag("--report-chain", o.report_chain,
               "Report the plant's current sensor and driver stages (plant.effects) in the hello, as a datasheet");
  faults->add_flag("--voltage-only", o.voltage_only,
                   "Say in the hello that this driver has no flux loop (r2rd under actuation: flux refuses it)");
  app.footer("Flux actuation: the driver advertises a flux loop; under r2rd's actuation: flux it plays each "
             "flux_profile with the simulated relay's flux loop (plant.flux_loop of the config: K_p, K_i) and "
             "returns the voltage it applied with the current.\n"
             "Exit codes: 0 done (or the daemon went away without --operations); 1 error (also a refusal for "
             "another reason: an implausible power-up R_hat, another window); 3 the daemon refused the protocol "
             "version; 4 no daemon within --give-up seconds before --operations were done; 5 the "
             "daemon refused the driver's capabilities (flux actuation and --voltage-only).");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  r2r::Config config;
  if (!config_path.empty()) {
    r2r::ConfigLoad load = r2r::load_config_file(config_path);
    if (!load.ok()) {
      std::fprintf(stderr, "r2r-fake-driver: %s", load.message().c_str());
      return 1;
    }
    config = load.config;
  }
  if (have_seed) {
    config.device.kind = r2r::DeviceSpec::Kind::seeded;
    config.device.seed = seed;
    config.device.index = index;
    config.plant.noise_seed = seed;
    config.plant.device_index = index;
  }
  FakeDriver driver(o, config);
  const Result r = driver.run();
  std::fprintf(stderr,
               "r2r-fake-driver: %lld operations acknowledged (%lld as duplicates), %lld rejected, %lld replayed, "
               "%lld reconnects, %lld safe profiles%s%s\n",
               static_cast<long long>(r.acknowledged), static_cast<long long>(r.duplicates_acked),
               static_cast<long long>(r.rejected), static_cast<long long>(r.replayed),
               static_cast<long long>(r.reconnects), static_cast<long long>(r.safe_profiles),
               r.message.empty() ? "" : ": ", r.message.c_str());
  return r.exit_code;
}
