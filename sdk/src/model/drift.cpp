#include "r2r/model/drift.hpp"

#include <cstddef>

namespace r2r {

double DriftOptions::delta_T(std::int64_t operation) const {
  if (temperature.empty()) return 0.0;
  if (operation <= temperature.front().operation) return temperature.front().delta_T;
  for (std::size_t j = 1; j < temperature.size(); ++j) {
    const TemperaturePoint& a = temperature[j - 1];
    const TemperaturePoint& b = temperature[j];
    if (operation <= b.operation) {
      const double s = static_cast<double>(operation - a.operation) / static_cast<double>(b.operation - a.operation);
      return a.delta_T + s * (b.delta_T - a.delta_T);
    }
  }
  return temperature.back().delta_T;
}

Rho DriftOptions::at(const Rho& rho, std::int64_t operation) const {
  if (!active()) return rho;
  auto v = rho.vector();
  for (const ParameterStep& s : steps)
    if (operation >= s.operation) v[static_cast<std::size_t>(s.component)] *= 1.0 + s.relative;
  if (!temperature.empty()) v[8] *= 1.0 + alpha_cu * delta_T(operation);
  return Rho::from_vector(v, rho.z_min, rho.z_max);
}

std::vector<TemperaturePoint> DriftOptions::standard_temperature_path() {
  return {{1, 0.0}, {200, 40.0}, {400, 40.0}, {600, 0.0}};
}

ParameterStep DriftOptions::standard_step() { return {300, 1, -0.03}; }

int rho_component(const std::string& name) {
  const auto& names = Rho::names();
  for (std::size_t j = 0; j < names.size(); ++j)
    if (name == names[j]) return static_cast<int>(j);
  return -1;
}

}  // namespace r2r
