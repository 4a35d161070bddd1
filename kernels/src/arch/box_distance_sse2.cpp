// The SIMD box-distance kernel instantiated for sse2; this file is compiled with -msse2.

#include "box_distance_simd_body.hpp"

#if !XSIMD_WITH_SSE2
#error "box_distance_sse2.cpp must be compiled with -msse2 (see kernels/CMakeLists.txt)"
#endif

template void tbe::kernels::detail::BoxDistanceSimd::operator()<xsimd::sse2>(
    xsimd::sse2, const tbe::kernels::detail::BoxDistanceArgs&) const noexcept;
