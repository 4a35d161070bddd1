#pragma once
// Internal: the SIMD box-distance functor, declared for the dispatching translation unit
// (box_distance.cpp) and defined in box_distance_simd_body.hpp, which only the per-arch
// translation units (box_distance_<arch>.cpp, compiled with that arch's flags) include.

#include <cstddef>

#include "tbe/kernels/box_distance.hpp"

namespace tbe::kernels::detail {

// Validated arguments of one call, as plain pointers (see Primitive on why no std types here).
struct BoxDistanceArgs {
  const Primitive* primitives = nullptr;  // (n_primitives)
  std::size_t n_primitives = 0;
  double half[3] = {0.0, 0.0, 0.0};  // (3) box half-sizes, m
  const double* x = nullptr;         // (n) box centres, m
  const double* y = nullptr;         // (n)
  const double* z = nullptr;         // (n)
  const double* qw = nullptr;        // (n) box quaternions, local -> world
  const double* qx = nullptr;        // (n)
  const double* qy = nullptr;        // (n)
  const double* qz = nullptr;        // (n)
  double* distance = nullptr;        // (n) output, m
  std::size_t n = 0;
};

// xsimd::dispatch functor: one explicit instantiation per instruction set, each in its own TU.
struct BoxDistanceSimd {
  template <class Arch>
  void operator()(Arch arch, const BoxDistanceArgs& args) const noexcept;
};

}  // namespace tbe::kernels::detail
