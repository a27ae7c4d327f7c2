// The lock-step RK4 step of RelayBatch's lanes, in one kernel per vector width, chosen at run time. Private to
// libr2r.
//
// The kernels are compiled for different instruction sets (lane_step_sse2.cpp for the x86-64 baseline,
// lane_step_avx2.cpp with -mavx2), so this header holds data and declarations only: an inline function defined
// here would be compiled once per instruction set, and the linker would keep one of the copies for every caller
// (an AVX2 copy on a machine without AVX2). The lanes' data are plain arrays, which each kernel loads into its
// own vectors; nothing of a vector type crosses a kernel's boundary.
#pragma once

#include <cstdint>

namespace r2r::lanes {

constexpr int kLanes = 8;

// Arrays of kLanes values, aligned for the widest vector of a kernel (AVX2: 32 bytes; 64 leaves room).
struct alignas(64) Values {
  double x[kLanes];
};
// Lane masks: −1 (all bits set) for true, 0 for false, as vector comparisons give them.
struct alignas(64) Flags {
  std::int64_t x[kLanes];
};

// Each lane's constants of RelayDynamics (the plain current law and force of MagneticCircuit).
struct Params {
  Values R_g0, k_g, R_c0, inv_lambda_sat, lambda_sat, R, k_s, z_s, c, inv_m, z_min, z_max, resolution, near_gap;
};

// Each lane's automaton state at the start of an interval.
struct States {
  Values z, v, lambda, h, u;
  Values stop;         // z of the held mode's stop
  Flags free, closed;  // Mode::free, Mode::held_closed (neither: held open)
  Flags armed, near;   // HybridIntegrator::armed_take_off(), near_pending()
};

// One step of every lane, and whether FastIntegrator::advance would take it as it is; and the magnetizing
// current at the start of the interval (MagneticCircuit::magnetizing_current(z, λ) of the state, κ = 0).
struct Step {
  Values z, v, lambda;
  Flags plain;
  Values i_start;
};

// FastIntegrator::rk4<true> (free lanes) and rk4_held<true> (held lanes) of step h for every lane, and whether
// advance_with<true> would take that step as it is; the same IEEE operations in the same order whatever the width.
using StepKernel = void (*)(const Params& p, const States& y, Step* s);
void step_sse2(const Params& p, const States& y, Step* s);  // 2 doubles a vector (SSE2, every x86-64)
void step_avx2(const Params& p, const States& y, Step* s);  // 4 doubles a vector; only where the CPU has AVX2

}  // namespace r2r::lanes
