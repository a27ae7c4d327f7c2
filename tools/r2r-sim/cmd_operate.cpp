// r2r-sim operate: one controlled operation (case study §5) at a given θ̂ on one device, with its metrics (§6).
#include <cstdio>
#include <memory>
#include <vector>

#include "cli_values.hpp"
#include "command.hpp"
#include "operation_output.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/control/measurement_chain.hpp"
#include "r2r/experiment/operation_cycle.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/plant/simulated_relay.hpp"
#include "r2r/plant/plant_theta.hpp"
#include "sim_setup.hpp"
#include "staged_output.hpp"
#include "summary_json.hpp"

namespace r2r::sim {

namespace {

constexpr std::int64_t kOperationId = 1;  // the first operation of a device (noise stream key, §8)

struct OperateOptions {
  std::string config_path;
  std::string out_dir;
  std::string theta_hat;
  CLI::Option* theta_opt = nullptr;
  DeviceFlags device;
  IntegratorFlag integrator;
  bool no_plot = false;
};

const char* kFooter =
    "Reads:\n"
    "  the config FILE (device, timeline, mapping, supply, pull_in, actuation, plant); --rho or --seed/\n"
    "  --device-index replace its device (the stops z_min, z_max stay the config's).\n"
    "Does:\n"
    "  theta-hat = theta1..theta6 (and theta8, theta9) of the nominal device (nominal rho with the config's stops)\n"
    "  unless --theta-hat is given; theta-hat7 = R-hat, the plant's power-up resistance measurement. Under\n"
    "  mapping 'paper' theta8, theta9 are always the nominal stop coordinates (--theta-hat takes 6 values);\n"
    "  under 'stops' --theta-hat takes 6 (theta8, theta9 nominal) or 8 values. Computes the feedforward profile\n"
    "  (flatness inversion) and the predicted current, plays it as operation 1 on the simulated relay (then the\n"
    "  pull-in guarantee if not closed at t_f), and computes the metrics of the case study, section 6.\n"
    "Writes into DIR (created when missing):\n"
    "  operation.csv  header t,u,i,i_pred,z,z_ref,v; one row per sample k of the window, SI units:\n"
    "                 t [s] sample instant t_k; u [V] voltage held over [t_k, t_k+1) as played (after supply\n"
    "                 clipping); i [A] sampled coil current (with sensor noise, if configured); i_pred [A]\n"
    "                 predicted current y2-hat (unclipped model); z [m] true gap; z_ref [m] reference gap;\n"
    "                 v [m/s] true velocity. Numbers at full precision (shortest round-trip form).\n"
    "  summary.json   J [A^2*s], v_c, v_c_first [m/s], impacts, bounces, t_c, t_c_error, t_near_error [s],\n"
    "                 nrmse_z [1], closed_in_window, failure, clipped_samples, R_hat [Ohm] (measured after\n"
    "                 the hold), theta_hat (array theta1..theta9 as used), theta_true (of the device), device\n"
    "                 (rho object, SI), device_spec, mapping, integrator, effects (the plant's effects beyond\n"
    "                 the model, case study 11: \"none\" or an object with their magnitudes), t_ref [s], samples,\n"
    "                 units.\n"
    "                 A number that does not apply (NaN, e.g. v_c without an impact) is written as null.\n"
    "  operation.png  u; i and i_pred; z and z_ref with the stops, over t in ms (gnuplot, pngcairo, script\n"
    "                 operation.gp). Skipped with a warning, exit 0, when gnuplot is not on PATH (Debian\n"
    "                 package gnuplot-nox) or with --no-plot.\n"
    "  An infeasible theta-hat (negative radicand or x3 >= theta6 at some sample) prints the sample and the\n"
    "  reason and writes nothing (exit 3).\n\n";

Status run_operate(const OperateOptions& o) {
  Config cfg;
  if (Status s = load_config(o.config_path, &cfg); !s.ok()) return s;
  if (Status s = apply_device_flags(o.device, &cfg); !s.ok()) return s;
  if (Status s = apply_integrator_flag(o.integrator, &cfg); !s.ok()) return s;
  const Rho rho = cfg.device.resolve();

  Theta theta_hat;
  if (Status s = theta_hat_from_flag(o.theta_opt, o.theta_hat, cfg.mapping, nominal_with_stops(rho), &theta_hat);
      !s.ok())
    return s;

  SimulatedRelay plant(rho, cfg.timeline, cfg.pull_in, cfg.plant);
  theta_hat(7) = plant.power_up_resistance();

  const FlatController controller(cfg.timeline, cfg.supply);
  Profile profile;
  if (const Feasibility f = controller.compute(theta_hat, &profile); !f.ok()) {
    std::string where = f.sample >= 0 ? " (t = " + format_double(f.t) + " s)" : std::string();
    return fail(ExitCode::infeasible,
                "infeasible theta-hat: " + f.reason + where + "; nothing written to " + o.out_dir);
  }

  // The measurement chain in the model (model.chain), as OperationCycle applies it to every plan.
  const MeasurementChain chain(cfg.chain, cfg.timeline, cfg.supply);
  if (chain.drives() && cfg.actuation == Actuation::voltage) {
    const std::vector<double> coil = profile.u;
    profile.clipped += chain.precompensate(coil, profile.y2_hat, profile.u);
  }
  chain.sense(profile.y2_hat);

  Capture capture;
  if (const PlantFault fault = actuate(plant, cfg.actuation, profile, theta_hat(7), kOperationId, &capture); !fault.ok)
    return fail(ExitCode::internal, "the simulated relay refused the profile: " + fault.reason);
  const SimTrace& trace = plant.trace();
  const OperationMetrics m = compute_metrics(cfg.timeline, rho, cfg.plant.contact, profile, capture, trace);

  nlohmann::json summary = metrics_json(m);
  summary["command"] = "operate";
  summary["config"] = o.config_path;
  summary["operation"] = kOperationId;
  summary["mapping"] = to_string(cfg.mapping);
  summary["integrator"] = to_string(cfg.plant.integrator);
  summary["actuation"] = to_string(cfg.actuation);
  summary["effects"] = nlohmann::json::parse(effects_json(cfg.plant));  // §11: "none" or the effects
  summary["chain"] = cfg.chain.text();  // the measurement chain in the model: "none" or its stages
  summary["theta_hat"] = theta_json(theta_hat);
  summary["theta_true"] = theta_json(plant_theta(rho, cfg.plant.effects));
  summary["device"] = rho_json(rho);
  summary["device_spec"] = device_spec_json(cfg.device);
  summary["t_ref"] = cfg.timeline.t_ref();
  summary["samples"] = profile.size();
  summary["pull_in_duration"] = trace.pull_in_duration;
  summary["units"] = {{"J", "A^2*s"},     {"v_c", "m/s"},       {"v_c_first", "m/s"}, {"t_c", "s"},
                      {"t_c_error", "s"}, {"t_near_error", "s"}, {"nrmse_z", "1"},     {"R_hat", "Ohm"},
                      {"t_ref", "s"},     {"pull_in_duration", "s"}};

  StagedOutput out(o.out_dir);
  if (Status s = out.open(); !s.ok()) return s;
  // Under flux actuation the voltage is the driver loop's.
  const std::vector<double>& u = capture.u.empty() ? profile.u : capture.u;
  const OperationSeries series{&cfg.timeline, &rho, u, capture.i, profile.y2_hat, trace.z, trace.v};
  const PlotRequest plot{!o.no_plot, "r2r-sim operate: mapping " + std::string(to_string(cfg.mapping)) +
                                         ", integrator " + to_string(cfg.plant.integrator) + ", J = " +
                                         format_short(m.J) + " A^2*s, v_c = " + format_short(m.v_c) + " m/s"};
  bool plotted = false;
  if (Status s = stage_operation_files(out, series, plot, &plotted); !s.ok()) return s;
  if (Status s = out.write("summary.json", dump(summary)); !s.ok()) return s;
  if (Status s = out.commit(); !s.ok()) return s;

  std::printf("operate: J = %s A^2*s, v_c = %s m/s, closed_in_window = %s, clipped = %d; wrote %s/{operation.csv,%s"
              "summary.json}\n",
              format_double(m.J).c_str(), format_double(m.v_c).c_str(), m.closed_in_window ? "true" : "false",
              m.clipped_samples, o.out_dir.c_str(), plotted ? "operation.png," : "");
  return ok_status();
}

}  // namespace

Registration register_operate(CLI::App& app) {
  auto o = std::make_shared<OperateOptions>();
  CLI::App* cmd = app.add_subcommand("operate", "One controlled operation at a given theta-hat: profile, "
                                                "simulation, metrics; writes operation.csv, summary.json, "
                                                "operation.png.");
  cmd->add_option("--config", o->config_path, "YAML config file (see docs/ for the keys).")
      ->required()
      ->type_name("FILE");
  add_device_flags(cmd, &o->device);
  o->theta_opt = cmd->add_option("--theta-hat", o->theta_hat,
                                 "theta-hat1..6 (and theta-hat8,9 under mapping 'stops'), comma-separated, units "
                                 "theta1 1/s^2, theta2 1/s, theta3 1/(H*s^2), theta4 1/(H*Wb^2*s^2), theta5 1/H, "
                                 "theta6 Wb, theta8 and theta9 1/H. Default: the nominal device's.");
  o->theta_opt->type_name("LIST");
  add_integrator_flag(cmd, &o->integrator);
  cmd->add_option("--out", o->out_dir, "Output directory (created when missing).")->required()->type_name("DIR");
  cmd->add_flag("--no-plot", o->no_plot, "Do not write operation.png.");
  cmd->footer(std::string(kFooter) + common_footer());
  return {cmd, [o] { return run_operate(*o); }};
}

}  // namespace r2r::sim
