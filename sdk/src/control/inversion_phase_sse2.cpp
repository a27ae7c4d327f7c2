// The phase evaluation in vectors of 2 doubles: SSE2, the x86-64 baseline (and 128-bit vectors elsewhere).
#include "inversion_kernel.hpp"

namespace r2r::inversion {

bool phase_sse2(const Constants& c, const Held* held, const Columns& col, int begin, int end, bool mid, Out* out) {
  return Phase<2>::phase(c, held, col, begin, end, mid, out);
}

}  // namespace r2r::inversion
