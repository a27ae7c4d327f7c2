#include "r2r/control/closed_detector.hpp"

#include <algorithm>
#include <cmath>

namespace r2r {

double held_flux(double i, double x1, const Theta& theta) {
  // The held current is increasing in x3 on (0, θ6) (x1 > 0, θ5 ≥ 0) from 0 to +∞: bisection to round-off.
  double lo = 0.0, hi = theta(6);
  for (int it = 0; it < 200 && hi - lo > 1e-15 * theta(6); ++it) {
    const double mid = 0.5 * (lo + hi);
    const double current = mid * (x1 + theta(5) / (1.0 - mid / theta(6)));
    (current < i ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

ClosedDetection detect_closed(std::span<const double> u, std::span<const double> i, double R_hat, double f_s,
                              const Theta& theta, int tail) {
  ClosedDetection d;
  const std::size_t n = std::min(u.size(), i.size());
  if (n < 2 || tail < 1 || !(R_hat > 0.0) || !(f_s > 0.0) || !(theta(6) > 0.0) || !(theta(9) > 0.0) ||
      !(theta(8) > theta(9)) || !(theta(5) >= 0.0))
    return d;
  const std::size_t first_tail = n - std::min<std::size_t>(n - 1, static_cast<std::size_t>(tail));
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
  const double i_end = i_sum / count;
  if (!(i_end > 0.0) || !(d.lambda_end > 0.0)) return d;
  d.lambda_closed = held_flux(i_end, theta(9), theta);
  d.lambda_open = held_flux(i_end, theta(8), theta);
  d.position = (d.lambda_end - d.lambda_open) / (d.lambda_closed - d.lambda_open);
  d.known = std::isfinite(d.position);
  d.closed = d.known && d.position > 0.5;
  return d;
}

}  // namespace r2r
