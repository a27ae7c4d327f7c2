// The rest-to-rest polynomial s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ of §5 and its derivatives.
#pragma once

#include <array>

namespace r2r {

// s and its first three derivatives with respect to τ, with τ clamped to [0, 1].
std::array<double, 4> smoothstep(double tau);

// The τ in (0, 1) at which s(τ) = level, for level in (0, 1) (s is strictly increasing there).
double smoothstep_inverse(double level);

}  // namespace r2r
