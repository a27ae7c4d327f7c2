// The phase evaluation in vectors of 4 doubles, compiled with -mavx2 (sdk/src/control/CMakeLists.txt) and called
// only where the CPU has AVX2 (FlatController::compute checks at run time). This file includes nothing but the
// kernel (inversion_phase.hpp explains why).
#include "inversion_kernel.hpp"

namespace r2r::inversion {

bool phase_avx2(const Constants& c, const Held* held, const Columns& col, int begin, int end, bool mid, Out* out) {
  return Phase<4>::phase(c, held, col, begin, end, mid, out);
}

}  // namespace r2r::inversion
