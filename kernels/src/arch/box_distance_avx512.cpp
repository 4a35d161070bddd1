// The SIMD box-distance kernel instantiated for avx512f; this file is compiled with -mavx512f.

// GCC 12 reports its own _mm512_undefined_pd() (used inside _mm512_min_pd and friends) as
// uninitialised once inlined; the warning is a known false positive of the compiler's headers.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include "box_distance_simd_body.hpp"

#if !XSIMD_WITH_AVX512F
#error "box_distance_avx512.cpp must be compiled with -mavx512f (see kernels/CMakeLists.txt)"
#endif

template void tbe::kernels::detail::BoxDistanceSimd::operator()<xsimd::avx512f>(
    xsimd::avx512f, const tbe::kernels::detail::BoxDistanceArgs&) const noexcept;

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
