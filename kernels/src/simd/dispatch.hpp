// Calling a SIMD functor (simd/functors.hpp) on the instruction set a caller asked for. Included
// by the baseline translation units only.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>

#include "simd/functors.hpp"
#include "tbe/kernels/isa.hpp"

namespace tbe::kernels::simd {

/// Throws std::invalid_argument unless `isa` can run on this CPU.
void require_isa(Isa isa, const char* kernel);

/// Runs F on `isa`: Isa::best through xsimd::dispatch over SimdArchs, a named set directly after
/// checking that the CPU has it. Isa::scalar is the caller's business (it runs the *_scalar
/// reference) and is rejected here.
template <class F, class... Args>
decltype(auto) call(Isa isa, const char* kernel, Args&&... args) {
  switch (isa) {
    case Isa::best: {
      static auto dispatched = xsimd::dispatch<SimdArchs>(F{});
      return dispatched(std::forward<Args>(args)...);
    }
    case Isa::sse2:
      require_isa(isa, kernel);
      return F{}(xsimd::sse2{}, std::forward<Args>(args)...);
    case Isa::avx2:
      require_isa(isa, kernel);
      return F{}(xsimd::avx2{}, std::forward<Args>(args)...);
    case Isa::fma3_avx2:
      require_isa(isa, kernel);
      return F{}(xsimd::fma3<xsimd::avx2>{}, std::forward<Args>(args)...);
    case Isa::avx512f:
      require_isa(isa, kernel);
      return F{}(xsimd::avx512f{}, std::forward<Args>(args)...);
    case Isa::scalar:
      break;
  }
  throw std::invalid_argument(std::string(kernel) + ": no SIMD path for isa '" + isa_name(isa) +
                              "'");
}

}  // namespace tbe::kernels::simd
