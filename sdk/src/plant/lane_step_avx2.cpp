// The lane step in vectors of 4 doubles, compiled with -mavx2 (sdk/src/plant/CMakeLists.txt) and called only where
// the CPU has AVX2 (RelayBatch checks at run time). This file includes nothing but the kernel: any inline function
// from another header would be compiled here for AVX2 too (lane_step.hpp explains why that must not happen).
#include "lane_kernel.hpp"

namespace r2r::lanes {

void step_avx2(const Params& p, const States& y, Step* s) { Kernel<4>::step(p, y, s); }

}  // namespace r2r::lanes
