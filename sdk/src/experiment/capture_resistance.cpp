#include "r2r/experiment/capture_resistance.hpp"

#include <algorithm>
#include <cmath>

namespace r2r {

CaptureResistance capture_resistance(std::span<const double> u, std::span<const double> i, double f_s,
                                     const CaptureResistanceOptions& o) {
  CaptureResistance out;
  const std::size_t n = std::min(u.size(), i.size());
  if (n < 12 || !(f_s > 0.0)) return out.why_not = "no window", out;
  const double u_hold = u[n - 1];
  if (!(std::isfinite(u_hold) && u_hold > 0.0)) return out.why_not = "no positive hold voltage", out;
  // The tail held at u_hold (a precomputed hold repeats one value; a loop's output does not).
  const double tol = 1e-9 * std::fabs(u_hold);
  std::size_t tail = 0;
  while (tail < n && std::fabs(u[n - 1 - tail] - u_hold) <= tol) ++tail;
  out.tail = static_cast<int>(tail);
  const auto m = static_cast<std::size_t>(
      std::min<double>(static_cast<double>(tail / 4), std::floor(o.max_block_s * f_s)));
  if (m < 4 || static_cast<double>(m) < o.min_block_s * f_s)
    return out.why_not = "the voltage is not held long enough at the end of the window", out;
  const std::size_t start = n - 4 * m;
  double b[4] = {0, 0, 0, 0};
  for (std::size_t k = 0; k < 4 * m; ++k) {
    const double x = i[start + k];
    if (!std::isfinite(x)) return out.why_not = "a non-finite sample", out;
    b[k / m] += x;
  }
  for (double& x : b) x /= static_cast<double>(m);
  // The sensor's noise from the second differences of the tail (a smooth decay has next to none): σ of one sample
  // is rms(Δ²i)/√6, of a block mean σ/√m, of a difference of two block means √2 σ/√m.
  double s2 = 0.0;
  for (std::size_t k = start + 1; k + 1 < n; ++k) {
    const double d = i[k + 1] - 2.0 * i[k] + i[k - 1];
    s2 += d * d;
  }
  const double sigma = std::sqrt(s2 / static_cast<double>(4 * m - 2) / 6.0);
  const double sigma_d = std::sqrt(2.0 / static_cast<double>(m)) * sigma;  // of a difference of block means
  const double noise_floor = o.noise_sigmas * sigma_d + 1e-12 * std::fabs(b[3]);
  const double d[3] = {b[1] - b[0], b[2] - b[1], b[3] - b[2]};
  // Aitken's extrapolation from blocks j, j+1, j+2 (j = 0, 1): the same i_∞ for a first-order decay.
  double extrapolated[2], ratio[2];
  bool decays[2];
  for (int j = 0; j < 2; ++j) {
    ratio[j] = d[j] != 0.0 ? d[j + 1] / d[j] : 0.0;
    decays[j] = std::fabs(d[j]) > noise_floor && ratio[j] > 0.0 && ratio[j] <= o.r_max;
    extrapolated[j] = decays[j] ? b[j + 2] + d[j + 1] * ratio[j] / (1.0 - ratio[j]) : b[j + 2];
  }
  double i_inf, spread;
  if (std::fabs(d[1]) <= noise_floor && std::fabs(d[2]) <= noise_floor &&
      (std::fabs(d[0]) <= noise_floor || decays[0])) {
    // Settled within the noise (or a fast decay that ended before the last two blocks).
    i_inf = b[3];
    spread = noise_floor + std::fabs(extrapolated[0] - b[3]);
    out.settled = true;
  } else if (decays[0] && decays[1]) {
    // Settling: both extrapolations must agree (they do not when the armature moves: its motion's EMF is no
    // first-order decay); the noise through the extrapolation grows as 1/(1 − r).
    i_inf = extrapolated[1];
    spread = noise_floor / (1.0 - ratio[1]) + std::fabs(extrapolated[1] - extrapolated[0]);
  } else if (std::fabs(d[2]) <= o.near_settled * std::fabs(b[3]) && std::fabs(d[1]) <= o.near_settled * std::fabs(b[3])) {
    // Nearly settled, but not as one decay (a slow creep, a ripple): what a decay with r ≤ r_max could still
    // move after the last block bounds the error.
    i_inf = b[3];
    spread = noise_floor + std::max(std::fabs(d[1]), std::fabs(d[2])) * o.r_max / (1.0 - o.r_max);
    out.settled = true;
  } else {
    return out.why_not = "the current does not settle as a first-order decay", out;
  }
  if (spread > o.max_spread * std::fabs(i_inf))
    return out.why_not = "the current's decay is not first order (its extrapolations disagree)", out;
  if (!(i_inf > 0.0)) return out.why_not = "no positive settled current", out;
  out.known = true;
  out.i_inf = i_inf;
  out.R = u_hold / i_inf;
  out.uncertainty = spread / i_inf;
  return out;
}

}  // namespace r2r
