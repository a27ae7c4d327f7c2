// Counter-based device draws (case study §8): device i of seed S is the same anywhere, in any order.
#pragma once

#include <cstdint>

#include "r2r/model/rho.hpp"

namespace r2r {

// SplitMix64 finaliser.
std::uint64_t mix64(std::uint64_t z);
// SplitMix64 output number n (1-based) of the stream seeded with S: mix(S + n · 0x9E3779B97F4A7C15).
std::uint64_t splitmix_output(std::uint64_t seed, std::uint64_t n);
// draw(S, i, j) = splitmix_output(S, 9 i + j + 1).
std::uint64_t device_draw(std::uint64_t seed, std::uint64_t index, int j);
// Uniform in [0, 1) from the top 53 bits.
inline double unit_from_bits(std::uint64_t x) { return static_cast<double>(x >> 11) * 0x1.0p-53; }

// ρ_j = ρ_nom,j (1 + 0.1 u_j − 0.05), stops nominal.
Rho device_rho(std::uint64_t seed, std::uint64_t index, const Rho& nominal = Rho::nominal());

}  // namespace r2r
