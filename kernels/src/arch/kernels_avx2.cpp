// Every SIMD kernel body instantiated for xsimd::avx2. Compiled with: -mavx2
// (kernels/CMakeLists.txt sets the flags from this file's suffix).
#include "arch/kernel_bodies.hpp"

namespace tbe::kernels::simd {
TBE_KERNELS_SIMD_INSTANTIATIONS(, xsimd::avx2);
}  // namespace tbe::kernels::simd
