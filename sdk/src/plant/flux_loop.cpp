#include "r2r/plant/flux_loop.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "../config/problems.hpp"

namespace r2r {

const char* to_string(Actuation a) { return a == Actuation::flux ? "flux" : "voltage"; }

bool parse_actuation(const std::string& s, Actuation* out) {
  if (s == "voltage") return *out = Actuation::voltage, true;
  if (s == "flux") return *out = Actuation::flux, true;
  return false;
}

std::string FluxLoopOptions::validate(double dt) const {
  using config_detail::format_number;
  config_detail::Problems p;
  // e_{k+1} = (1 − h K_p) e_k − h² K_i Σ e: the characteristic polynomial z² + (h K_p + h² K_i − 2) z + 1 − h K_p
  // has its roots inside the unit circle for 0 ≤ h K_p < 2 and 0 ≤ h² K_i < 4 − 2 h K_p (Jury). Beyond h K_p = 1
  // the error changes sign every sample: no driver designer would choose it, so it is refused.
  if (p.non_negative("kp", kp, "1/s") && kp * dt > 1.0)
    p.add("kp", "K_p / f_s must be at most 1 (the error would overshoot every sample), got K_p = " +
                    format_number(kp) + " 1/s at f_s = " + format_number(1.0 / dt) + " Hz");
  if (p.non_negative("ki", ki, "1/s^2") && kp * dt <= 1.0 && !(ki * dt * dt < 4.0 - 2.0 * kp * dt))
    p.add("ki", "K_i / f_s^2 must be below 4 - 2 K_p / f_s = " + format_number(4.0 - 2.0 * kp * dt) +
                    " (the discrete loop's stability limit), got " + format_number(ki * dt * dt));
  return p.str();
}

double interval_mean(const AppliedVoltage& a, double t0, double h) {
  if (a.inv_tau == 0.0) return a.target;
  // x(s) = target + c e^{−s/τ} (s = t − a.t0) is monotone, so clipping to [u_min, u_max] cuts it into at most
  // three pieces: integrate each in closed form.
  const double tau = 1.0 / a.inv_tau;
  const double c = a.offset * std::exp(-(t0 - a.t0) * a.inv_tau);  // the offset at t0
  const auto crossing = [&](double level) {  // s in (0, h) where x = level, else h
    const double r = (level - a.target) / c;
    if (!(r > 0.0 && r < 1.0)) return h;
    return std::min(h, -tau * std::log(r));
  };
  std::array<double, 4> cuts{0.0, h, h, h};
  if (c != 0.0) cuts = {0.0, crossing(a.u_min), crossing(a.u_max), h};
  std::sort(cuts.begin(), cuts.end());
  double sum = 0.0;
  for (std::size_t j = 0; j + 1 < cuts.size(); ++j) {
    const double s0 = cuts[j], s1 = cuts[j + 1];
    if (s1 <= s0) continue;
    const double mid = a.target + c * std::exp(-0.5 * (s0 + s1) * a.inv_tau);
    if (mid >= a.u_max) {
      sum += a.u_max * (s1 - s0);
    } else if (mid <= a.u_min) {
      sum += a.u_min * (s1 - s0);
    } else {
      sum += a.target * (s1 - s0) + c * tau * (std::exp(-s0 * a.inv_tau) - std::exp(-s1 * a.inv_tau));
    }
  }
  return sum / h;
}

}  // namespace r2r
