#include "sim_setup.hpp"

#include <array>
#include <vector>

#include "cli_values.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r::sim {

Status load_config(const std::string& path, Config* out) {
  ConfigLoad load = load_config_file(path);
  if (!load.ok()) return fail(ExitCode::bad_input, "cannot use config '" + path + "':\n" + load.message());
  *out = std::move(load.config);
  return ok_status();
}

void add_device_flags(CLI::App* cmd, DeviceFlags* f) {
  f->rho_opt = cmd->add_option("--rho", f->rho,
                               "Device parameters rho, 9 comma-separated SI numbers in the order "
                               "m[kg],k_s[N/m],z_s[m],c[N*s/m],k_g[1/(H*m)],R_g0[1/H],R_c0[1/H],lambda_sat[Wb],"
                               "R[Ohm]; the stops z_min, z_max stay those of the config. Overrides config device.");
  f->rho_opt->type_name("LIST");
  f->seed_opt = cmd->add_option("--seed", f->seed,
                                "Monte Carlo seed S of the device (with --device-index): device I of seed S (case "
                                "study §8), also keying the noise streams. Overrides config device.");
  f->seed_opt->type_name("S");
  f->index_opt = cmd->add_option("--device-index", f->index, "0-based device index I (with --seed).");
  f->index_opt->type_name("I");
  f->rho_opt->excludes(f->seed_opt)->excludes(f->index_opt);
  f->seed_opt->needs(f->index_opt);
  f->index_opt->needs(f->seed_opt);
}

Status apply_device_flags(const DeviceFlags& f, Config* config) {
  DeviceSpec& device = config->device;
  if (f.rho_opt->count() > 0) {
    std::vector<double> v;
    if (std::string e = parse_number_list("--rho", f.rho, {Rho::kDrawn}, &v); !e.empty())
      return fail(ExitCode::bad_input, e);
    std::array<double, Rho::kDrawn> a{};
    for (std::size_t j = 0; j < a.size(); ++j) a[j] = v[j];
    const Rho stops = device.rho;  // the stops are not part of --rho
    device.kind = DeviceSpec::Kind::rho;
    device.rho = Rho::from_vector(a, stops.z_min, stops.z_max);
  } else if (f.seed_opt->count() > 0) {
    std::uint64_t seed = 0, index = 0;
    if (!parse_uint64(f.seed, &seed))
      return fail(ExitCode::bad_input, "--seed: '" + f.seed + "' is not a non-negative 64-bit integer");
    if (!parse_uint64(f.index, &index))
      return fail(ExitCode::bad_input, "--device-index: '" + f.index + "' is not a non-negative 64-bit integer");
    device.kind = DeviceSpec::Kind::seeded;
    device.seed = seed;
    device.index = index;
    // As the loader does for a seeded device: the noise streams are keyed by (S, I) unless the config sets
    // plant.noise_seed explicitly.
    if (config->positions.count("plant.noise_seed") == 0) config->plant.noise_seed = seed;
    config->plant.device_index = index;
  } else {
    return ok_status();
  }
  if (std::string e = device.validate(); !e.empty()) {
    const char* what = device.kind == DeviceSpec::Kind::rho ? "--rho" : "--seed/--device-index";
    return fail(ExitCode::bad_input, std::string(what) + " gives an unphysical device:\n" + e);
  }
  return ok_status();
}

void add_integrator_flag(CLI::App* cmd, IntegratorFlag* flag) {
  flag->opt = cmd->add_option("--integrator", flag->name,
                              "Plant integrator, overriding plant.integrator of the config: 'fast' (fixed-step RK4 "
                              "with event location) or 'cvode' (SUNDIALS CVODE, the reference).")
                  ->check(CLI::IsMember({"fast", "cvode"}));
}

Status apply_integrator_flag(const IntegratorFlag& flag, Config* config) {
  if (flag.opt->count() == 0) return ok_status();
  if (!parse_integrator(flag.name, &config->plant.integrator))
    return fail(ExitCode::bad_input, "--integrator: '" + flag.name + "' is not fast or cvode");
  return ok_status();
}

Rho nominal_with_stops(const Rho& device) {
  Rho nominal = Rho::nominal();
  nominal.z_min = device.z_min;
  nominal.z_max = device.z_max;
  return nominal;
}

Status theta_hat_from_flag(const CLI::Option* opt, const std::string& text, Mapping mapping, const Rho& nominal,
                           Theta* out) {
  Theta th = theta_of(nominal);
  if (opt->count() > 0) {
    const std::vector<std::size_t> sizes =
        mapping == Mapping::paper ? std::vector<std::size_t>{6} : std::vector<std::size_t>{6, 8};
    std::vector<double> v;
    std::string e = parse_number_list("--theta-hat", text, sizes, &v);
    if (!e.empty()) {
      if (mapping == Mapping::paper && e.find("expected 6 comma-separated") != std::string::npos)
        e += " (under mapping 'paper' theta8, theta9 are the nominal stop coordinates and cannot be given; "
             "mapping 'stops' accepts 8 values)";
      return fail(ExitCode::bad_input, e);
    }
    for (int j = 1; j <= 6; ++j) th(j) = v[static_cast<std::size_t>(j - 1)];
    if (v.size() == 8) {
      th(8) = v[6];
      th(9) = v[7];
    }
  }
  *out = th;
  return ok_status();
}

}  // namespace r2r::sim
