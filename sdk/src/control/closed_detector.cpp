#include "r2r/control/closed_detector.hpp"

#include <algorithm>
#include <cmath>

namespace r2r {

const char* to_string(ReadingSource r) { return r == ReadingSource::identified ? "identified" : "profile"; }

bool parse_reading_source(const std::string& s, ReadingSource* out) {
  if (s == "profile") return *out = ReadingSource::profile, true;
  if (s == "identified") return *out = ReadingSource::identified, true;
  return false;
}

ClosedDetection detect_closed(std::span<const double> u, std::span<const double> i, double R_hat, double f_s,
                              const Theta& theta, const ClosedDetectorOptions& options) {
  ClosedDetection d;
  const std::size_t n = std::min(u.size(), i.size());
  if (n < 2 || options.tail < 1 || !(R_hat > 0.0) || !(f_s > 0.0) || !(theta(6) > 0.0) ||
      !(theta(8) > theta(9)) || !(theta(5) >= 0.0) || !std::isfinite(options.closed_fraction))
    return d;
  const std::size_t first_tail = n - std::min<std::size_t>(n - 1, static_cast<std::size_t>(options.tail));
  const double dt = 1.0 / f_s;
  double lambda = 0.0;  // at rest before the pre-flux: no flux
  double lambda_sum = 0.0, i_sum = 0.0;
  int count = 0;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    lambda += (u[k] - R_hat * 0.5 * (i[k] + i[k + 1])) * dt;
    if (k + 1 < first_tail) continue;
    lambda_sum += lambda;
    i_sum += i[k + 1];
    ++count;
  }
  if (count == 0 || !std::isfinite(lambda_sum) || !std::isfinite(i_sum)) return d;  // NaN is never a verdict
  d.lambda_end = lambda_sum / count;
  d.i_end = i_sum / count;
  // The relation of §3 needs 0 < λ < θ6 (below saturation) and a current that drives it.
  if (!(d.i_end > 0.0) || !(d.lambda_end > 0.0) || !(d.lambda_end < theta(6))) return d;
  d.x1 = d.i_end / d.lambda_end - theta(5) / (1.0 - d.lambda_end / theta(6));
  d.gap = (d.x1 - theta(9)) / (theta(8) - theta(9));
  d.known = std::isfinite(d.gap);
  d.closed = d.known && d.gap < options.closed_fraction;
  return d;
}

}  // namespace r2r
