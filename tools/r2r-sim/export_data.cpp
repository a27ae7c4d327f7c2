#include "export_data.hpp"

#include <sstream>

#include "r2r/experiment/montecarlo_plan.hpp"

namespace r2r::sim {

std::vector<ExportMetric> export_metrics(const RecordLayout& layout) {
  std::vector<ExportMetric> m{
      {"v_c", kFieldVc, "m/s", "largest impact speed of the operation (NaN: no impact)"},
      {"t_c_error", kFieldTcError, "s", "t_c - t_ref (NaN: not closed at the end of the window)"},
      {"t_near_error", kFieldTnearError, "s", "t_near - t_near,ref (NaN: never within near_gap)"},
      {"nrmse_z", kFieldNrmseZ, "1", "NRMSE of z against z_ref over the window"},
      {"J", kFieldJ, "A^2*s", "J_IM = integral of (i - i_pred)^2 of the operation performed"}};
  for (std::size_t a = 0; a < layout.adapted.size(); ++a) {
    const std::string j = std::to_string(layout.adapted[a]);
    m.push_back({"theta" + j + "_ratio", layout.theta_field(a), "1",
                 "theta-hat_" + j + " / theta_" + j + ",true of the operation"});
  }
  return m;
}

const std::vector<ExportFlag>& export_flags() {
  static const std::vector<ExportFlag> flags{
      {"closed_in_window", record_flag::kClosedInWindow, "1: held closed at t_f"},
      {"failure", record_flag::kFailure, "1: not closed at the end of the pull-in phase"},
      {"fallback", record_flag::kFallback, "1: the ask was not used (out of bounds, infeasible, error)"},
      {"clipped", record_flag::kClipped, "1: some sample of the profile was clipped to the supply"}};
  return flags;
}

std::string plant_section(const std::string& config_text) {
  std::istringstream in(config_text);
  std::string line, out;
  bool inside = false;
  while (std::getline(in, line)) {
    const auto hash = line.find('#');
    std::string code = hash == std::string::npos ? line : line.substr(0, hash);
    while (!code.empty() && (code.back() == ' ' || code.back() == '\t' || code.back() == '\r')) code.pop_back();
    if (code.empty()) continue;
    const bool top = code[0] != ' ' && code[0] != '\t';
    if (top) inside = code.rfind("plant:", 0) == 0;
    if (inside) out += code + "\n";
  }
  return out;
}

nlohmann::json export_metadata(const RunRecords& run) {
  const MonteCarloJob& job = run.job;
  nlohmann::json strategies = nlohmann::json::array();
  for (const RunnerStrategy& s : job.strategies)
    strategies.push_back({{"label", s.strategy.label},
                          {"id", s.strategy.spec.id},
                          {"options", s.strategy.spec.options_yaml},
                          {"plugin_version", s.plugin.version},
                          {"fingerprint", hex64(s.fingerprint)},
                          {"adapted", s.layout.adapted},
                          {"run_description",
                           run_description(job.config, job.settings, s.strategy, s.plugin.version, s.layout)}});
  nlohmann::json units = {{"t", "s"}, {"z_last", "m"}, {"v_c_uncontrolled", "m/s"}, {"theta_true", "SI (theta_j)"}};
  for (const RunnerStrategy& s : job.strategies)
    for (const ExportMetric& m : export_metrics(s.layout)) units[m.name] = m.unit;
  for (const ExportFlag& f : export_flags()) units[f.name] = "0/1";
  return {{"format", kExportFormat},
          {"r2r_version", R2R_VERSION_STRING},
          {"config_source", job.config_source},
          {"config", job.config_text},
          {"mapping", to_string(job.config.mapping)},
          {"seed", job.settings.seed},
          {"devices_in_run", job.settings.devices},
          {"operations", job.settings.operations},
          {"device_index", run.selection ? nlohmann::json(run.devices) : nlohmann::json(nullptr)},
          {"devices_exported", run.devices.size()},
          {"plant", plant_section(job.config_text)},
          {"strategies", strategies},
          {"units", units}};
}

}  // namespace r2r::sim
