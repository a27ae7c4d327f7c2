#include "r2r/experiment/percentiles.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace r2r {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// x_lo + frac (x_hi − x_lo), with the +∞ cases spelled out (∞ − ∞ would be NaN).
double interpolate(double x_lo, double x_hi, double frac) {
  if (frac == 0.0) return x_lo;
  if (x_hi == kInf) return kInf;
  return x_lo + frac * (x_hi - x_lo);
}

}  // namespace

double quantile_type7(std::span<const double> sorted, double p) {
  const std::size_t n = sorted.size();
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  const double h = static_cast<double>(n - 1) * p;
  const auto j = static_cast<std::size_t>(std::floor(h));
  if (j + 1 >= n) return sorted[n - 1];
  return interpolate(sorted[j], sorted[j + 1], h - static_cast<double>(j));
}

Percentiles percentiles(std::span<const double> values, std::vector<double>* scratch) {
  Percentiles out;
  const std::size_t n = values.size();
  if (n == 0) {
    out.fill(std::numeric_limits<double>::quiet_NaN());
    return out;
  }
  std::vector<double>& v = *scratch;
  v.assign(values.begin(), values.end());
  for (double& x : v)
    if (std::isnan(x)) x = kInf;
  // The levels ascend, so after selecting order statistic j every later one lies in [j, n): each pass works on
  // what is left. The values selected are order statistics, hence independent of the input order.
  std::size_t start = 0;
  for (std::size_t l = 0; l < kPercentileLevels.size(); ++l) {
    const double h = static_cast<double>(n - 1) * kPercentileLevels[l];
    const auto j = static_cast<std::size_t>(std::floor(h));
    std::nth_element(v.begin() + static_cast<std::ptrdiff_t>(start), v.begin() + static_cast<std::ptrdiff_t>(j),
                     v.end());
    start = j;
    const double x_lo = v[j];
    if (j + 1 >= n) {
      out[l] = x_lo;
      continue;
    }
    const double x_hi = *std::min_element(v.begin() + static_cast<std::ptrdiff_t>(j + 1), v.end());
    out[l] = interpolate(x_lo, x_hi, h - static_cast<double>(j));
  }
  return out;
}

}  // namespace r2r
