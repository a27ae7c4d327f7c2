// What every simulating subcommand shares: loading the config, the device flags (--rho | --seed/--device-index)
// that override config.device, the --integrator override and the θ̂ flag.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "r2r/config/config.hpp"
#include "r2r/model/rho.hpp"
#include "r2r/model/theta.hpp"
#include "status.hpp"

namespace r2r::sim {

// Loads and validates the config; on failure the loader's messages (file:line:column: key: message), exit 2.
Status load_config(const std::string& path, Config* out);

// --rho m,k_s,z_s,c,k_g,R_g0,R_c0,lambda_sat,R  |  --seed S --device-index I
struct DeviceFlags {
  std::string rho, seed, index;
  CLI::Option* rho_opt = nullptr;
  CLI::Option* seed_opt = nullptr;
  CLI::Option* index_opt = nullptr;
};
void add_device_flags(CLI::App* cmd, DeviceFlags* flags);
// Replaces config->device by the flags' device (stops stay those of the config) and validates the result. A
// seeded device also keys the plant's noise streams like the loader does: plant.device_index = I and, unless
// the config sets plant.noise_seed, plant.noise_seed = S (§8).
Status apply_device_flags(const DeviceFlags& flags, Config* config);

// --integrator fast|cvode, overriding plant.integrator.
struct IntegratorFlag {
  std::string name;
  CLI::Option* opt = nullptr;
};
void add_integrator_flag(CLI::App* cmd, IntegratorFlag* flag);
Status apply_integrator_flag(const IntegratorFlag& flag, Config* config);

// The nominal device with the stops (z_min, z_max) of `device`: what θ̂ starts from (§7: θ̂ = θ_nom).
Rho nominal_with_stops(const Rho& device);

// θ̂1..θ̂6, θ̂8, θ̂9 from --theta-hat t1,..,t6[,t8,t9] (8 values only under `stops`), else the nominal ones. Under
// `paper`, θ̂8 and θ̂9 are always the nominal stop coordinates (§4). θ̂7 is left at the nominal R: the caller sets
// it from the plant's power-up measurement.
Status theta_hat_from_flag(const CLI::Option* opt, const std::string& text, Mapping mapping, const Rho& nominal,
                           Theta* out);

}  // namespace r2r::sim
