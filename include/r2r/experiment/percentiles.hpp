// Percentiles across devices (case study §9): Hyndman–Fan type 7 (linear interpolation between order statistics,
// numpy's default 'linear' method, R's default type 7), with NaN ranked as +∞ so that an operation that has no
// value (no impact, not closed) widens the upper bands instead of vanishing from the sample.
#pragma once

#include <array>
#include <cstddef>
#include <span>
#include <vector>

namespace r2r {

// The five levels reported everywhere: p10, p25, p50, p75, p90.
inline constexpr std::array<double, 5> kPercentileLevels{0.10, 0.25, 0.50, 0.75, 0.90};
using Percentiles = std::array<double, kPercentileLevels.size()>;

// The type-7 quantile of an ascending sample (NaN already replaced by +∞): with h = (n − 1) p and j = ⌊h⌋,
// x_j + (h − j)(x_{j+1} − x_j). An interpolation towards +∞ gives +∞ (never NaN); h − j = 0 gives x_j.
// NaN for an empty sample.
double quantile_type7(std::span<const double> sorted, double p);

// kPercentileLevels of `values` (any order, NaN = +∞). `scratch` is reused between calls, so that a table of
// many columns allocates once. Selection, not a full sort: five nth_element passes over shrinking ranges.
Percentiles percentiles(std::span<const double> values, std::vector<double>* scratch);

}  // namespace r2r
