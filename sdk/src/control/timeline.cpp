#include "r2r/control/timeline.hpp"

#include <cmath>

namespace r2r {

int Timeline::samples() const { return static_cast<int>(std::llround(t_f * f_s)); }

}  // namespace r2r
