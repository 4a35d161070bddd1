#include "tbe/kernels/isa.hpp"

#include <array>
#include <string>

#include "simd/dispatch.hpp"

namespace tbe::kernels {
namespace {

// Which set xsimd::dispatch picks: one overload per arch of SimdArchs (fma3<avx2> derives from
// avx2, so the exact overload wins).
struct WhichIsa {
  Isa operator()(xsimd::avx512f) const noexcept { return Isa::avx512f; }
  Isa operator()(xsimd::fma3<xsimd::avx2>) const noexcept { return Isa::fma3_avx2; }
  Isa operator()(xsimd::avx2) const noexcept { return Isa::avx2; }
  Isa operator()(xsimd::sse2) const noexcept { return Isa::sse2; }
};

constexpr std::array<Isa, 4> kCompiled = {Isa::sse2, Isa::avx2, Isa::fma3_avx2, Isa::avx512f};

}  // namespace

const char* isa_name(Isa isa) noexcept {
  switch (isa) {
    case Isa::best:
      return "best";
    case Isa::scalar:
      return "scalar";
    case Isa::sse2:
      return xsimd::sse2::name();
    case Isa::avx2:
      return xsimd::avx2::name();
    case Isa::fma3_avx2:
      return xsimd::fma3<xsimd::avx2>::name();
    case Isa::avx512f:
      return xsimd::avx512f::name();
  }
  return "unknown";
}

bool isa_available(Isa isa) noexcept {
  const auto cpu = xsimd::available_architectures();
  switch (isa) {
    case Isa::best:
    case Isa::scalar:
      return true;
    case Isa::sse2:
      return cpu.sse2 != 0;
    case Isa::avx2:
      return cpu.avx2 != 0;
    case Isa::fma3_avx2:
      return cpu.fma3_avx2 != 0;
    case Isa::avx512f:
      return cpu.avx512f != 0;
  }
  return false;
}

Isa dispatched_isa() noexcept {
  static const Isa isa = xsimd::dispatch<simd::SimdArchs>(WhichIsa{})();
  return isa;
}

const char* dispatched_isa_name() noexcept {
  return isa_name(dispatched_isa());
}

// A register holds alignment() bytes; batch<double, A> itself is only complete under A's flags.
std::size_t isa_lanes(Isa isa) noexcept {
  switch (isa) {
    case Isa::best:
      return isa_lanes(dispatched_isa());
    case Isa::scalar:
      return 1;
    case Isa::sse2:
      return xsimd::sse2::alignment() / sizeof(double);
    case Isa::avx2:
      return xsimd::avx2::alignment() / sizeof(double);
    case Isa::fma3_avx2:
      return xsimd::fma3<xsimd::avx2>::alignment() / sizeof(double);
    case Isa::avx512f:
      return xsimd::avx512f::alignment() / sizeof(double);
  }
  return 1;
}

std::span<const Isa> compiled_simd_isas() noexcept {
  return kCompiled;
}

namespace simd {
void require_isa(Isa isa, const char* kernel) {
  if (!isa_available(isa)) {
    throw std::invalid_argument(std::string(kernel) + ": this CPU does not support isa '" +
                                isa_name(isa) + "'");
  }
}
}  // namespace simd

}  // namespace tbe::kernels
