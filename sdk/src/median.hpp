// The median of a few values (the reading model's estimates, the consistency verdict's window), by partial sort:
// the middle one, or the mean of the two middle ones. Not for an empty list.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace r2r {

inline double median(std::vector<double> v) {
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  if (v.size() % 2 == 1) return v[m];
  const double hi = v[m];
  return 0.5 * (*std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m)) + hi);
}

}  // namespace r2r
