#include "r2r/identify/sensor_offset.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace r2r {

bool SensorOffsetEstimate::observe(std::span<const double> i, double u0) {
  if (!(std::fabs(u0) <= o_.max_first_voltage)) return false;
  const std::size_t m = std::min<std::size_t>(i.size(), static_cast<std::size_t>(std::max(o_.zero_samples, 1)));
  if (m == 0) return false;
  for (std::size_t k = 0; k < m; ++k)
    if (!std::isfinite(i[k])) return false;
  for (std::size_t k = 0; k < m; ++k) {
    const double x = i[k];
    ++n_;
    const double d = x - mean_;
    mean_ += d / static_cast<double>(n_);
    m2_ += d * (x - mean_);
  }
  return true;
}

double SensorOffsetEstimate::uncertainty() const {
  if (!known()) return kNaN;
  const double n = static_cast<double>(n_);
  return std::sqrt(m2_ / (n - 1.0) / n);
}

std::string SensorOffsetEstimate::contradiction(double configured) const {
  if (!known()) return "";
  const double allowed = o_.sigmas * uncertainty() + o_.tolerance;
  if (std::fabs(configured - offset()) <= allowed) return "";
  char m[240];
  std::snprintf(m, sizeof m,
                "model.chain.current_sensor.offset %.4g mA contradicts the %.4g +- %.2g mA the captures read before "
                "any current flowed (%lld samples; allowed %.2g mA)",
                configured * 1e3, offset() * 1e3, uncertainty() * 1e3, static_cast<long long>(n_), allowed * 1e3);
  return m;
}

}  // namespace r2r
