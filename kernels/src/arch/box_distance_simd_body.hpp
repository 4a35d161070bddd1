#pragma once
// Internal: the body of the SIMD box-distance kernel, vectorised across boxes. Include only from
// a per-arch translation unit, followed by one explicit instantiation of BoxDistanceSimd for that
// arch. Every helper here is a template on the batch type, so that no function compiled with one
// arch's flags can be picked by the linker for another arch (no shared non-template inline code).
//
// The formulas are those of the scalar reference in box_distance.cpp, with branches turned into
// selects; the derivation is there.

#include <cmath>
#include <cstddef>
#include <limits>

#include <xsimd/xsimd.hpp>

#include "box_distance_simd.hpp"

namespace tbe::kernels::detail::simd {

template <class B>
struct Vec3 {
  B x, y, z;
};

template <class B>
inline B dot(const Vec3<B>& a, const Vec3<B>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}

// A box frame per lane: centre c and local axes e0, e1, e2 (columns of the rotation), world.
template <class B>
struct Frame {
  Vec3<B> c, e0, e1, e2;
};

template <class B>
inline Vec3<B> to_local_dir(const Frame<B>& f, const Vec3<B>& v) {
  return {dot(f.e0, v), dot(f.e1, v), dot(f.e2, v)};
}

template <class B>
inline Vec3<B> to_local_point(const Frame<B>& f, const Vec3<B>& p) {
  return to_local_dir(f, Vec3<B>{p.x - f.c.x, p.y - f.c.y, p.z - f.c.z});
}

template <class B>
inline B clamp01(B t) {
  return xsimd::min(xsimd::max(t, B(0.0)), B(1.0));
}

// Signed distance from local point p to the centred box of half-sizes h.
template <class B>
inline B point_box_signed(const Vec3<B>& p, const Vec3<B>& h) {
  const B qx = xsimd::abs(p.x) - h.x;
  const B qy = xsimd::abs(p.y) - h.y;
  const B qz = xsimd::abs(p.z) - h.z;
  const B zero(0.0);
  const B ox = xsimd::max(qx, zero);
  const B oy = xsimd::max(qy, zero);
  const B oz = xsimd::max(qz, zero);
  const B inside = xsimd::min(xsimd::max(qx, xsimd::max(qy, qz)), zero);
  return xsimd::sqrt(ox * ox + oy * oy + oz * oz) + inside;
}

// Excess of coordinate p over [-h, h] (0 inside).
template <class B>
inline B excess(B p, B h) {
  return p - xsimd::min(xsimd::max(p, -h), h);
}

// Half the derivative of the squared outside distance at segment parameter t.
template <class B>
inline B half_slope(const Vec3<B>& p0, const Vec3<B>& d, const Vec3<B>& h, B t) {
  return d.x * excess(p0.x + t * d.x, h.x) + d.y * excess(p0.y + t * d.y, h.y) +
         d.z * excess(p0.z + t * d.z, h.z);
}

// Outside distance at segment parameter t.
template <class B>
inline B outside_distance_at(const Vec3<B>& p0, const Vec3<B>& d, const Vec3<B>& h, B t) {
  const B ex = excess(p0.x + t * d.x, h.x);
  const B ey = excess(p0.y + t * d.y, h.y);
  const B ez = excess(p0.z + t * d.z, h.z);
  return xsimd::sqrt(ex * ex + ey * ey + ez * ez);
}

// Bracket update with the kinks of one axis (where coordinate p0 + t d crosses -h and +h):
// kinks strictly inside (0, 1) only, where the axis' own term of the slope is exactly 0 and the
// other two axes give the slope.
template <class B>
inline void bracket_axis(B p0, B d, B h, B q0, B qd, B qh, B r0, B rd, B rh, B& left, B& g_left,
                         B& right, B& g_right) {
  const B zero(0.0);
  const B one(1.0);
  const auto moving = xsimd::abs(d) > B(1e-300);
  const B inv = one / xsimd::select(moving, d, one);
  for (const B& side : {-h, h}) {
    const B t = (side - p0) * inv;
    const auto inside = moving && (t > zero) && (t < one);
    const B g = qd * excess(q0 + t * qd, qh) + rd * excess(r0 + t * rd, rh);
    const auto take_left = inside && (g <= zero) && (t >= left);
    const auto take_right = inside && (g > zero) && (t <= right);
    left = xsimd::select(take_left, t, left);
    g_left = xsimd::select(take_left, g, g_left);
    right = xsimd::select(take_right, t, right);
    g_right = xsimd::select(take_right, g, g_right);
  }
}

// Exact unsigned distance from the segment p0 + t d, t in [0, 1], to the centred box h.
template <class B>
inline B segment_box_unsigned(const Vec3<B>& p0, const Vec3<B>& d, const Vec3<B>& h) {
  const B zero(0.0);
  const B one(1.0);
  const B g0 = half_slope(p0, d, h, zero);
  const B g1 = half_slope(p0, d, h, one);
  const auto at_start = g0 > zero;
  const auto at_end = g1 <= zero;
  if (xsimd::all(at_start || at_end)) {
    // Every lane's minimum is at an end point: no kinks needed.
    return outside_distance_at(p0, d, h, xsimd::select(at_start, zero, one));
  }
  B left = zero;
  B g_left = g0;
  B right = one;
  B g_right = g1;
  bracket_axis(p0.x, d.x, h.x, p0.y, d.y, h.y, p0.z, d.z, h.z, left, g_left, right, g_right);
  bracket_axis(p0.y, d.y, h.y, p0.z, d.z, h.z, p0.x, d.x, h.x, left, g_left, right, g_right);
  bracket_axis(p0.z, d.z, h.z, p0.x, d.x, h.x, p0.y, d.y, h.y, left, g_left, right, g_right);
  const B root = clamp01(left - g_left * (right - left) / (g_right - g_left));
  const B t = xsimd::select(at_start, zero, xsimd::select(at_end, one, root));
  return outside_distance_at(p0, d, h, t);
}

// Signed core distance of a segment: exact when separated, <= 0 when it meets the box.
template <class B>
inline B segment_box_signed(const Vec3<B>& p0, const Vec3<B>& d, const Vec3<B>& h) {
  const Vec3<B> p1{p0.x + d.x, p0.y + d.y, p0.z + d.z};
  return xsimd::min(segment_box_unsigned(p0, d, h),
                    xsimd::min(point_box_signed(p0, h), point_box_signed(p1, h)));
}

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
  // (A plain array, not an initializer_list: no non-template std code in an arch body.)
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

// Box frames from centres and (not necessarily unit) quaternions w, x, y, z.
template <class B>
inline Frame<B> make_frame(B cx, B cy, B cz, B w, B x, B y, B z) {
  const B s = B(2.0) / (w * w + x * x + y * y + z * z);
  const B one(1.0);
  Frame<B> f;
  f.c = Vec3<B>{cx, cy, cz};
  f.e0 = Vec3<B>{one - s * (y * y + z * z), s * (x * y + w * z), s * (x * z - w * y)};
  f.e1 = Vec3<B>{s * (x * y - w * z), one - s * (x * x + z * z), s * (y * z + w * x)};
  f.e2 = Vec3<B>{s * (x * z + w * y), s * (y * z - w * x), one - s * (x * x + y * y)};
  return f;
}

}  // namespace tbe::kernels::detail::simd

namespace tbe::kernels::detail {

template <class Arch>
void BoxDistanceSimd::operator()(Arch /*arch*/, const BoxDistanceArgs& args) const noexcept {
  using B = xsimd::batch<double, Arch>;
  constexpr std::size_t width = B::size;
  std::size_t i = 0;
  for (; i + width <= args.n; i += width) {
    const simd::Frame<B> f = simd::make_frame(
        B::load_unaligned(args.x + i), B::load_unaligned(args.y + i), B::load_unaligned(args.z + i),
        B::load_unaligned(args.qw + i), B::load_unaligned(args.qx + i),
        B::load_unaligned(args.qy + i), B::load_unaligned(args.qz + i));
    simd::batch_distance(args, f).store_unaligned(args.distance + i);
  }
  if (i == args.n) {
    return;
  }
  // Tail: pad the last partial batch with copies of its last box (a real pose, so that the
  // padded lanes neither produce NaN nor defeat the culling), keep only the real lanes.
  const double* columns[7] = {args.x, args.y, args.z, args.qw, args.qx, args.qy, args.qz};
  alignas(64) double lanes[7][width];
  for (std::size_t c = 0; c < 7; ++c) {
    for (std::size_t l = 0; l < width; ++l) {
      const std::size_t src = i + l < args.n ? i + l : args.n - 1;
      lanes[c][l] = columns[c][src];
    }
  }
  const simd::Frame<B> f = simd::make_frame(B::load_aligned(lanes[0]), B::load_aligned(lanes[1]),
                                            B::load_aligned(lanes[2]), B::load_aligned(lanes[3]),
                                            B::load_aligned(lanes[4]), B::load_aligned(lanes[5]),
                                            B::load_aligned(lanes[6]));
  alignas(64) double out[width];
  simd::batch_distance(args, f).store_aligned(out);
  for (std::size_t l = 0; i + l < args.n; ++l) {
    args.distance[i + l] = out[l];
  }
}

}  // namespace tbe::kernels::detail
