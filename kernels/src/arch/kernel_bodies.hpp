// Bodies of the SIMD kernel functors declared in simd/functors.hpp. Included only by
// src/arch/kernels_<isa>.cpp, each compiled with its instruction set's flags; see functors.hpp for
// the rules that keep those object files apart (no non-template inline code in here).
//
// Tails: the last n % width elements go through the same vector code, loaded from a stack buffer
// padded with a neutral value (-inf for log-weights, 0 for coordinates; the box distance repeats
// its last box), so every element sees the same arithmetic whatever its position.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "simd/functors.hpp"
#include "simd/geometry.hpp"
#include "simd/object_geometry.hpp"

namespace tbe::kernels::simd {
namespace body {

template <class A>
using batch = xsimd::batch<double, A>;

template <class A>
using batch_bool = xsimd::batch_bool<double, A>;

inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr double kLowest = std::numeric_limits<double>::lowest();

// Load r < width doubles from src, the rest of the register set to pad.
template <class A>
batch<A> load_tail(const double* src, std::size_t r, double pad) noexcept {
  alignas(A::alignment()) double buf[batch<A>::size];
  for (std::size_t l = 0; l < batch<A>::size; ++l) {
    buf[l] = l < r ? src[l] : pad;
  }
  return batch<A>::load_aligned(buf);
}

// Store the first r < width lanes of v to dst.
template <class A>
void store_tail(double* dst, const batch<A>& v, std::size_t r) noexcept {
  alignas(A::alignment()) double buf[batch<A>::size];
  v.store_aligned(buf);
  for (std::size_t l = 0; l < r; ++l) {
    dst[l] = buf[l];
  }
}

// Lanes set where z[l] != 0, for count <= width flags; lanes past count are clear.
template <class A>
batch_bool<A> load_flags(const std::uint8_t* z, std::size_t count) noexcept {
  alignas(A::alignment()) double buf[batch<A>::size];
  for (std::size_t l = 0; l < batch<A>::size; ++l) {
    buf[l] = (l < count && z[l] != 0) ? 1.0 : 0.0;
  }
  return batch<A>::load_aligned(buf) != batch<A>(0.0);
}

template <class A>
double horizontal_max(const batch<A>& v) noexcept {
  alignas(A::alignment()) double buf[batch<A>::size];
  v.store_aligned(buf);
  double m = buf[0];
  for (std::size_t l = 1; l < batch<A>::size; ++l) {
    m = buf[l] > m ? buf[l] : m;
  }
  return m;
}

// max of x[0..n); -inf for n == 0.
template <class A>
double max_of(const double* x, std::size_t n) noexcept {
  constexpr std::size_t W = batch<A>::size;
  batch<A> acc(-kInf);
  std::size_t i = 0;
  for (; i + W <= n; i += W) {
    acc = xsimd::max(acc, batch<A>::load_unaligned(x + i));
  }
  if (i < n) {
    acc = xsimd::max(acc, load_tail<A>(x + i, n - i, -kInf));
  }
  return horizontal_max<A>(acc);
}

// exp(t) for t <= 0, the shifted log-weights of every softmax here. Cody-Waite reduction
// t = k ln2 + r with |r| <= ln2 / 2 (k ln2_hi is exact for |k| < 2^11), a degree-13 Taylor
// polynomial (truncation below 5e-18 relative), and 2^k added into the exponent bits: a few ulp,
// and no division, which makes it several times cheaper than xsimd::exp. t < -708 (exp < 3.3e-308,
// where 2^k would leave the normal range) gives 0, as does -inf; NaN stays NaN.
template <class A>
batch<A> exp_nonpositive(const batch<A>& t) noexcept {
  using I = xsimd::batch<std::int64_t, A>;
  const batch<A> magic(6755399441055744.0);  // 1.5 * 2^52: adding it rounds to an integer
  const batch<A> shifted = t * batch<A>(1.4426950408889634074) + magic;
  const batch<A> k = shifted - magic;
  const batch<A> r =
      (t - k * batch<A>(6.93145751953125e-1)) - k * batch<A>(1.42860682030941723212e-6);
  batch<A> p(1.0 / 6227020800.0);  // 1 / 13!
  p = xsimd::fma(p, r, batch<A>(1.0 / 479001600.0));
  p = xsimd::fma(p, r, batch<A>(1.0 / 39916800.0));
  p = xsimd::fma(p, r, batch<A>(1.0 / 3628800.0));
  p = xsimd::fma(p, r, batch<A>(1.0 / 362880.0));
  p = xsimd::fma(p, r, batch<A>(1.0 / 40320.0));
  p = xsimd::fma(p, r, batch<A>(1.0 / 5040.0));
  p = xsimd::fma(p, r, batch<A>(1.0 / 720.0));
  p = xsimd::fma(p, r, batch<A>(1.0 / 120.0));
  p = xsimd::fma(p, r, batch<A>(1.0 / 24.0));
  p = xsimd::fma(p, r, batch<A>(1.0 / 6.0));
  p = xsimd::fma(p, r, batch<A>(0.5));
  p = xsimd::fma(p, r, batch<A>(1.0));
  p = xsimd::fma(p, r, batch<A>(1.0));
  const I kbits = xsimd::bitwise_cast<I>(shifted) - xsimd::bitwise_cast<I>(magic);
  const batch<A> scaled = xsimd::bitwise_cast<batch<A>>(xsimd::bitwise_cast<I>(p) + (kbits << 52));
  return xsimd::select(t >= batch<A>(-708.0), scaled,
                       xsimd::select(xsimd::isnan(t), t, batch<A>(0.0)));
}

// With t_i = x_i - m and e_i = exp(t_i): s = sum e_i, t = sum e_i t_i (0 log 0 = 0: t_i is
// clamped to the lowest finite double so that a -inf entry adds 0 * finite).
template <class A>
void exp_moments(const double* x, std::size_t n, double m, double& s, double& t) noexcept {
  constexpr std::size_t W = batch<A>::size;
  const batch<A> mb(m);
  const batch<A> lowest(kLowest);
  batch<A> sacc(0.0);
  batch<A> tacc(0.0);
  std::size_t i = 0;
  for (; i + W <= n; i += W) {
    const batch<A> ti = batch<A>::load_unaligned(x + i) - mb;
    const batch<A> ei = exp_nonpositive<A>(ti);
    sacc += ei;
    tacc = xsimd::fma(ei, xsimd::max(ti, lowest), tacc);
  }
  if (i < n) {
    const batch<A> ti = load_tail<A>(x + i, n - i, -kInf) - mb;
    const batch<A> ei = exp_nonpositive<A>(ti);
    sacc += ei;
    tacc = xsimd::fma(ei, xsimd::max(ti, lowest), tacc);
  }
  s = xsimd::hadd(sacc);
  t = xsimd::hadd(tacc);
}

// Entropy of softmax(x) given m = max x (finite): log S - T / S.
template <class A>
double softmax_entropy(const double* x, std::size_t n, double m) noexcept {
  double s = 0.0;
  double t = 0.0;
  exp_moments<A>(x, n, m, s, t);
  return std::log(s) - t / s;
}

template <class A>
batch<A> clamp_below_zero(const batch<A>& d) noexcept {
  // max(d, 0) that keeps NaN: lanes with d < 0 become 0, NaN fails the test and stays.
  return xsimd::select(d < batch<A>(0.0), batch<A>(0.0), d);
}

// The box distance's geometry (Vec3, Frame, point_box_signed, segment_box_signed, ...) is in
// simd/geometry.hpp, shared with the object distance; what follows is box-only.

// Box (centre t, half-edge vectors u[k], in the frame of the target box h) to the target box:
// min over its 8 vertices (signed) and 12 edges (unsigned).
template <class B>
inline B box_edges_to_box(const Vec3<B>& t, const Vec3<B> (&u)[3], const Vec3<B>& h) {
  // vertex i has sign + on axis k where bit k of i is set.
  Vec3<B> vertex[8];
  const Vec3<B> along0[2] = {Vec3<B>{t.x - u[0].x, t.y - u[0].y, t.z - u[0].z},
                             Vec3<B>{t.x + u[0].x, t.y + u[0].y, t.z + u[0].z}};
  Vec3<B> along01[4];
  for (int i = 0; i < 4; ++i) {
    const Vec3<B>& a = along0[i & 1];
    along01[i] = (i & 2) != 0 ? Vec3<B>{a.x + u[1].x, a.y + u[1].y, a.z + u[1].z}
                              : Vec3<B>{a.x - u[1].x, a.y - u[1].y, a.z - u[1].z};
  }
  for (int i = 0; i < 8; ++i) {
    const Vec3<B>& a = along01[i & 3];
    vertex[i] = (i & 4) != 0 ? Vec3<B>{a.x + u[2].x, a.y + u[2].y, a.z + u[2].z}
                             : Vec3<B>{a.x - u[2].x, a.y - u[2].y, a.z - u[2].z};
  }
  B best = point_box_signed(vertex[0], h);
  for (int i = 1; i < 8; ++i) {
    best = xsimd::min(best, point_box_signed(vertex[i], h));
  }
  for (int k = 0; k < 3; ++k) {
    const Vec3<B> edge{u[k].x + u[k].x, u[k].y + u[k].y, u[k].z + u[k].z};
    for (int i = 0; i < 8; ++i) {
      if ((i & (1 << k)) == 0) {
        best = xsimd::min(best, segment_box_unsigned(vertex[i], edge, h));
      }
    }
  }
  return best;
}

// Bounds of a capsule's or a box primitive's value, per lane: lower <= value <= upper. With q
// the distance from the box centre to the primitive's core (segment or hand box), upper = q - r
// (the centre is in the box) and lower = q - r - |h| (every box point is within |h| of it); the
// lower bound also holds in penetration (see box_distance.cpp).
template <class B>
inline void primitive_bounds(const Primitive& prim, const Frame<B>& f, double h_radius, B& lower,
                             B& upper) {
  const Vec3<B> rel{f.c.x - B(prim.pos[0]), f.c.y - B(prim.pos[1]), f.c.z - B(prim.pos[2])};
  if (prim.type == PrimitiveType::capsule) {
    const double a = prim.size[1];
    const Vec3<B> axis{B(prim.mat[2]), B(prim.mat[5]), B(prim.mat[8])};  // unit, local z
    const B t = xsimd::min(xsimd::max(dot(rel, axis), B(-a)), B(a));
    const Vec3<B> off{rel.x - t * axis.x, rel.y - t * axis.y, rel.z - t * axis.z};
    upper = xsimd::sqrt(dot(off, off)) - B(prim.size[0]);
  } else {
    const B zero(0.0);
    B sq = zero;
    for (int k = 0; k < 3; ++k) {
      const Vec3<B> ax{B(prim.mat[k]), B(prim.mat[3 + k]), B(prim.mat[6 + k])};
      const B e = xsimd::max(xsimd::abs(dot(ax, rel)) - B(prim.size[k]), zero);
      sq = sq + e * e;
    }
    upper = xsimd::sqrt(sq);
  }
  lower = upper - B(h_radius);
}

// Box primitive (hand box) to the lanes' boxes.
template <class B>
inline B box_box(const Primitive& prim, const Frame<B>& f, const Vec3<B>& h) {
  const Vec3<B> offset{B(prim.pos[0]) - f.c.x, B(prim.pos[1]) - f.c.y, B(prim.pos[2]) - f.c.z};
  // Hand box axes a_k (columns of its matrix), half-sizes hh.
  const Vec3<B> ax[3] = {Vec3<B>{B(prim.mat[0]), B(prim.mat[3]), B(prim.mat[6])},
                         Vec3<B>{B(prim.mat[1]), B(prim.mat[4]), B(prim.mat[7])},
                         Vec3<B>{B(prim.mat[2]), B(prim.mat[5]), B(prim.mat[8])}};
  // m[j][k] = e_j . a_k: hand axis k in the particle frame is column k, particle axis j in the
  // hand frame is row j.
  const Vec3<B>* e[3] = {&f.e0, &f.e1, &f.e2};
  B m[3][3];
  for (int j = 0; j < 3; ++j) {
    for (int k = 0; k < 3; ++k) {
      m[j][k] = dot(*e[j], ax[k]);
    }
  }
  const B bh[3] = {B(prim.size[0]), B(prim.size[1]), B(prim.size[2])};
  const B bp[3] = {h.x, h.y, h.z};
  Vec3<B> u[3];
  Vec3<B> v[3];
  for (int k = 0; k < 3; ++k) {
    u[k] = Vec3<B>{m[0][k] * bh[k], m[1][k] * bh[k], m[2][k] * bh[k]};
    v[k] = Vec3<B>{m[k][0] * bp[k], m[k][1] * bp[k], m[k][2] * bp[k]};
  }
  const Vec3<B> hand_in_particle = to_local_dir(f, offset);
  const Vec3<B> particle_in_hand{-dot(ax[0], offset), -dot(ax[1], offset), -dot(ax[2], offset)};
  const Vec3<B> hand_half{bh[0], bh[1], bh[2]};
  return xsimd::min(box_edges_to_box(hand_in_particle, u, h),
                    box_edges_to_box(particle_in_hand, v, hand_half));
}

// Capsule primitive to the lanes' boxes.
template <class B>
inline B capsule_box(const Primitive& prim, const Frame<B>& f, const Vec3<B>& h) {
  const double r = prim.size[0];
  const double a = prim.size[1];
  // Axis = local z = column 2 of the row-major matrix.
  const Vec3<B> axis{B(2.0 * a * prim.mat[2]), B(2.0 * a * prim.mat[5]), B(2.0 * a * prim.mat[8])};
  const Vec3<B> end0{B(prim.pos[0] - a * prim.mat[2]), B(prim.pos[1] - a * prim.mat[5]),
                     B(prim.pos[2] - a * prim.mat[8])};
  return segment_box_signed(to_local_point(f, end0), to_local_dir(f, axis), h) - B(r);
}

// One batch of boxes: min over primitives. Spheres are exact and cheap; capsules, then boxes,
// are skipped when in no lane their lower bound can beat the running minimum or the best upper
// bound of all primitives (an exact cull: the minimum is unchanged).
template <class B>
B batch_distance(const BoxDistanceArgs& args, const Frame<B>& f) {
  const Vec3<B> h{B(args.half[0]), B(args.half[1]), B(args.half[2])};
  const double h_radius = std::sqrt(args.half[0] * args.half[0] + args.half[1] * args.half[1] +
                                    args.half[2] * args.half[2]);
  constexpr double infinity = std::numeric_limits<double>::infinity();
  B best(infinity);
  B best_upper(infinity);
  for (std::size_t k = 0; k < args.n_primitives; ++k) {
    const Primitive& prim = args.primitives[k];
    if (prim.type == PrimitiveType::sphere) {
      const Vec3<B> pos{B(prim.pos[0]), B(prim.pos[1]), B(prim.pos[2])};
      best = xsimd::min(best, point_box_signed(to_local_point(f, pos), h) - B(prim.size[0]));
    } else {
      B lower;
      B upper;
      primitive_bounds(prim, f, h_radius, lower, upper);
      best_upper = xsimd::min(best_upper, upper);
    }
  }
  // (A plain array, not an initializer_list: no non-template std code in a body.)
  const PrimitiveType order[2] = {PrimitiveType::capsule, PrimitiveType::box};
  for (const PrimitiveType type : order) {
    for (std::size_t k = 0; k < args.n_primitives; ++k) {
      const Primitive& prim = args.primitives[k];
      if (prim.type != type) {
        continue;
      }
      B lower;
      B upper;
      primitive_bounds(prim, f, h_radius, lower, upper);
      if (xsimd::all((lower > best_upper) || (lower >= best))) {
        continue;
      }
      best = xsimd::min(
          best, type == PrimitiveType::capsule ? capsule_box(prim, f, h) : box_box(prim, f, h));
    }
  }
  return best;
}

}  // namespace body

template <class Arch>
void ContactProbabilityKernel::operator()(Arch, const ProbabilityCoefficients& c, const double* d,
                                          std::size_t n, double* p) const noexcept {
  using B = body::batch<Arch>;
  constexpr std::size_t W = B::size;
  const auto eval = [&c](const B& dist) {
    if (c.model == ContactModel::binary) {
      return xsimd::select(dist <= B(0.0), B(c.alpha_tp),
                           xsimd::select(xsimd::isnan(dist), dist, B(c.alpha_fp)));
    }
    const B e = body::exp_nonpositive<Arch>(B(-c.gamma) * body::clamp_below_zero<Arch>(dist));
    return B(c.alpha_fp) + B(c.delta) * e;
  };
  std::size_t i = 0;
  for (; i + W <= n; i += W) {
    eval(B::load_unaligned(d + i)).store_unaligned(p + i);
  }
  if (i < n) {
    body::store_tail<Arch>(p + i, eval(body::load_tail<Arch>(d + i, n - i, 0.0)), n - i);
  }
}

template <class Arch>
void ContactLogLikelihoodKernel::operator()(Arch, const LogLikelihoodCoefficients& c,
                                            bool accumulate, const double* d, std::size_t n,
                                            double* out) const noexcept {
  using B = body::batch<Arch>;
  constexpr std::size_t W = B::size;
  const auto eval = [&c](const B& dist) {
    if (c.model == ContactModel::binary) {
      return xsimd::select(dist <= B(0.0), B(c.log_in),
                           xsimd::select(xsimd::isnan(dist), dist, B(c.log_out)));
    }
    // logaddexp(x, y) = max + log1p(exp(min - max)); y is -inf at d <= 0, x at d = +inf.
    const B g = B(c.gamma) * body::clamp_below_zero<Arch>(dist);
    const B x = B(c.log_in) - g;
    const B y = B(c.log_out) + xsimd::log(-xsimd::expm1(-g));
    const B hi = xsimd::max(x, y);
    const B lo = xsimd::min(x, y);
    return hi + xsimd::log1p(body::exp_nonpositive<Arch>(lo - hi));
  };
  std::size_t i = 0;
  for (; i + W <= n; i += W) {
    B v = eval(B::load_unaligned(d + i));
    if (accumulate) {
      v = B::load_unaligned(out + i) + v;
    }
    v.store_unaligned(out + i);
  }
  if (i < n) {
    B v = eval(body::load_tail<Arch>(d + i, n - i, 0.0));
    if (accumulate) {
      v = body::load_tail<Arch>(out + i, n - i, 0.0) + v;
    }
    body::store_tail<Arch>(out + i, v, n - i);
  }
}

template <class Arch>
double LogSumExpKernel::operator()(Arch, const double* x, std::size_t n) const noexcept {
  const double m = body::max_of<Arch>(x, n);
  if (!(m > -body::kInf)) {
    return m;  // empty or all -inf: -inf; NaN stays NaN
  }
  double s = 0.0;
  double t = 0.0;
  body::exp_moments<Arch>(x, n, m, s, t);
  return m + std::log(s);
}

template <class Arch>
double WeightEntropyKernel::operator()(Arch, const double* log_w, std::size_t n) const noexcept {
  const double m = body::max_of<Arch>(log_w, n);
  if (!(m > -body::kInf)) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return body::softmax_entropy<Arch>(log_w, n, m);
}

template <class Arch>
double PairwiseExpectedEntropyKernel::operator()(Arch, const double* log_w0, const double* p,
                                                 const std::uint8_t* z, std::size_t n,
                                                 double* scratch) const noexcept {
  using B = body::batch<Arch>;
  constexpr std::size_t W = B::size;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double* w0 = scratch;          // (n) prior weights, scaled so that the largest is 1
  double* a1 = scratch + n;      // (n) log w0_i + log P(z=1 | x_i)
  double* a0 = scratch + 2 * n;  // (n) log w0_i + log P(z=0 | x_i)

  const double m0 = body::max_of<Arch>(log_w0, n);
  if (!(m0 > -body::kInf)) {
    return kNaN;
  }
  // Hoist everything that does not depend on the hypothesis j.
  const B mb(m0);
  B s0(0.0);
  B max1(-body::kInf);
  B max0(-body::kInf);
  body::batch_bool<Arch> in_range(true);
  const auto prepare = [&](const B& lw, const B& pc, B& w, B& l1, B& l0) {
    in_range = in_range & (pc >= B(0.0)) & (pc <= B(1.0));
    const B t = lw - mb;
    w = body::exp_nonpositive<Arch>(t);
    l1 = t + xsimd::log(pc);
    l0 = t + xsimd::log1p(-pc);
    s0 += w;
    max1 = xsimd::max(max1, l1);
    max0 = xsimd::max(max0, l0);
  };
  std::size_t i = 0;
  for (; i + W <= n; i += W) {
    B w(0.0), l1(0.0), l0(0.0);
    prepare(B::load_unaligned(log_w0 + i), B::load_unaligned(p + i), w, l1, l0);
    w.store_unaligned(w0 + i);
    l1.store_unaligned(a1 + i);
    l0.store_unaligned(a0 + i);
  }
  if (i < n) {
    const std::size_t r = n - i;
    B w(0.0), l1(0.0), l0(0.0);
    prepare(body::load_tail<Arch>(log_w0 + i, r, -body::kInf), body::load_tail<Arch>(p + i, r, 0.5),
            w, l1, l0);
    body::store_tail<Arch>(w0 + i, w, r);
    body::store_tail<Arch>(a1 + i, l1, r);
    body::store_tail<Arch>(a0 + i, l0, r);
  }
  if (!xsimd::all(in_range)) {
    return kNaN;
  }
  const double w_sum = xsimd::hadd(s0);
  const double m1 = body::horizontal_max<Arch>(max1);
  const double mz0 = body::horizontal_max<Arch>(max0);

  // One posterior entropy per hypothesis: one exp and two multiply-adds per particle.
  double acc = 0.0;
  for (std::size_t j = 0; j < n; ++j) {
    if (w0[j] == 0.0) {
      continue;
    }
    const bool contact = z[j] != 0;
    const double m = contact ? m1 : mz0;
    if (!(m > -body::kInf)) {
      return kNaN;
    }
    acc += w0[j] * body::softmax_entropy<Arch>(contact ? a1 : a0, n, m);
  }
  return acc / w_sum;
}

template <class Arch>
double GroupedExpectedEntropyKernel::operator()(Arch, const double* log_w0, const double* p,
                                                const std::uint8_t* z,
                                                std::size_t n) const noexcept {
  using B = body::batch<Arch>;
  constexpr std::size_t W = B::size;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const double m0 = body::max_of<Arch>(log_w0, n);
  if (!(m0 > -body::kInf)) {
    return kNaN;
  }
  // With e_i = w0_i / max w0 and t_i = log e_i: the posterior for z=1 is u_i = e_i p_i with
  // log u_i = t_i + log p_i, the one for z=0 is v_i = e_i (1 - p_i); W1 and W0 are the prior mass
  // of the hypotheses that measure contact and no contact.
  const B mb(m0);
  const B lowest(body::kLowest);
  B s1(0.0), t1(0.0), s0(0.0), t0(0.0), w1(0.0), wz0(0.0);
  body::batch_bool<Arch> in_range(true);
  const auto accumulate = [&](const B& lw, const B& pc, const body::batch_bool<Arch>& zc) {
    in_range = in_range & (pc >= B(0.0)) & (pc <= B(1.0));
    const B t = lw - mb;
    const B e = body::exp_nonpositive<Arch>(t);
    const B u = e * pc;
    const B v = e * (B(1.0) - pc);
    s1 += u;
    s0 += v;
    t1 = xsimd::fma(u, xsimd::max(t + xsimd::log(pc), lowest), t1);
    t0 = xsimd::fma(v, xsimd::max(t + xsimd::log1p(-pc), lowest), t0);
    w1 += xsimd::select(zc, e, B(0.0));
    wz0 += xsimd::select(zc, B(0.0), e);
  };
  std::size_t i = 0;
  for (; i + W <= n; i += W) {
    accumulate(B::load_unaligned(log_w0 + i), B::load_unaligned(p + i),
               body::load_flags<Arch>(z + i, W));
  }
  if (i < n) {
    const std::size_t r = n - i;
    accumulate(body::load_tail<Arch>(log_w0 + i, r, -body::kInf),
               body::load_tail<Arch>(p + i, r, 0.5), body::load_flags<Arch>(z + i, r));
  }
  if (!xsimd::all(in_range)) {
    return kNaN;
  }
  const double mass1 = xsimd::hadd(w1);
  const double mass0 = xsimd::hadd(wz0);
  const double total = mass1 + mass0;
  double result = 0.0;
  if (mass1 > 0.0) {
    const double s = xsimd::hadd(s1);
    if (!(s > 0.0)) {
      return kNaN;
    }
    result += (mass1 / total) * (std::log(s) - xsimd::hadd(t1) / s);
  }
  if (mass0 > 0.0) {
    const double s = xsimd::hadd(s0);
    if (!(s > 0.0)) {
      return kNaN;
    }
    result += (mass0 / total) * (std::log(s) - xsimd::hadd(t0) / s);
  }
  return result;
}

template <class Arch>
void HistoryUpdateKernel::operator()(Arch, double* log_w_hyp, const double* ll1, const double* ll0,
                                     const std::uint8_t* z, std::size_t n) const noexcept {
  using B = body::batch<Arch>;
  constexpr std::size_t W = B::size;
  for (std::size_t j = 0; j < n; ++j) {
    double* row = log_w_hyp + j * n;
    const double* ll = z[j] != 0 ? ll1 : ll0;
    std::size_t i = 0;
    for (; i + W <= n; i += W) {
      (B::load_unaligned(row + i) + B::load_unaligned(ll + i)).store_unaligned(row + i);
    }
    for (; i < n; ++i) {
      row[i] += ll[i];
    }
  }
}

template <class Arch>
double HistoryExpectedEntropyKernel::operator()(Arch, const double* log_w_hyp, const double* log_w0,
                                                std::size_t n) const noexcept {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const double m0 = body::max_of<Arch>(log_w0, n);
  if (!(m0 > -body::kInf)) {
    return kNaN;
  }
  double w_sum = 0.0;
  double unused = 0.0;
  body::exp_moments<Arch>(log_w0, n, m0, w_sum, unused);
  double acc = 0.0;
  for (std::size_t j = 0; j < n; ++j) {
    const double w = std::exp(log_w0[j] - m0);
    if (w == 0.0) {
      continue;
    }
    const double* row = log_w_hyp + j * n;
    const double m = body::max_of<Arch>(row, n);
    if (!(m > -body::kInf)) {
      return kNaN;
    }
    acc += w * body::softmax_entropy<Arch>(row, n, m);
  }
  return acc / w_sum;
}

template <class Arch>
void UniformKernelSidesKernel::operator()(Arch, const double* const* coords, std::size_t dims,
                                          std::size_t n, std::size_t rho, double* side_sum,
                                          double* scratch) const noexcept {
  using B = body::batch<Arch>;
  constexpr std::size_t W = B::size;
  double* dist = scratch;        // (n) squared distances from particle i
  double* sel = scratch + n;     // (n) rho smallest distances (sorted), or a copy for selection
  double* lo = scratch + 2 * n;  // (dims) box of particle i
  double* hi = lo + dims;        // (dims)
  for (std::size_t d = 0; d < dims; ++d) {
    side_sum[d] = 0.0;
  }
  const bool insertion = rho <= kInsertionSelectMaxRho;

  for (std::size_t i = 0; i < n; ++i) {
    // Squared distances, summed over dimensions in order (the scalar reference's order).
    std::size_t k = 0;
    for (; k + W <= n; k += W) {
      B s(0.0);
      for (std::size_t d = 0; d < dims; ++d) {
        const B diff = B::load_unaligned(coords[d] + k) - B(coords[d][i]);
        s = s + diff * diff;
      }
      s.store_unaligned(dist + k);
    }
    if (k < n) {
      B s(0.0);
      for (std::size_t d = 0; d < dims; ++d) {
        const B diff = body::load_tail<Arch>(coords[d] + k, n - k, 0.0) - B(coords[d][i]);
        s = s + diff * diff;
      }
      body::store_tail<Arch>(dist + k, s, n - k);
    }

    // t = the rho-th smallest distance (repeats counted); below = how many are < t.
    double t = 0.0;
    std::size_t below = 0;
    if (insertion) {
      std::size_t count = 0;
      double threshold = body::kInf;
      const auto insert = [&](double x) {
        if (!(x < threshold)) {
          return;
        }
        std::size_t pos = count < rho ? count : rho - 1;
        while (pos > 0 && sel[pos - 1] > x) {
          sel[pos] = sel[pos - 1];
          --pos;
        }
        sel[pos] = x;
        if (count < rho) {
          ++count;
        }
        if (count == rho) {
          threshold = sel[rho - 1];
        }
      };
      k = 0;
      for (; k + W <= n; k += W) {
        if (xsimd::any(B::load_unaligned(dist + k) < B(threshold))) {
          for (std::size_t l = 0; l < W; ++l) {
            insert(dist[k + l]);
          }
        }
      }
      for (; k < n; ++k) {
        insert(dist[k]);
      }
      t = sel[rho - 1];
      while (below < rho && sel[below] < t) {
        ++below;
      }
    } else {
      for (k = 0; k < n; ++k) {
        sel[k] = dist[k];
      }
      t = kth_smallest(sel, n, rho - 1);
      for (k = 0; k + 1 < rho; ++k) {
        below += sel[k] < t ? 1 : 0;
      }
    }

    // The box: every particle closer than t, then the lowest-index ones at exactly t.
    std::size_t ties_left = rho - below;
    for (std::size_t d = 0; d < dims; ++d) {
      lo[d] = body::kInf;
      hi[d] = -body::kInf;
    }
    const auto include = [&](std::size_t idx) {
      const double x = dist[idx];
      if (x < t || (x == t && ties_left > 0)) {
        if (!(x < t)) {
          --ties_left;
        }
        for (std::size_t d = 0; d < dims; ++d) {
          const double c = coords[d][idx];
          lo[d] = c < lo[d] ? c : lo[d];
          hi[d] = c > hi[d] ? c : hi[d];
        }
      }
    };
    const B tb(t);
    k = 0;
    for (; k + W <= n; k += W) {
      if (xsimd::any(B::load_unaligned(dist + k) <= tb)) {
        for (std::size_t l = 0; l < W; ++l) {
          include(k + l);
        }
      }
    }
    for (; k < n; ++k) {
      include(k);
    }
    for (std::size_t d = 0; d < dims; ++d) {
      side_sum[d] += hi[d] - lo[d];
    }
  }
}

// Runs lanes(frame) -> batch on every batch of poses (the columns of BoxPoses) and stores the
// results. Tail: the last partial batch is padded with copies of its last pose (a real pose, so
// that the padded lanes neither produce NaN nor defeat the culling); only the real lanes are kept.
template <class Arch, class Lanes>
void for_pose_batches(const double* const (&columns)[7], std::size_t n, double* out,
                      const Lanes& lanes) noexcept {
  using B = body::batch<Arch>;
  constexpr std::size_t width = B::size;
  std::size_t i = 0;
  for (; i + width <= n; i += width) {
    const body::Frame<B> f =
        body::make_frame(B::load_unaligned(columns[0] + i), B::load_unaligned(columns[1] + i),
                         B::load_unaligned(columns[2] + i), B::load_unaligned(columns[3] + i),
                         B::load_unaligned(columns[4] + i), B::load_unaligned(columns[5] + i),
                         B::load_unaligned(columns[6] + i));
    lanes(f).store_unaligned(out + i);
  }
  if (i == n) {
    return;
  }
  alignas(64) double padded[7][width];
  for (std::size_t c = 0; c < 7; ++c) {
    for (std::size_t l = 0; l < width; ++l) {
      const std::size_t src = i + l < n ? i + l : n - 1;
      padded[c][l] = columns[c][src];
    }
  }
  const body::Frame<B> f = body::make_frame(B::load_aligned(padded[0]), B::load_aligned(padded[1]),
                                            B::load_aligned(padded[2]), B::load_aligned(padded[3]),
                                            B::load_aligned(padded[4]), B::load_aligned(padded[5]),
                                            B::load_aligned(padded[6]));
  alignas(64) double result[width];
  lanes(f).store_aligned(result);
  for (std::size_t l = 0; i + l < n; ++l) {
    out[i + l] = result[l];
  }
}

template <class Arch>
void BoxDistanceKernel::operator()(Arch, const BoxDistanceArgs& args) const noexcept {
  const double* columns[7] = {args.x, args.y, args.z, args.qw, args.qx, args.qy, args.qz};
  for_pose_batches<Arch>(columns, args.n, args.distance,
                         [&args](const auto& f) { return body::batch_distance(args, f); });
}

template <class Arch>
void ObjectDistanceKernel::operator()(Arch, const ObjectDistanceArgs& args) const noexcept {
  // Chunks of poses, each padded to whole batches with copies of its last pose (a real pose, as
  // in for_pose_batches); body::object_chunk evaluates them.
  using B = body::batch<Arch>;
  constexpr std::size_t chunk = body::kChunkPoses;
  const double* columns[7] = {args.x, args.y, args.z, args.qw, args.qx, args.qy, args.qz};
  alignas(64) double pose[7][chunk];
  for (std::size_t i = 0; i < args.n; i += chunk) {
    const std::size_t m = args.n - i < chunk ? args.n - i : chunk;
    const std::size_t padded = (m + B::size - 1) / B::size * B::size;
    for (std::size_t c = 0; c < 7; ++c) {
      for (std::size_t l = 0; l < padded; ++l) {
        pose[c][l] = columns[c][i + (l < m ? l : m - 1)];
      }
    }
    body::object_chunk<B>(args, pose, m, args.distance + i);
  }
}

}  // namespace tbe::kernels::simd
