#include "r2r/identify/held_description.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>

namespace r2r {

namespace {

// σ of white noise on a smooth signal from its second differences (6σ²), by their median absolute value.
double robust_noise(const std::vector<double>& x) {
  if (x.size() < 3) return 0.0;
  std::vector<double> d2;
  d2.reserve(x.size() - 2);
  for (std::size_t k = 1; k + 1 < x.size(); ++k) d2.push_back(std::abs(x[k + 1] - 2.0 * x[k] + x[k - 1]));
  const auto m = d2.begin() + static_cast<std::ptrdiff_t>(d2.size() / 2);
  std::nth_element(d2.begin(), m, d2.end());
  return 1.4826 * *m / std::sqrt(6.0);
}

// Least squares of y on the first `columns` columns of a: the fitted values.
Eigen::VectorXd fitted(const Eigen::MatrixXd& a, Eigen::Index columns, const Eigen::VectorXd& y) {
  Eigen::MatrixXd x = a.leftCols(columns);
  // Columns scaled to unit length: the regressors' units differ by orders of magnitude.
  for (Eigen::Index j = 0; j < columns; ++j)
    if (const double n = x.col(j).norm(); n > 0.0) x.col(j) /= n;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(x);
  return x * qr.solve(y);
}

}  // namespace

double open_balance_flux(const Theta& theta) {
  const double q = 2.0 * (-theta(1) * theta(8) - theta(3)) / theta(4);
  return q > 0.0 && std::isfinite(q) ? std::sqrt(q) : std::nan("");
}

HeldComparison compare_held(std::span<const double> u, std::span<const double> i, double R_hat, double f_s,
                            double x3_bal_open, double theta6, double drop, double noise_floor, int hold_from,
                            const HeldDescriptionOptions& options) {
  HeldComparison out;
  const std::size_t n = std::min(u.size(), i.size());
  if (n < 3 || n > static_cast<std::size_t>(std::numeric_limits<int>::max()) || !(R_hat > 0.0 && std::isfinite(R_hat)) || !(f_s > 0.0 && std::isfinite(f_s)) ||
      !(x3_bal_open > 0.0 && std::isfinite(x3_bal_open)) || !(theta6 > 0.0 && std::isfinite(theta6)) ||
      !std::isfinite(drop) || !(noise_floor >= 0.0) || options.order < 1 || options.order > 3)
    return out;
  const double dt = 1.0 / f_s;
  const double lo = options.min_flux_share * x3_bal_open, hi = options.max_flux_share * x3_bal_open;
  // The regressors of every sample from rest (the filters need the whole history), sample k + 1 paired with λ̂
  // at t_{k+1} as the reading model pairs them. The dynamic ones (filtered in the generic description): λ, the
  // saturation term λ/(1 − λ/θ6), its derivative in θ6 (so that an error of the reading model's θ6 is the
  // parametric form's, not a missing dynamic), the voltage u − V_d (the eddy term: i (1 + θ10 R) = g(λ) + θ10 (u −
  // V_d) holds exactly, and u carries none of the current's noise, which λ̇ = u − R̂ i would: with it the filters
  // could predict a coloured noise). The static ones (parametric only, never filtered): a constant and the
  // directions of an error of V_d, which shifts λ by δ t: t and t/(1 − λ/θ6)².
  constexpr int kDynamic = 4, kStatic = 3;
  constexpr int kPasses = 3;
  const int order = options.order;
  const std::array<double, 3> tau_samples{1.5, 6.0, 24.0};
  const std::size_t m = n - 1;
  for (std::size_t k = 0; k < n; ++k)
    if (!std::isfinite(u[k]) || !std::isfinite(i[k])) return out;
  const Eigen::Index parametric = kDynamic + kStatic;
  const Eigen::Index cols = parametric + kDynamic * order;
  std::vector<std::array<double, kDynamic + kStatic>> phi(m);
  std::vector<std::array<double, kDynamic * 3>> filtered(m);
  std::vector<int> segment(m, 0);  // 1: held open, 2: held closed
  // The regressors with the current `ri` in λ (the segments are chosen on the measured current's λ̂).
  auto regressors = [&](const std::vector<double>& ri) {
    double lambda_cmd = 0.0, lambda_sel = 0.0;
    bool rising = true;  // still in the rise from rest (the held-open samples)
    for (std::size_t k = 0; k < m; ++k) {
      // λ at t_{k+1} from the samples up to k.
      const double t = static_cast<double>(k + 1) * dt;
      const double l = lambda_cmd + (u[k] - R_hat * ri[k]) * dt - drop * t;
      lambda_cmd += (u[k] - R_hat * 0.5 * (ri[k] + ri[k + 1])) * dt;
      lambda_sel += (u[k] - R_hat * 0.5 * (i[k] + i[k + 1])) * dt;
      const bool under = l > 0.0 && l < theta6;
      const double x = under ? l / theta6 : 0.0, q = under ? 1.0 / ((1.0 - x) * (1.0 - x)) : 0.0;
      phi[k] = {l, under ? l / (1.0 - x) : 0.0, x * x * q, u[k + 1] - drop, 1.0, t, t * q};
      if (rising && lambda_sel >= hi) rising = false;
      segment[k] = 0;
      if (rising && lambda_sel > lo && i[k + 1] > 0.0 && under) segment[k] = 1;
      if (hold_from >= 0 && static_cast<int>(k) + 1 >= hold_from && under && i[k + 1] > 0.0) segment[k] = 2;
    }
    // Filtered dynamic regressors, each filter from rest.
    std::array<double, kDynamic * 3> state{};
    for (std::size_t k = 0; k < m; ++k) {
      for (int f = 0; f < order; ++f) {
        const double alpha = std::exp(-1.0 / tau_samples[static_cast<std::size_t>(f)]);
        for (int b = 0; b < kDynamic; ++b) {
          double& st = state[static_cast<std::size_t>(f * kDynamic + b)];
          st = alpha * st + (1.0 - alpha) * phi[k][static_cast<std::size_t>(b)];
        }
      }
      filtered[k] = state;
    }
  };
  // One segment's design matrix and target.
  auto design = [&](int which, Eigen::MatrixXd* a, Eigen::VectorXd* y) {
    const auto rows = static_cast<Eigen::Index>(std::count(segment.begin(), segment.end(), which));
    a->resize(rows, cols);
    y->resize(rows);
    Eigen::Index r = 0;
    for (std::size_t k = 0; k < m; ++k) {
      if (segment[k] != which) continue;
      // The parametric model's regressors first (nested), then the filtered ones.
      for (Eigen::Index b = 0; b < parametric; ++b) (*a)(r, b) = phi[k][static_cast<std::size_t>(b)];
      for (int f = 0; f < order; ++f)
        for (int b = 0; b < kDynamic; ++b)
          (*a)(r, parametric + kDynamic * f + b) = filtered[k][static_cast<std::size_t>(f * kDynamic + b)];
      (*y)(r) = i[k + 1];
      ++r;
    }
    return rows;
  };
  // The measured current in λ lets a generic combination of filters pick up the current's own noise (measured on
  // white noise of 1 mA, order 2: F median 5 with it, ~1 with the noise-free current in λ; a coloured noise, a
  // filtered sensor's, far more), so λ is rebuilt kPasses times with the parametric fit's current over the
  // segments (the measured one elsewhere: before a segment its noise is a constant offset of λ there). Three
  // passes: F median 1.1–1.4 under 1 mA in class (tests/identify/held_description_test.cpp).
  std::vector<double> ri(i.begin(), i.begin() + static_cast<std::ptrdiff_t>(n));
  for (int pass = 0; pass < kPasses; ++pass) {
    regressors(ri);
    for (int which : {1, 2}) {
      Eigen::MatrixXd a;
      Eigen::VectorXd y;
      if (design(which, &a, &y) < options.min_samples) continue;
      if (!a.allFinite()) return out;
      const Eigen::VectorXd fit = fitted(a, parametric, y);
      if (!fit.allFinite()) return out;
      Eigen::Index r = 0;
      for (std::size_t k = 0; k < m; ++k)
        if (segment[k] == which) ri[k + 1] = fit(r++);
    }
  }
  regressors(ri);
  double sse_p = 0.0, sse_g = 0.0;
  int rows_total = 0, dof = 0, dof_g_total = 0;
  for (int which : {1, 2}) {
    Eigen::MatrixXd a;
    Eigen::VectorXd y;
    const Eigen::Index rows = design(which, &a, &y);
    if (rows < options.min_samples) continue;
    if (!a.allFinite() || !y.allFinite()) return out;
    const double p = (y - fitted(a, parametric, y)).squaredNorm(), g = (y - fitted(a, cols, y)).squaredNorm();
    const Eigen::Index used = rows;
    if (!std::isfinite(p) || !std::isfinite(g)) return out;
    sse_p += p, sse_g += g;
    rows_total += static_cast<int>(used);
    dof += static_cast<int>(cols - parametric);
    dof_g_total += static_cast<int>(cols);
    (which == 1 ? out.samples_open : out.samples_closed) = static_cast<int>(rows);
    // σ̂ from each segment's own second differences (the segments are not contiguous).
    const std::vector<double> seg_current(y.data(), y.data() + y.size());
    const double s = robust_noise(seg_current);
    out.sigma = std::isfinite(out.sigma) ? std::max(out.sigma, s) : s;
  }
  if (rows_total == 0) return out;
  out.samples = rows_total;
  out.parameters_parametric = static_cast<int>(parametric);
  out.parameters_generic = static_cast<int>(cols);
  out.sse_parametric = sse_p, out.sse_generic = sse_g;
  out.rms_parametric = std::sqrt(sse_p / rows_total);
  out.rms_generic = std::sqrt(sse_g / rows_total);
  // The noise variance from the generic fit's own residual (the nested F test: unbiased where the generic one
  // describes the current, whatever the sensor's noise is), never below the floor's.
  out.sigma_fit = rows_total > dof_g_total ? std::sqrt(sse_g / (rows_total - dof_g_total)) : std::nan("");
  const double s = std::max(std::isfinite(out.sigma_fit) ? out.sigma_fit : 0.0, noise_floor);
  out.F = s > 0.0 ? std::max(0.0, sse_p - sse_g) / (dof * s * s) : std::nan("");
  out.known = std::isfinite(out.F);
  return out;
}

}  // namespace r2r
