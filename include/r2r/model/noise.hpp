// Counter-based noise streams (case study §8): the stream of (seed S, device i, operation o) is the same
// anywhere, in any order, on any thread.
//   key(S, i, o) = mix(mix(mix(S ^ 0x6E6F697365) + i) + o)          ("noise" in ASCII, then chained SplitMix64)
//   uniform n    = (splitmix_output(key, n) >> 11) · 2⁻⁵³, n = 1, 2, ...
//   normal       = Box–Muller on two consecutive uniforms (1 − u1 keeps the log finite).
// Operation 0 is the power-up measurement; operations are numbered from 1.
#pragma once

#include <cstdint>

namespace r2r {

class NoiseStream {
 public:
  NoiseStream(std::uint64_t seed, std::uint64_t device_index, std::uint64_t operation);
  double uniform();   // [0, 1)
  double normal();    // standard normal

 private:
  std::uint64_t key_;
  std::uint64_t n_ = 0;
};

}  // namespace r2r
