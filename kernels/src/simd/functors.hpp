// The SIMD kernel bodies as xsimd functors: one member template per kernel, instantiated once per
// instruction set in src/arch/kernels_<isa>.cpp (compiled with that set's flags) and declared
// `extern template` here for the dispatching translation units, which never see the bodies.
//
// Rules that keep the per-ISA object files apart (an inline function compiled with -mavx512f that
// the linker merged into a baseline caller would fault on an older CPU):
//   * every operator() takes raw pointers and sizes only (alone or in plain structs), is noexcept,
//     and is complete in itself;
//   * the bodies call only xsimd (templated on the arch, so each ISA gets its own symbols), other
//     templates on the arch, <cmath> library functions, and the baseline helpers declared below;
//   * nothing from <algorithm> or other std inline code is instantiated inside a body.
#pragma once

#include <xsimd/xsimd.hpp>

#include <cstddef>
#include <cstdint>

#include "tbe/kernels/box_distance.hpp"
#include "tbe/kernels/likelihood.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace tbe::kernels::simd {

/// The instruction sets compiled in, widest first (xsimd::dispatch walks them in this order).
using SimdArchs =
    xsimd::arch_list<xsimd::avx512f, xsimd::fma3<xsimd::avx2>, xsimd::avx2, xsimd::sse2>;

/// Per-call constants of the log-likelihood, computed once (in the baseline TU) for both paths.
/// With g = gamma max(d, 0) and e = exp(-g), P(z | d) = e A + (1 - e) B, a sum of two
/// non-negative terms (A = alpha_tp, B = alpha_fp for z = 1; 1 - alpha_tp, 1 - alpha_fp for z = 0):
/// smooth:  log P(z | d) = logaddexp(log_in - g, log_out + log(-expm1(-g)))
/// binary:  log P(z | d) = d <= 0 ? log_in : log_out
/// with log_in = log A, log_out = log B. No step cancels, so the result is finite and accurate to
/// a few ulp for every 0 < alpha < 1 and every d.
struct LogLikelihoodCoefficients {
  ContactModel model = ContactModel::smooth;
  double gamma = 0.0;
  double log_in = 0.0;
  double log_out = 0.0;
};

/// Per-call constants of the contact probability: p = alpha_fp + delta * exp(-gamma max(d, 0)),
/// or alpha_tp / alpha_fp for the binary model.
struct ProbabilityCoefficients {
  ContactModel model = ContactModel::smooth;
  double gamma = 0.0;
  double alpha_tp = 0.0;
  double alpha_fp = 0.0;
  double delta = 0.0;
};

/// Validated arguments of one box_distance call, as plain pointers (see Primitive on why no std
/// types here).
struct BoxDistanceArgs {
  const Primitive* primitives = nullptr;  // (n_primitives)
  std::size_t n_primitives = 0;
  double half[3] = {0.0, 0.0, 0.0};  // (3) box half-sizes, m
  const double* x = nullptr;         // (n) box centres, m
  const double* y = nullptr;         // (n)
  const double* z = nullptr;         // (n)
  const double* qw = nullptr;        // (n) box quaternions, local -> world
  const double* qx = nullptr;        // (n)
  const double* qy = nullptr;        // (n)
  const double* qz = nullptr;        // (n)
  double* distance = nullptr;        // (n) output, m
  std::size_t n = 0;
};

/// Validated arguments of one object_distance call, as plain pointers.
struct ObjectDistanceArgs {
  const Primitive* primitives = nullptr;  // (n_primitives) spheres and capsules
  std::size_t n_primitives = 0;
  const detail::PreparedGeom* geoms = nullptr;  // (n_geoms)
  std::size_t n_geoms = 0;
  const double* faces = nullptr;  // hull face records (detail::kFaceRecord doubles each)
  const double* edges = nullptr;  // hull edge records (detail::kEdgeRecord doubles each)
  const double* x = nullptr;      // (n) body poses, as BoxPoses
  const double* y = nullptr;
  const double* z = nullptr;
  const double* qw = nullptr;
  const double* qx = nullptr;
  const double* qy = nullptr;
  const double* qz = nullptr;
  double* distance = nullptr;  // (n) output, m
  std::size_t n = 0;
};

/// Largest rho the uniform kernel selects with an insertion buffer; above it, kth_smallest.
inline constexpr std::size_t kInsertionSelectMaxRho = 32;

/// The k-th smallest (0-based) of values[0..n), counting repeats; reorders values so that
/// values[0..k) <= values[k] <= values[k+1..n). Compiled with baseline flags (std::nth_element).
double kth_smallest(double* values, std::size_t n, std::size_t k) noexcept;

// p[i] = P(z=1 | d[i]). d, p: (n).
struct ContactProbabilityKernel {
  template <class Arch>
  void operator()(Arch, const ProbabilityCoefficients& c, const double* d, std::size_t n,
                  double* p) const noexcept;
};

// out[i] = log P(z | d[i]), or out[i] += it when accumulate. d, out: (n).
struct ContactLogLikelihoodKernel {
  template <class Arch>
  void operator()(Arch, const LogLikelihoodCoefficients& c, bool accumulate, const double* d,
                  std::size_t n, double* out) const noexcept;
};

// log sum exp x[i]; -inf for n == 0 or all -inf. x: (n).
struct LogSumExpKernel {
  template <class Arch>
  double operator()(Arch, const double* x, std::size_t n) const noexcept;
};

// H of softmax(log_w); NaN when n == 0 or all -inf. log_w: (n).
struct WeightEntropyKernel {
  template <class Arch>
  double operator()(Arch, const double* log_w, std::size_t n) const noexcept;
};

// Pairwise E[H_w]; NaN on failure. log_w0, p: (n); z: (n); scratch: (3n).
struct PairwiseExpectedEntropyKernel {
  template <class Arch>
  double operator()(Arch, const double* log_w0, const double* p, const std::uint8_t* z,
                    std::size_t n, double* scratch) const noexcept;
};

// Grouped E[H_w]; NaN on failure. log_w0, p: (n); z: (n).
struct GroupedExpectedEntropyKernel {
  template <class Arch>
  double operator()(Arch, const double* log_w0, const double* p, const std::uint8_t* z,
                    std::size_t n) const noexcept;
};

// L[j*n + i] += z[j] ? ll1[i] : ll0[i]. L: (n x n); ll1, ll0: (n); z: (n).
struct HistoryUpdateKernel {
  template <class Arch>
  void operator()(Arch, double* log_w_hyp, const double* ll1, const double* ll0,
                  const std::uint8_t* z, std::size_t n) const noexcept;
};

// sum_j w0_j H(softmax(L row j)); NaN on failure. L: (n x n); log_w0: (n).
struct HistoryExpectedEntropyKernel {
  template <class Arch>
  double operator()(Arch, const double* log_w_hyp, const double* log_w0,
                    std::size_t n) const noexcept;
};

// side_sum[d] = sum over particles i of the side in dimension d of the tight box around the rho
// nearest particles of i (itself included; ties by lower index). coords: (dims) -> (n);
// side_sum: (dims); scratch: (2n + 2 dims). Requires 2 <= rho < n.
struct UniformKernelSidesKernel {
  template <class Arch>
  void operator()(Arch, const double* const* coords, std::size_t dims, std::size_t n,
                  std::size_t rho, double* side_sum, double* scratch) const noexcept;
};

// distance[i] = min over primitives of the signed primitive-to-box distance of box i.
struct BoxDistanceKernel {
  template <class Arch>
  void operator()(Arch, const BoxDistanceArgs& args) const noexcept;
};

// distance[i] = min over primitives and the object's geoms of the signed distance at pose i.
struct ObjectDistanceKernel {
  template <class Arch>
  void operator()(Arch, const ObjectDistanceArgs& args) const noexcept;
};

}  // namespace tbe::kernels::simd

// Explicit instantiations of every functor for ARCH; PREFIX is `extern` (declaration) or empty
// (definition, in src/arch/kernels_<isa>.cpp).
#define TBE_KERNELS_SIMD_INSTANTIATIONS(PREFIX, ARCH)                                            \
  PREFIX template void tbe::kernels::simd::ContactProbabilityKernel::operator()<ARCH>(           \
      ARCH, const ProbabilityCoefficients&, const double*, std::size_t, double*) const noexcept; \
  PREFIX template void tbe::kernels::simd::ContactLogLikelihoodKernel::operator()<ARCH>(         \
      ARCH, const LogLikelihoodCoefficients&, bool, const double*, std::size_t, double*)         \
      const noexcept;                                                                            \
  PREFIX template double tbe::kernels::simd::LogSumExpKernel::operator()<ARCH>(                  \
      ARCH, const double*, std::size_t) const noexcept;                                          \
  PREFIX template double tbe::kernels::simd::WeightEntropyKernel::operator()<ARCH>(              \
      ARCH, const double*, std::size_t) const noexcept;                                          \
  PREFIX template double tbe::kernels::simd::PairwiseExpectedEntropyKernel::operator()<ARCH>(    \
      ARCH, const double*, const double*, const std::uint8_t*, std::size_t, double*)             \
      const noexcept;                                                                            \
  PREFIX template double tbe::kernels::simd::GroupedExpectedEntropyKernel::operator()<ARCH>(     \
      ARCH, const double*, const double*, const std::uint8_t*, std::size_t) const noexcept;      \
  PREFIX template void tbe::kernels::simd::HistoryUpdateKernel::operator()<ARCH>(                \
      ARCH, double*, const double*, const double*, const std::uint8_t*, std::size_t)             \
      const noexcept;                                                                            \
  PREFIX template double tbe::kernels::simd::HistoryExpectedEntropyKernel::operator()<ARCH>(     \
      ARCH, const double*, const double*, std::size_t) const noexcept;                           \
  PREFIX template void tbe::kernels::simd::UniformKernelSidesKernel::operator()<ARCH>(           \
      ARCH, const double* const*, std::size_t, std::size_t, std::size_t, double*, double*)       \
      const noexcept;                                                                            \
  PREFIX template void tbe::kernels::simd::BoxDistanceKernel::operator()<ARCH>(                  \
      ARCH, const BoxDistanceArgs&) const noexcept;                                              \
  PREFIX template void tbe::kernels::simd::ObjectDistanceKernel::operator()<ARCH>(               \
      ARCH, const ObjectDistanceArgs&) const noexcept

namespace tbe::kernels::simd {
TBE_KERNELS_SIMD_INSTANTIATIONS(extern, xsimd::sse2);
TBE_KERNELS_SIMD_INSTANTIATIONS(extern, xsimd::avx2);
TBE_KERNELS_SIMD_INSTANTIATIONS(extern, xsimd::fma3<xsimd::avx2>);
TBE_KERNELS_SIMD_INSTANTIATIONS(extern, xsimd::avx512f);
}  // namespace tbe::kernels::simd
