#include "r2r/control/smoothstep.hpp"

#include <algorithm>
#include <cmath>

namespace r2r {

std::array<double, 4> smoothstep(double tau) {
  const double t = std::clamp(tau, 0.0, 1.0);
  const double t2 = t * t, t3 = t2 * t, t4 = t3 * t;
  // s = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ in Horner form, then its derivatives.
  const double s = t4 * (35.0 + t * (-84.0 + t * (70.0 - 20.0 * t)));
  const double ds = t3 * (140.0 + t * (-420.0 + t * (420.0 - 140.0 * t)));
  const double d2s = t2 * (420.0 + t * (-1680.0 + t * (2100.0 - 840.0 * t)));
  const double d3s = t * (840.0 + t * (-5040.0 + t * (8400.0 - 4200.0 * t)));
  return {s, ds, d2s, d3s};
}

double smoothstep_inverse(double level) {
  // s is strictly increasing on (0, 1): bisection to machine precision, then it is exact to ~1e-16 in τ.
  double lo = 0.0, hi = 1.0;
  for (int it = 0; it < 200 && hi - lo > 1e-16; ++it) {
    const double mid = 0.5 * (lo + hi);
    (smoothstep(mid)[0] < level ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace r2r
