#include "r2r/identify/reading_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>

#include "../median.hpp"

namespace r2r {

namespace {

// The white noise σ of a smooth sampled signal, A: from its second differences (6σ² for white noise; the coil's
// own curvature at 100 kHz is ~1e-5 of the current's scale per sample²), by their median absolute value (a
// robust scale: a step or an impact among the samples does not move it).
double noise_of(const std::vector<double>& x) {
  if (x.size() < 3) return 0.0;
  std::vector<double> d2;
  d2.reserve(x.size() - 2);
  for (std::size_t k = 1; k + 1 < x.size(); ++k) d2.push_back(std::abs(x[k + 1] - 2.0 * x[k] + x[k - 1]));
  return 1.4826 * median(std::move(d2)) / std::sqrt(6.0);
}

// R̂/u_hold: what a drop of 1 V adds to the R̂ a driver forms with its command u_hold (the profile's last
// sample) after the hold, Ω/V; 0 without a positive hold voltage (nothing absorbed).
double absorbed_per_volt(std::span<const double> u, double R_hat) {
  return !u.empty() && u.back() > 0.0 && std::isfinite(u.back()) ? R_hat / u.back() : 0.0;
}

}  // namespace

ReadingModel::ReadingModel(const Theta& nominal, const ReadingModelOptions& options)
    : options_(options), theta_(nominal), nominal5_(nominal(5)), nominal6_(nominal(6)) {
  // §5: the open stop's balance flux, where ½ θ4 x3² meets the spring's preload.
  const double q = 2.0 * (-nominal(1) * nominal(8) - nominal(3)) / nominal(4);
  x3_bal_open_ = q > 0.0 ? std::sqrt(q) : std::nan("");
}

bool ReadingModel::identify(std::span<const double> u, std::span<const double> i, double R_hat, double f_s) {
  const std::size_t n = std::min(u.size(), i.size());
  if (n < 2 || !(R_hat > 0.0) || !std::isfinite(R_hat) || !(f_s > 0.0) || !std::isfinite(x3_bal_open_)) return false;
  const double lo = options_.min_flux_share * x3_bal_open_, hi = options_.max_flux_share * x3_bal_open_;
  const double dt = 1.0 / f_s;
  // The samples of the rise from rest, with λ̂ from the command (the drop V_d is not in it yet).
  std::vector<double> t, lam_cmd, charge, cur, cur_prev, u_next;
  double lambda = 0.0;  // at rest before the profile: no flux
  double q = 0.0;       // ∫ i dt, the same quadrature, A·s
  // λ̂ as the closed detector integrates it (the current linear between samples); sample k+1 pairs with λ̂ at
  // t_{k+1}. Only the rise from rest counts: once λ̂ has passed the held-open bound the armature may move.
  for (std::size_t k = 0; k + 2 < n; ++k) {
    if (!std::isfinite(u[k]) || !std::isfinite(i[k]) || !std::isfinite(i[k + 1]) || !std::isfinite(u[k + 1]))
      return false;
    lambda += (u[k] - R_hat * 0.5 * (i[k] + i[k + 1])) * dt;
    q += 0.5 * (i[k] + i[k + 1]) * dt;
    if (lambda >= hi) break;
    if (lambda <= lo || !(i[k + 1] > 0.0)) continue;
    t.push_back(static_cast<double>(k + 1) * dt);
    lam_cmd.push_back(lambda);
    charge.push_back(q);
    cur.push_back(i[k + 1]);
    cur_prev.push_back(i[k]);
    u_next.push_back(u[k + 1]);
  }
  if (static_cast<int>(t.size()) < options_.min_samples) return false;
  sigma_ = noise_of(cur);
  // The priors' weights (see below), none in the first pass.
  double w5 = 0.0, w6 = 0.0, wd = 0.0;
  // A driver forms R̂ with its command (u_hold / i_ss after the hold, §5), so under a drop V_d the R̂ it reports
  // is R u_hold/(u_hold − V_d): the coil's R is R̂ (1 − V_d/u_hold), and λ = λ̂ − V_d t + V_d (R̂/u_hold) ∫ i dt.
  const double absorbed = absorbed_per_volt(u, R_hat);
  // There, with the drop V_d: λ as above and i = λ (θ8 + θ5/(1 − λ/θ6)) + θ10 λ̇, λ̇ = u − V_d − R i (the
  // extended model's eddy share, the sample taken just after its voltage is applied; λ̇ from the previous sample's
  // current, whose noise is not the target's). For given (V_d, θ6) it is
  // linear in (θ8, θ5, θ10): least squares on the current; θ6 and V_d by nested golden sections on the residual
  // (each with its prior's term).
  struct Fit {
    double theta8 = 0, theta5 = 0, theta10 = 0, theta6 = 0, drop = 0;
    double sse = std::numeric_limits<double>::infinity();   // the current's residual, A²
    double cost = std::numeric_limits<double>::infinity();  // with the priors' terms: what the searches minimise
  };
  auto fit = [&](double drop, double theta6) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    Fit f;
    f.drop = drop, f.theta6 = theta6;
    const double R = R_hat - drop * absorbed;
    for (std::size_t k = 0; k < t.size(); ++k) {
      const double l = lam_cmd[k] - drop * t[k] + drop * absorbed * charge[k];
      if (!(l > 0.0) || !(l < theta6)) return f;
      const Eigen::Vector3d r(l, l / (1.0 - l / theta6), u_next[k] - drop - R * cur_prev[k]);
      A += r * r.transpose();
      b += r * cur[k];
    }
    A(1, 1) += w5;
    b(1) += w5 * nominal5_;
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
    if (ldlt.info() != Eigen::Success) return f;
    const Eigen::Vector3d x = ldlt.solve(b);
    f.theta8 = x(0), f.theta5 = x(1), f.theta10 = x(2), f.sse = 0.0;
    for (std::size_t k = 0; k < t.size(); ++k) {
      const double l = lam_cmd[k] - drop * t[k] + drop * absorbed * charge[k];
      const double e = cur[k] - l * (x(0) + x(1) / (1.0 - l / theta6)) - x(2) * (u_next[k] - drop - R * cur_prev[k]);
      f.sse += e * e;
    }
    f.cost = f.sse + w5 * std::pow(x(1) - nominal5_, 2) + w6 * std::pow(theta6 - nominal6_, 2) + wd * drop * drop;
    return f;
  };
  auto golden = [](double a, double b, auto&& cost, double tol) {
    const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
    double c = b - phi * (b - a), d = a + phi * (b - a);
    auto fc = cost(c), fd = cost(d);
    while (b - a > tol) {
      if (fc.cost < fd.cost) {
        b = d, d = c, fd = fc, c = b - phi * (b - a), fc = cost(c);
      } else {
        a = c, c = d, fc = fd, d = a + phi * (b - a), fd = cost(d);
      }
    }
    return cost(0.5 * (a + b));
  };
  const double lam_max = *std::max_element(lam_cmd.begin(), lam_cmd.end());
  const double a6 = std::max(0.5 * nominal6_, 1.05 * lam_max), b6 = 2.0 * nominal6_;
  auto best_theta6 = [&](double drop) {
    return golden(a6, b6, [&](double theta6) { return fit(drop, theta6); }, 1e-4 * nominal6_);
  };
  auto usable = [&](const Fit& f) {
    // An estimate outside physics (or at the edge of a search, where the data did not decide) is none.
    const double edge = 1e-3 * nominal6_;
    return std::isfinite(f.sse) && std::isfinite(f.theta8) && f.theta8 > theta_(9) && f.theta5 > 0.0 &&
           f.theta10 >= -1e-3 && f.theta6 > a6 + edge && f.theta6 < b6 - edge &&
           (f.drop == 0.0 || std::abs(f.drop) < options_.max_drop - 1e-3);
  };
  auto search = [&] {
    if (!(options_.max_drop > 0.0)) return best_theta6(0.0);
    Fit f = golden(-options_.max_drop, options_.max_drop, best_theta6, 1e-3);
    // Noise can leave the drop undecided within one operation: the fit without it then.
    return usable(f) ? f : best_theta6(0.0);
  };
  Fit best = search();
  // Priors where one operation's samples do not decide (under noise): θ5 and θ6 within prior_spread of θ_nom, the
  // drop within prior_drop of none, weighted by the noise variance (least squares with a Gaussian prior: a MAP
  // estimate). The noise is the smaller of σ̂ and the first fit's residual, so that on a quiet sensor (residual
  // ~1e-7 A, the integrator's; σ̂ there reads the profile's own curvature, ~1e-5 A) the fit stays as it was.
  const double noise = std::min(sigma_, std::sqrt(best.sse / static_cast<double>(t.size())));
  if (noise > options_.prior_noise) {
    w5 = noise * noise / std::pow(options_.prior_spread * nominal5_, 2);
    w6 = noise * noise / std::pow(options_.prior_spread * nominal6_, 2);
    wd = noise * noise / std::pow(options_.prior_drop, 2);
    best = search();
  }
  last_ = best.theta8;
  residual_rms_ = std::sqrt(best.sse / static_cast<double>(t.size()));
  if (!usable(best)) return false;
  const double theta6 = best.theta6;
  estimates_.push_back({best.theta8, best.theta5, theta6, best.drop, best.theta10});
  while (static_cast<int>(estimates_.size()) > options_.history) estimates_.pop_front();
  auto med = [&](int which) {
    std::vector<double> v;
    for (const auto& e : estimates_) v.push_back(e[static_cast<std::size_t>(which)]);
    return median(std::move(v));
  };
  theta_(8) = med(0), theta_(5) = med(1), theta_(6) = med(2);
  drop_ = med(3);
  theta10_ = med(4);
  return true;
}

double ReadingModel::theta10_spread() const {
  if (estimates_.size() < 3) return 0.0;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& e : estimates_) lo = std::min(lo, e[4]), hi = std::max(hi, e[4]);
  return 0.5 * (hi - lo);
}

std::array<double, 3> ReadingModel::spread() const {
  std::array<double, 3> half{0.0, 0.0, 0.0};
  const std::array<int, 3> column{1, 2, 0};  // θ5, θ6, θ8 in estimates_
  const bool noisy = sigma_ > options_.prior_noise && residual_rms_ > options_.prior_noise;
  if (estimates_.size() >= 3) {
    const std::array<double, 3> nominal{nominal5_, nominal6_, theta_(8)};
    for (std::size_t j = 0; j < 3; ++j) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const auto& e : estimates_) {
        lo = std::min(lo, e[static_cast<std::size_t>(column[j])]);
        hi = std::max(hi, e[static_cast<std::size_t>(column[j])]);
      }
      // Under noise the estimates are biased too (the noise enters the regressors through λ̂ and λ̇), which
      // their scatter does not show: never less than noisy_spread.
      half[j] = std::max(0.5 * (hi - lo), noisy ? options_.noisy_spread * nominal[j] : 0.0);
    }
  } else if (noisy) {
    half = {options_.prior_spread * nominal5_, options_.prior_spread * nominal6_, options_.prior_spread * theta_(8)};
  }
  return half;
}

ClosedDetection ReadingModel::read(std::span<const double> u, std::span<const double> i, double R_hat, double f_s,
                                   const ClosedDetectorOptions& options) const {
  if (!trusted()) return {};
  // A searched drop (max_drop > 0) is applied as identify() fitted it: the coil received the command less V_d,
  // and R̂, formed with the command, holds the drop at the hold current. A drop fitted and not applied here read
  // unclosed armatures as closed (λ̂ driven into saturation: the robustness sweep's drop cell).
  std::span<const double> coil = u;
  double R = R_hat;
  if (drop_ != 0.0) {
    u_coil_.assign(u.begin(), u.end());
    for (double& v : u_coil_) v -= drop_;
    coil = u_coil_;
    R = R_hat - drop_ * absorbed_per_volt(u, R_hat);
  }
  ClosedDetection d = detect_closed(coil, i, R, f_s, theta_, options);
  if (!d.known) return d;
  if (!(d.gap >= -options_.outside && d.gap <= 1.0 + options_.outside)) {
    d.known = false;
    d.closed = false;
    return d;
  }
  const std::array<double, 3> h = spread();
  for (int corner = 0; corner < 8; ++corner) {
    const double t5 = theta_(5) + ((corner & 1) ? h[0] : -h[0]);
    const double t6 = theta_(6) + ((corner & 2) ? h[1] : -h[1]);
    const double t8 = theta_(8) + ((corner & 4) ? h[2] : -h[2]);
    // The detector's relation of §3 at that θ: it needs λ below saturation and a stroke.
    const bool defined = t5 >= 0.0 && d.lambda_end < t6 && t8 > theta_(9);
    const double gap = defined ? (d.x1 + theta_(5) / (1.0 - d.lambda_end / theta_(6)) -
                                  t5 / (1.0 - d.lambda_end / t6) - theta_(9)) / (t8 - theta_(9))
                               : std::nan("");
    if (!std::isfinite(gap) || (gap < options.closed_fraction) != d.closed) {
      d.known = false;
      d.closed = false;
      return d;
    }
  }
  return d;
}

}  // namespace r2r
