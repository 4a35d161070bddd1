// Instruction-set selection for the numeric kernels.
//
// Every kernel exists as a plain scalar reference (`*_scalar`) and as an xsimd version compiled
// once per instruction set (sse2, avx2, fma3+avx2, avx512f; each in its own translation unit with
// that set's compiler flags, never -march=native). `Isa::best` picks, at run time through
// xsimd::dispatch, the widest set this CPU reports. The other values force one path, so tests and
// benchmarks can compare SIMD against scalar on the same machine.
#pragma once

#include <cstddef>
#include <span>

namespace tbe::kernels {

/// Which implementation a kernel call runs.
enum class Isa {
  best,       ///< the widest compiled SIMD set the CPU supports (xsimd::dispatch)
  scalar,     ///< the plain scalar reference
  sse2,       ///< xsimd::sse2, 2 doubles per register
  avx2,       ///< xsimd::avx2, 4 doubles
  fma3_avx2,  ///< xsimd::fma3<xsimd::avx2>, 4 doubles
  avx512f,    ///< xsimd::avx512f, 8 doubles
};

/// Short name: "best", "scalar", "sse2", "avx2", "fma3+avx2", "avx512f".
const char* isa_name(Isa isa) noexcept;

/// True when a kernel may be called with `isa` on this CPU (`best` and `scalar` always are), as
/// xsimd 8.1 reads it from CPUID (it does not check that the OS enabled the AVX-512 state).
bool isa_available(Isa isa) noexcept;

/// The SIMD set that `Isa::best` resolves to on this CPU (never `best` or `scalar`).
Isa dispatched_isa() noexcept;

/// Name of the SIMD set `Isa::best` runs here, as xsimd spells it ("avx512f", "fma3+avx2", ...).
const char* dispatched_isa_name() noexcept;

/// Doubles per register of `isa`: 1 for scalar; `best` answers for the dispatched set.
std::size_t isa_lanes(Isa isa) noexcept;

/// Every SIMD set compiled into the library, narrowest first (whether or not this CPU has it).
std::span<const Isa> compiled_simd_isas() noexcept;

}  // namespace tbe::kernels
