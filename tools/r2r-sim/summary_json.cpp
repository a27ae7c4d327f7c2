#include "summary_json.hpp"

#include <cmath>

namespace r2r::sim {

nlohmann::json number_or_null(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

nlohmann::json rho_json(const Rho& rho) {
  nlohmann::json j = nlohmann::json::object();
  const auto v = rho.vector();
  for (std::size_t k = 0; k < v.size(); ++k) j[Rho::names()[k]] = number_or_null(v[k]);
  j["z_min"] = number_or_null(rho.z_min);
  j["z_max"] = number_or_null(rho.z_max);
  return j;
}

nlohmann::json theta_json(const Theta& theta) {
  nlohmann::json j = nlohmann::json::array();
  for (double x : theta.v) j.push_back(number_or_null(x));
  return j;
}

nlohmann::json device_spec_json(const DeviceSpec& device) {
  switch (device.kind) {
    case DeviceSpec::Kind::nominal:
      return {{"kind", "nominal"}};
    case DeviceSpec::Kind::rho:
      return {{"kind", "rho"}};
    case DeviceSpec::Kind::seeded:
      return {{"kind", "seeded"}, {"seed", device.seed}, {"index", device.index}};
  }
  return nullptr;
}

nlohmann::json metrics_json(const OperationMetrics& m) {
  return {
      {"J", number_or_null(m.J)},
      {"v_c", number_or_null(m.v_c)},
      {"v_c_first", number_or_null(m.v_c_first)},
      {"impacts", m.impacts},
      {"bounces", m.bounces},
      {"t_c", number_or_null(m.t_c)},
      {"t_c_error", number_or_null(m.t_c_error)},
      {"t_near_error", number_or_null(m.t_near_error)},
      {"nrmse_z", number_or_null(m.nrmse_z)},
      {"closed_in_window", m.closed_in_window},
      {"failure", m.failure},
      {"clipped_samples", m.clipped_samples},
      {"R_hat", number_or_null(m.R_hat)},
  };
}

std::string dump(const nlohmann::json& j) { return j.dump(2) + "\n"; }

}  // namespace r2r::sim
