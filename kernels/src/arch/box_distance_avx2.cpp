// The SIMD box-distance kernel instantiated for avx2; this file is compiled with -mavx2.

#include "box_distance_simd_body.hpp"

#if !XSIMD_WITH_AVX2
#error "box_distance_avx2.cpp must be compiled with -mavx2 (see kernels/CMakeLists.txt)"
#endif

template void tbe::kernels::detail::BoxDistanceSimd::operator()<xsimd::avx2>(
    xsimd::avx2, const tbe::kernels::detail::BoxDistanceArgs&) const noexcept;
