// Counter-based noise streams (case study §8): the stream of (seed S, device i, operation o) is the same
// anywhere, in any order, on any thread.
//   key(S, i, o) = mix(mix(mix(S ^ 0x6E6F697365) + i) + o)          ("noise" in ASCII, then chained SplitMix64)
//   uniform n    = (splitmix_output(key, n) >> 11) · 2⁻⁵³, n = 1, 2, ...
//   normal       = Box–Muller on two consecutive uniforms (1 − u1 keeps the log finite).
// Operation 0 is the power-up measurement; operations are numbered from 1.
// Other sensors draw from streams of their own: the same key with another salt in place of "noise"
// (kImpactSalt, "impact" in ASCII, for the impact sensor of §11.6), so adding a sensor never moves the draws
// of the current noise.
#pragma once

#include <cstdint>

namespace r2r {

class NoiseStream {
 public:
  static constexpr std::uint64_t kCurrentSalt = 0x6E6F697365ULL;   // "noise": current noise and R̂
  static constexpr std::uint64_t kImpactSalt = 0x696D70616374ULL;  // "impact": the impact sensor
  NoiseStream(std::uint64_t seed, std::uint64_t device_index, std::uint64_t operation,
              std::uint64_t salt = kCurrentSalt);
  double uniform();   // [0, 1)
  double normal();    // standard normal

 private:
  std::uint64_t key_;
  std::uint64_t n_ = 0;
};

}  // namespace r2r
