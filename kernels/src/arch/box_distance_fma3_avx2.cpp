// The SIMD box-distance kernel instantiated for fma3<avx2>; this file is compiled with
// -mavx2 -mfma. The body has no explicit FMA (and the library is built with -ffp-contract=off),
// so it computes what the avx2 instantiation computes; it exists so that Isa::fma3_avx2 and the
// dispatch run the same instruction set as every other kernel.

#include "box_distance_simd_body.hpp"

#if !XSIMD_WITH_FMA3_AVX2
#error "box_distance_fma3_avx2.cpp must be compiled with -mavx2 -mfma (see kernels/CMakeLists.txt)"
#endif

template void tbe::kernels::detail::BoxDistanceSimd::operator()<xsimd::fma3<xsimd::avx2>>(
    xsimd::fma3<xsimd::avx2>, const tbe::kernels::detail::BoxDistanceArgs&) const noexcept;
