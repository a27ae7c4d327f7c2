#include "r2r/identify/reading_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>

namespace r2r {

namespace {

double median(std::vector<double> v) {
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  if (v.size() % 2 == 1) return v[m];
  const double hi = v[m];
  return 0.5 * (*std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m)) + hi);
}

}  // namespace

ReadingModel::ReadingModel(const Theta& nominal, const ReadingModelOptions& options)
    : options_(options), theta_(nominal), nominal6_(nominal(6)) {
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
  std::vector<double> t, lam_cmd, cur, cur_prev, u_next;
  double lambda = 0.0;  // at rest before the profile: no flux
  // λ̂ as the closed detector integrates it (the current linear between samples); sample k+1 pairs with λ̂ at
  // t_{k+1}. Only the rise from rest counts: once λ̂ has passed the held-open bound the armature may move.
  for (std::size_t k = 0; k + 2 < n; ++k) {
    if (!std::isfinite(u[k]) || !std::isfinite(i[k]) || !std::isfinite(i[k + 1]) || !std::isfinite(u[k + 1]))
      return false;
    lambda += (u[k] - R_hat * 0.5 * (i[k] + i[k + 1])) * dt;
    if (lambda >= hi) break;
    if (lambda <= lo || !(i[k + 1] > 0.0)) continue;
    t.push_back(static_cast<double>(k + 1) * dt);
    lam_cmd.push_back(lambda);
    cur.push_back(i[k + 1]);
    cur_prev.push_back(i[k]);
    u_next.push_back(u[k + 1]);
  }
  if (static_cast<int>(t.size()) < options_.min_samples) return false;
  // There, with the drop V_d: λ = λ̂ − V_d t and i = λ (θ8 + θ5/(1 − λ/θ6)) + θ10 λ̇, λ̇ = u − V_d − R̂ i (the
  // extended model's eddy share, the sample taken just after its voltage is applied; λ̇ from the previous sample's
  // current, whose noise is not the target's). For given (V_d, θ6) it is
  // linear in (θ8, θ5, θ10): least squares on the current; θ6 and V_d by nested golden sections on the residual.
  struct Fit {
    double theta8 = 0, theta5 = 0, theta10 = 0, theta6 = 0, drop = 0, sse = std::numeric_limits<double>::infinity();
  };
  auto fit = [&](double drop, double theta6) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    Fit f;
    f.drop = drop, f.theta6 = theta6;
    for (std::size_t k = 0; k < t.size(); ++k) {
      const double l = lam_cmd[k] - drop * t[k];
      if (!(l > 0.0) || !(l < theta6)) return f;
      const Eigen::Vector3d r(l, l / (1.0 - l / theta6), u_next[k] - drop - R_hat * cur_prev[k]);
      A += r * r.transpose();
      b += r * cur[k];
    }
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
    if (ldlt.info() != Eigen::Success) return f;
    const Eigen::Vector3d x = ldlt.solve(b);
    f.theta8 = x(0), f.theta5 = x(1), f.theta10 = x(2), f.sse = 0.0;
    for (std::size_t k = 0; k < t.size(); ++k) {
      const double l = lam_cmd[k] - drop * t[k];
      const double e = cur[k] - l * (x(0) + x(1) / (1.0 - l / theta6)) - x(2) * (u_next[k] - drop - R_hat * cur_prev[k]);
      f.sse += e * e;
    }
    return f;
  };
  auto golden = [](double a, double b, auto&& cost, double tol) {
    const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
    double c = b - phi * (b - a), d = a + phi * (b - a);
    auto fc = cost(c), fd = cost(d);
    while (b - a > tol) {
      if (fc.sse < fd.sse) {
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
    return golden(a6, b6, [&](double theta6) { return fit(drop, theta6); }, 1e-6 * nominal6_);
  };
  auto usable = [&](const Fit& f) {
    // An estimate outside physics (or at the edge of a search, where the data did not decide) is none.
    const double edge = 1e-3 * nominal6_;
    return std::isfinite(f.sse) && std::isfinite(f.theta8) && f.theta8 > theta_(9) && f.theta5 > 0.0 &&
           f.theta10 >= -1e-3 && f.theta6 > a6 + edge && f.theta6 < b6 - edge &&
           std::abs(f.drop) < options_.max_drop - 1e-3;
  };
  Fit best = golden(-options_.max_drop, options_.max_drop, best_theta6, 1e-4);
  // Noise can leave the drop undecided within one operation: the fit without it then.
  if (!usable(best)) best = best_theta6(0.0);
  last_ = best.theta8;
  residual_rms_ = std::sqrt(best.sse / static_cast<double>(t.size()));
  if (!usable(best)) return false;
  const double theta6 = best.theta6;
  estimates_.push_back({best.theta8, best.theta5, theta6, best.drop});
  while (static_cast<int>(estimates_.size()) > options_.history) estimates_.pop_front();
  auto med = [&](int which) {
    std::vector<double> v;
    for (const auto& e : estimates_) v.push_back(e[static_cast<std::size_t>(which)]);
    return median(std::move(v));
  };
  theta_(8) = med(0), theta_(5) = med(1), theta_(6) = med(2);
  drop_ = med(3);
  return true;
}

}  // namespace r2r
