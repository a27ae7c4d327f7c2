#include "r2r/model/device.hpp"

namespace r2r {

std::uint64_t mix64(std::uint64_t z) {
  z ^= z >> 30;
  z *= 0xBF58476D1CE4E5B9ULL;
  z ^= z >> 27;
  z *= 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return z;
}

std::uint64_t splitmix_output(std::uint64_t seed, std::uint64_t n) { return mix64(seed + n * 0x9E3779B97F4A7C15ULL); }

std::uint64_t device_draw(std::uint64_t seed, std::uint64_t index, int j) {
  return splitmix_output(seed, 9 * index + static_cast<std::uint64_t>(j) + 1);
}

Rho device_rho(std::uint64_t seed, std::uint64_t index, const Rho& nominal) {
  const auto nom = nominal.vector();
  std::array<double, Rho::kDrawn> v{};
  for (int j = 0; j < Rho::kDrawn; ++j) {
    const double u = unit_from_bits(device_draw(seed, index, j));
    const double eps = 0.1 * u - 0.05;
    v[static_cast<std::size_t>(j)] = nom[static_cast<std::size_t>(j)] * (1.0 + eps);
  }
  return Rho::from_vector(v, nominal.z_min, nominal.z_max);
}

}  // namespace r2r
