// The costs of §6 that strategies minimise. Header-only: plugins use them without linking anything else.
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>

namespace r2r {

// J_IM = Σ_k (i_k − ŷ2,k)² / f_s, A²·s. NaN in either input gives +∞ (ranks worst), never NaN.
inline double cost_im(const double* i, const double* y2_hat, std::size_t n, double f_s) {
  double sum = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double e = i[k] - y2_hat[k];
    sum += e * e;
  }
  const double J = sum / f_s;
  return std::isfinite(J) ? J : std::numeric_limits<double>::infinity();
}

// J_DM = v_c (largest impact speed) or the first-impact speed, m/s; +∞ when not measured (NaN).
inline double cost_dm(double v_c, double v_c_first, bool use_first) {
  const double v = use_first ? v_c_first : v_c;
  return std::isfinite(v) ? v : std::numeric_limits<double>::infinity();
}

}  // namespace r2r
