#include "r2r/model/noise.hpp"

#include <cmath>
#include <numbers>

#include "r2r/model/device.hpp"

namespace r2r {

NoiseStream::NoiseStream(std::uint64_t seed, std::uint64_t device_index, std::uint64_t operation,
                         std::uint64_t salt)
    : key_(mix64(mix64(mix64(seed ^ salt) + device_index) + operation)) {}

double NoiseStream::uniform() { return unit_from_bits(splitmix_output(key_, ++n_)); }

double NoiseStream::normal() {
  const double u1 = 1.0 - uniform();  // (0, 1]
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace r2r
