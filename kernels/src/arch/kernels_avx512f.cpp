// Every SIMD kernel body instantiated for xsimd::avx512f. Compiled with: -mavx512f -mavx2 -mfma
// (kernels/CMakeLists.txt sets the flags from this file's suffix).
#include "arch/kernel_bodies.hpp"

namespace tbe::kernels::simd {
TBE_KERNELS_SIMD_INSTANTIATIONS(, xsimd::avx512f);
}  // namespace tbe::kernels::simd
