// The vector types of the SIMD kernels (sdk/src/plant/lane_kernel.hpp, sdk/src/control/inversion_kernel.hpp):
// GCC's vector extensions (also Clang's), in which each operator is the elementwise IEEE operation of the scalar
// code, comparisons give lane masks (all ones or zero) and `m ? a : b` selects per lane. Types only: the kernel
// headers are compiled for several instruction sets, so nothing here may define a function.
#pragma once

namespace r2r::simd {

// A vector of W doubles and its lane mask (GCC: long, Clang: long long). The types are spelled per width: GCC
// drops a vector_size whose size depends on a template parameter.
template <int W>
struct Vectors;
template <>
struct Vectors<2> {
  using V = double __attribute__((vector_size(16)));  // SSE2
  using M = decltype(V{} < V{});
};
template <>
struct Vectors<4> {
  using V = double __attribute__((vector_size(32)));  // AVX (a 32-byte vector is passed in registers only there)
  using M = decltype(V{} < V{});
};

}  // namespace r2r::simd
