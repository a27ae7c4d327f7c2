// The vector evaluation of a profile's phases (FlatController::compute), in one kernel per vector width, chosen at
// run time. Private to libr2r.
//
// As for the lanes of the plant (sdk/src/plant/lane_step.hpp), the kernels are compiled for different instruction
// sets (inversion_phase_sse2.cpp, inversion_phase_avx2.cpp with -mavx2), so this header holds data and
// declarations only: raw pointers and plain numbers cross a kernel's boundary, no inline function of a header is
// compiled in a kernel file.
#pragma once

namespace r2r::inversion {

// What one θ̂ gives every instant of a phase.
struct Constants {
  double th1, th2, th3, th4, th5, th6, th7, th8, th10, span;  // span = θ9 − θ8 (FlatInversion::reference)
  bool eddy;                                                  // θ10 ≠ 0
  double u_min, u_max;
};

// A held phase's force balance (flat_controller.cpp, held_balance).
struct Held {
  bool ok;      // q > 0
  double x1;    // the stop coordinate, H⁻¹
  double X;     // sqrt(2q/θ4), Wb
  double rate;  // q̇/(θ4 X)
};

// The shape columns of the instants (FlatInversion::Shape: s0..s3, a, ȧ), indexed by sample.
struct Columns {
  const double *s0, *s1, *s2, *s3, *a, *a_dot;
};

// Where the profile's values go (Profile's arrays), and its count of clipped samples.
struct Out {
  double *y1_hat, *y2_hat, *x3_ref, *u_ff, *u;
  int clipped;
};

// FlatInversion::at (motion: held == nullptr) or the held phase of balance *held at the instants [begin, end):
// the sample instant (ŷ1, ŷ2, x3) or, with `mid`, the mid-interval one (u_ff, u); false where any is infeasible.
using PhaseKernel = bool (*)(const Constants& c, const Held* held, const Columns& col, int begin, int end, bool mid,
                             Out* out);
bool phase_sse2(const Constants& c, const Held* held, const Columns& col, int begin, int end, bool mid, Out* out);
bool phase_avx2(const Constants& c, const Held* held, const Columns& col, int begin, int end, bool mid, Out* out);

}  // namespace r2r::inversion
