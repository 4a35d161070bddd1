// Every SIMD kernel body instantiated for xsimd::sse2. Compiled with: (no extra flags: SSE2 is the
// x86-64 baseline) (kernels/CMakeLists.txt sets the flags from this file's suffix).
#include "arch/kernel_bodies.hpp"

namespace tbe::kernels::simd {
TBE_KERNELS_SIMD_INSTANTIATIONS(, xsimd::sse2);
}  // namespace tbe::kernels::simd
