// The lane step in vectors of 2 doubles: SSE2, the x86-64 baseline (and 128-bit vectors elsewhere).
#include "lane_kernel.hpp"

namespace r2r::lanes {

void step_sse2(const Params& p, const States& y, Step* s) { Kernel<2>::step(p, y, s); }

}  // namespace r2r::lanes
