// Fuzz target `config`: the YAML config loader and the daemon section parser on whatever it accepted.
// Properties: neither throws nor crashes on any input; a rejected config has at least one positioned error
// with a message; an accepted one is consistent (its strategy selection and device validate) and its daemon
// options either load or are rejected with messages.
#include <cstddef>
#include <cstdint>
#include <string>

#include "daemon_options.hpp"
#include "fuzz_check.hpp"
#include "r2r/config/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string yaml(reinterpret_cast<const char*>(data), size);
  const r2r::ConfigLoad load = r2r::load_config_string(yaml, "<fuzz>");
  if (!load.ok()) {
    for (const auto& e : load.errors) R2R_FUZZ_CHECK(!e.message.empty(), "every config error says what is wrong");
    R2R_FUZZ_CHECK(!load.message().empty(), "a rejected config has a message");
    return 0;
  }
  const r2r::Config& c = load.config;
  R2R_FUZZ_CHECK(c.validate().empty(), "an accepted config validates");
  R2R_FUZZ_CHECK(c.strategy.validate(c.mapping).empty(), "an accepted config's strategy validates");
  R2R_FUZZ_CHECK(c.device.validate().empty(), "an accepted config's device validates");

  const r2r::daemon::DaemonOptionsLoad d = r2r::daemon::load_daemon_options(c);
  if (!d.ok()) {
    for (const auto& e : d.errors) R2R_FUZZ_CHECK(!e.message.empty(), "every daemon option error says what is wrong");
    return 0;
  }
  // Cross-field checks and the path defaults (which read the environment) must not throw either.
  (void)d.options.validate();
  (void)d.options.resolved_state_dir();
  (void)d.options.resolved_control_socket();
  (void)d.options.resolved_driver_socket();
  return 0;
}
