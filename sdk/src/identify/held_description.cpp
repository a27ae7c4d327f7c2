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

// Least squares of y on the first `columns` columns of a: its residual sum of squares (NaN if not solvable).
double residual(const Eigen::MatrixXd& a, Eigen::Index columns, const Eigen::VectorXd& y) {
  Eigen::MatrixXd x = a.leftCols(columns);
  // Columns scaled to unit length: the regressors' units differ by orders of magnitude.
  for (Eigen::Index j = 0; j < columns; ++j)
    if (const double n = x.col(j).norm(); n > 0.0) x.col(j) /= n;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(x);
  const Eigen::VectorXd e = y - x * qr.solve(y);
  const double sse = e.squaredNorm();
  return std::isfinite(sse) ? sse : std::nan("");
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
  // at t_{k+1} as the reading model pairs them: λ, the saturation term, its derivative in θ6 (so that an error
  // of the reading model's θ6 is the parametric form's, not a missing dynamic), λ̇.
  constexpr int kBase = 4;
  const int order = options.order;
  const std::array<double, 3> tau_samples{1.5, 6.0, 24.0};
  const std::size_t m = n - 1;
  std::vector<std::array<double, kBase>> phi(m);
  std::vector<int> segment(m, 0);  // 1: held open, 2: held closed
  double lambda_cmd = 0.0;
  bool rising = true;  // still in the rise from rest (the held-open samples)
  for (std::size_t k = 0; k + 1 < n; ++k) {
    if (!std::isfinite(u[k]) || !std::isfinite(u[k + 1]) || !std::isfinite(i[k]) || !std::isfinite(i[k + 1]))
      return out;
    // λ at t_{k+1} from the samples up to k only: a regressor that carried i_{k+1} (as the trapezoid does) would
    // let the generic combination of filters recover the target's own noise.
    const double l = lambda_cmd + (u[k] - R_hat * i[k]) * dt - drop * static_cast<double>(k + 1) * dt;
    lambda_cmd += (u[k] - R_hat * 0.5 * (i[k] + i[k + 1])) * dt;
    const bool under = l > 0.0 && l < theta6;
    const double x = under ? l / theta6 : 0.0;
    phi[k] = {l, under ? l / (1.0 - x) : 0.0, under ? x * x / ((1.0 - x) * (1.0 - x)) : 0.0,
              u[k + 1] - drop - R_hat * i[k]};
    if (rising && lambda_cmd >= hi) rising = false;
    if (rising && lambda_cmd > lo && i[k + 1] > 0.0 && under) segment[k] = 1;
    if (hold_from >= 0 && static_cast<int>(k) + 1 >= hold_from && under && i[k + 1] > 0.0) segment[k] = 2;
  }
  const Eigen::Index cols = kBase * (order + 1) + 1;
  // Filtered regressors, each filter from rest.
  std::vector<std::array<double, kBase * 3>> filtered(m);
  std::array<double, kBase * 3> state{};
  for (std::size_t k = 0; k < m; ++k) {
    for (int f = 0; f < order; ++f) {
      const double alpha = std::exp(-1.0 / tau_samples[static_cast<std::size_t>(f)]);
      for (int b = 0; b < kBase; ++b) {
        double& st = state[static_cast<std::size_t>(f * kBase + b)];
        st = alpha * st + (1.0 - alpha) * phi[k][static_cast<std::size_t>(b)];
      }
    }
    filtered[k] = state;
  }
  std::vector<double> held_current;
  double sse_p = 0.0, sse_g = 0.0;
  int rows_total = 0, dof = 0;
  for (int which : {1, 2}) {
    const auto rows = static_cast<Eigen::Index>(std::count(segment.begin(), segment.end(), which));
    if (rows < options.min_samples) continue;
    Eigen::MatrixXd a(rows, cols);
    Eigen::VectorXd y(rows);
    Eigen::Index r = 0;
    std::vector<double> seg_current;
    for (std::size_t k = 0; k < m; ++k) {
      if (segment[k] != which) continue;
      // Columns 0..3: the parametric model's regressors (nested first), then the filtered ones, a constant.
      for (int b = 0; b < kBase; ++b) a(r, b) = phi[k][static_cast<std::size_t>(b)];
      for (int f = 0; f < order; ++f)
        for (int b = 0; b < kBase; ++b)
          a(r, kBase * (f + 1) + b) = filtered[k][static_cast<std::size_t>(f * kBase + b)];
      a(r, cols - 1) = 1.0;
      y(r) = i[k + 1];
      seg_current.push_back(i[k + 1]);
      ++r;
    }
    if (!a.allFinite() || !y.allFinite()) return out;
    const double p = residual(a, kBase, y), g = residual(a, cols, y);
    if (!std::isfinite(p) || !std::isfinite(g)) return out;
    sse_p += p, sse_g += g;
    rows_total += static_cast<int>(rows);
    dof += static_cast<int>(cols - kBase);
    (which == 1 ? out.samples_open : out.samples_closed) = static_cast<int>(rows);
    // σ̂ from each segment's own second differences (the segments are not contiguous).
    const double s = robust_noise(seg_current);
    out.sigma = std::isfinite(out.sigma) ? std::max(out.sigma, s) : s;
  }
  if (rows_total == 0) return out;
  out.samples = rows_total;
  out.parameters_parametric = kBase;
  out.parameters_generic = kBase + dof;
  out.sse_parametric = sse_p, out.sse_generic = sse_g;
  out.rms_parametric = std::sqrt(sse_p / rows_total);
  out.rms_generic = std::sqrt(sse_g / rows_total);
  const double s = std::max(out.sigma, noise_floor);
  out.F = s > 0.0 ? std::max(0.0, sse_p - sse_g) / (dof * s * s) : std::nan("");
  out.known = std::isfinite(out.F);
  return out;
}

}  // namespace r2r
