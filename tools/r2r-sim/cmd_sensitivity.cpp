// r2r-sim sensitivity: the sensitivity table of case study §9 alone, on stdout.
#include <cstdio>
#include <memory>

#include "command.hpp"
#include "montecarlo_report.hpp"
#include "r2r/experiment/sensitivity.hpp"
#include "sim_setup.hpp"

namespace r2r::sim {

namespace {

struct SensitivityOptions {
  std::string config_path;
  bool csv = false;
};

const char* kFooter =
    "Does:\n"
    "  at theta-hat = theta = theta_nom (nominal device, config stops, timeline, supply, mapping, plant options):\n"
    "  S_j^Y = theta_j^2 sum_k (dY_k/dtheta-hat_j)^2 / f_s, normalised by the largest over j, for Y = y2-hat\n"
    "  (analytic derivatives of the flat model) and Y = y1 = R_g0 + k_g z (the hybrid plant's response to\n"
    "  u_ff(theta-hat), central differences with relative step 1e-4, repeated with 1e-3 and 1e-5 as a check).\n"
    "  j = 1..6 (and 8, 9 under mapping 'stops').\n"
    "Prints:\n"
    "  the Markdown table (or with --csv the CSV that 'montecarlo' writes as sensitivity.csv) on stdout.\n\n";

Status run_sensitivity(const SensitivityOptions& o) {
  Config cfg;
  if (Status s = load_config(o.config_path, &cfg); !s.ok()) return s;
  const SensitivityTable t = sensitivity_table(cfg);
  if (!t.error.empty()) return fail(ExitCode::infeasible, "sensitivity table: " + t.error);
  const std::string text = o.csv ? sensitivity_csv(t) : sensitivity_markdown(t, cfg);
  std::fwrite(text.data(), 1, text.size(), stdout);
  return ok_status();
}

}  // namespace

Registration register_sensitivity(CLI::App& app) {
  auto o = std::make_shared<SensitivityOptions>();
  CLI::App* cmd = app.add_subcommand("sensitivity", "The sensitivity table of the case study (S_j of y2-hat and "
                                                    "y1 at theta_nom) on stdout.");
  cmd->add_option("--config", o->config_path, "YAML config file (see docs/config.md).")->required()->type_name("FILE");
  cmd->add_flag("--csv", o->csv, "Print CSV instead of Markdown.");
  cmd->footer(std::string(kFooter) + common_footer());
  return {cmd, [o] { return run_sensitivity(*o); }};
}

}  // namespace r2r::sim
