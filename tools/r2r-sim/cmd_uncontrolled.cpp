// r2r-sim uncontrolled: the uncontrolled activation, a constant voltage from t = 0 (case study §2: the 30 V
// baseline against which the soft landing is judged).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "cli_values.hpp"
#include "command.hpp"
#include "operation_output.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/plant/simulated_relay.hpp"
#include "sim_setup.hpp"
#include "staged_output.hpp"
#include "summary_json.hpp"

namespace r2r::sim {

namespace {

constexpr std::int64_t kOperationId = 1;

struct UncontrolledOptions {
  std::string config_path;
  std::string out_dir;
  std::string voltage;
  CLI::Option* voltage_opt = nullptr;
  DeviceFlags device;
  IntegratorFlag integrator;
  bool no_plot = false;
};

const char* kFooter =
    "Reads:\n"
    "  the config FILE as 'operate' does (device, timeline, supply, pull_in, plant); the device flags override\n"
    "  its device.\n"
    "Does:\n"
    "  applies the constant voltage --voltage over the whole window [0, t_f), then the pull-in guarantee (the\n"
    "  rated voltage pull_in.rated_voltage until held closed, at most pull_in.max_duration) if not closed.\n"
    "  No controller is involved: there is no theta-hat, no predicted current and no J.\n"
    "Writes into DIR (created when missing):\n"
    "  operation.csv  same columns as 'operate' (t,u,i,i_pred,z,z_ref,v, SI units) with i_pred empty; z_ref is\n"
    "                 the soft-landing reference of the timeline, for comparison.\n"
    "  summary.json   v_c, v_c_first [m/s] (largest and first impact speed), t_c [s] (contact time: first\n"
    "                 contact of the final contact sequence), t_c_error, t_near_error [s], impacts, bounces,\n"
    "                 closed_in_window, failure, nrmse_z [1], R_hat [Ohm], voltage [V], device (rho, SI),\n"
    "                 device_spec, integrator, t_ref [s], units. NaN (e.g. no impact) is written as null.\n"
    "  operation.png  as for 'operate', without i_pred. Skipped with a warning, exit 0, when gnuplot is not on\n"
    "                 PATH (Debian package gnuplot-nox) or with --no-plot.\n\n";

Status run_uncontrolled(const UncontrolledOptions& o) {
  Config cfg;
  if (Status s = load_config(o.config_path, &cfg); !s.ok()) return s;
  if (Status s = apply_device_flags(o.device, &cfg); !s.ok()) return s;
  if (Status s = apply_integrator_flag(o.integrator, &cfg); !s.ok()) return s;
  double voltage = cfg.pull_in.rated_voltage;
  if (o.voltage_opt->count() > 0 && !parse_number(o.voltage, &voltage))
    return fail(ExitCode::bad_input, "--voltage: '" + o.voltage + "' is not a finite number of volts");
  if (voltage < cfg.supply.u_min || voltage > cfg.supply.u_max)
    return fail(ExitCode::bad_input, "--voltage: " + format_double(voltage) + " V is outside the supply limits [" +
                                         format_double(cfg.supply.u_min) + ", " + format_double(cfg.supply.u_max) +
                                         "] V of the config");
  const Rho rho = cfg.device.resolve();

  // A constant profile with no prediction: compute_metrics then reports J = +inf, which is not written.
  Profile profile;
  profile.resize(cfg.timeline.samples());
  std::fill(profile.u.begin(), profile.u.end(), voltage);
  std::fill(profile.u_ff.begin(), profile.u_ff.end(), voltage);
  std::fill(profile.y1_hat.begin(), profile.y1_hat.end(), std::nan(""));
  std::fill(profile.y2_hat.begin(), profile.y2_hat.end(), std::nan(""));
  profile.clipped = 0;

  SimulatedRelay plant(rho, cfg.timeline, cfg.pull_in, cfg.plant);
  Capture capture;
  if (const PlantFault fault = plant.execute(profile.u, kOperationId, &capture); !fault.ok)
    return fail(ExitCode::internal, "the simulated relay refused the profile: " + fault.reason);
  const SimTrace& trace = plant.trace();
  const OperationMetrics m = compute_metrics(cfg.timeline, rho, cfg.plant.contact, profile, capture, trace);

  nlohmann::json summary = metrics_json(m);
  summary.erase("J");                // no prediction
  summary.erase("clipped_samples");  // nothing to clip: the voltage is within the supply
  summary["command"] = "uncontrolled";
  summary["config"] = o.config_path;
  summary["voltage"] = voltage;
  summary["integrator"] = to_string(cfg.plant.integrator);
  summary["effects"] = nlohmann::json::parse(effects_json(cfg.plant));  // §11: "none" or the effects
  summary["device"] = rho_json(rho);
  summary["device_spec"] = device_spec_json(cfg.device);
  summary["t_ref"] = cfg.timeline.t_ref();
  summary["samples"] = profile.size();
  summary["pull_in_duration"] = trace.pull_in_duration;
  summary["units"] = {{"v_c", "m/s"},         {"v_c_first", "m/s"}, {"t_c", "s"},     {"t_c_error", "s"},
                      {"t_near_error", "s"}, {"nrmse_z", "1"},     {"R_hat", "Ohm"}, {"voltage", "V"},
                      {"t_ref", "s"},        {"pull_in_duration", "s"}};

  StagedOutput out(o.out_dir);
  if (Status s = out.open(); !s.ok()) return s;
  const OperationSeries series{&cfg.timeline, &rho, profile.u, capture.i, {}, trace.z, trace.v};
  const PlotRequest plot{!o.no_plot, "r2r-sim uncontrolled: " + format_short(voltage) + " V from t = 0, integrator " +
                                         to_string(cfg.plant.integrator) + ", v_c = " + format_short(m.v_c) +
                                         " m/s, t_c = " + format_short(m.t_c * 1e3) + " ms"};
  bool plotted = false;
  if (Status s = stage_operation_files(out, series, plot, &plotted); !s.ok()) return s;
  if (Status s = out.write("summary.json", dump(summary)); !s.ok()) return s;
  if (Status s = out.commit(); !s.ok()) return s;

  std::printf("uncontrolled: %s V, v_c = %s m/s, t_c = %s s, impacts = %d; wrote %s/{operation.csv,%ssummary.json}\n",
              format_double(voltage).c_str(), format_double(m.v_c).c_str(), format_double(m.t_c).c_str(), m.impacts,
              o.out_dir.c_str(), plotted ? "operation.png," : "");
  return ok_status();
}

}  // namespace

Registration register_uncontrolled(CLI::App& app) {
  auto o = std::make_shared<UncontrolledOptions>();
  CLI::App* cmd = app.add_subcommand("uncontrolled", "The uncontrolled activation: a constant voltage from t = 0; "
                                                     "writes operation.csv, summary.json, operation.png.");
  cmd->add_option("--config", o->config_path, "YAML config file (see docs/ for the keys).")
      ->required()
      ->type_name("FILE");
  add_device_flags(cmd, &o->device);
  o->voltage_opt = cmd->add_option("--voltage", o->voltage,
                                   "Constant coil voltage, V, within the supply limits. Default: "
                                   "pull_in.rated_voltage of the config (30 V unless set).");
  o->voltage_opt->type_name("V");
  add_integrator_flag(cmd, &o->integrator);
  cmd->add_option("--out", o->out_dir, "Output directory (created when missing).")->required()->type_name("DIR");
  cmd->add_flag("--no-plot", o->no_plot, "Do not write operation.png.");
  cmd->footer(std::string(kFooter) + common_footer());
  return {cmd, [o] { return run_uncontrolled(*o); }};
}

}  // namespace r2r::sim
