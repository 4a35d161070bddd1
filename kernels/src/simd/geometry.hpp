// Lane-generic geometry: templates on a number type B that is either double (the scalar
// reference paths, instantiated in baseline translation units only) or an xsimd batch (the SIMD
// bodies, instantiated in src/arch/kernels_<isa>.cpp only). The lane operations below map to
// xsimd for a batch and to the same comparisons for a double (xsimd's min(a, b) is a < b ? a : b,
// max(a, b) is a > b ? a : b), so both paths round alike. A SIMD body must never call these with
// B = double (that instantiation would be compiled with its ISA's flags too; see functors.hpp).
//
// The box distance's geometry (one box per lane): the formulas of the scalar reference in
// box_distance.cpp, with branches turned into selects; the derivation is there.
#pragma once

#include <cmath>
#include <type_traits>

#include <xsimd/xsimd.hpp>

namespace tbe::kernels::simd::body {

template <class B>
inline constexpr bool is_scalar = std::is_same_v<B, double>;

template <class B>
inline B vmin(const B& a, const B& b) {
  if constexpr (is_scalar<B>) {
    return a < b ? a : b;
  } else {
    return xsimd::min(a, b);
  }
}

template <class B>
inline B vmax(const B& a, const B& b) {
  if constexpr (is_scalar<B>) {
    return a > b ? a : b;
  } else {
    return xsimd::max(a, b);
  }
}

template <class B>
inline B vabs(const B& a) {
  if constexpr (is_scalar<B>) {
    return std::fabs(a);
  } else {
    return xsimd::abs(a);
  }
}

template <class B>
inline B vsqrt(const B& a) {
  if constexpr (is_scalar<B>) {
    return std::sqrt(a);
  } else {
    return xsimd::sqrt(a);
  }
}

template <class M, class B>
inline B vselect(const M& m, const B& a, const B& b) {
  if constexpr (is_scalar<B>) {
    return m ? a : b;
  } else {
    return xsimd::select(m, a, b);
  }
}

template <class M>
inline bool all_lanes(const M& m) {
  if constexpr (std::is_same_v<M, bool>) {
    return m;
  } else {
    return xsimd::all(m);
  }
}

template <class M>
inline bool any_lane(const M& m) {
  if constexpr (std::is_same_v<M, bool>) {
    return m;
  } else {
    return xsimd::any(m);
  }
}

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
  return vmin(vmax(t, B(0.0)), B(1.0));
}

// Signed distance from local point p to the centred box of half-sizes h.
template <class B>
inline B point_box_signed(const Vec3<B>& p, const Vec3<B>& h) {
  const B qx = vabs(p.x) - h.x;
  const B qy = vabs(p.y) - h.y;
  const B qz = vabs(p.z) - h.z;
  const B zero(0.0);
  const B ox = vmax(qx, zero);
  const B oy = vmax(qy, zero);
  const B oz = vmax(qz, zero);
  const B inside = vmin(vmax(qx, vmax(qy, qz)), zero);
  return vsqrt(ox * ox + oy * oy + oz * oz) + inside;
}

// Excess of coordinate p over [-h, h] (0 inside).
template <class B>
inline B excess(B p, B h) {
  return p - vmin(vmax(p, -h), h);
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
  return vsqrt(ex * ex + ey * ey + ez * ez);
}

// Bracket update with the kinks of one axis (where coordinate p0 + t d crosses -h and +h):
// kinks strictly inside (0, 1) only, where the axis' own term of the slope is exactly 0 and the
// other two axes give the slope.
template <class B>
inline void bracket_axis(B p0, B d, B h, B q0, B qd, B qh, B r0, B rd, B rh, B& left, B& g_left,
                         B& right, B& g_right) {
  const B zero(0.0);
  const B one(1.0);
  const auto moving = vabs(d) > B(1e-300);
  const B inv = one / vselect(moving, d, one);
  for (const B& side : {-h, h}) {
    const B t = (side - p0) * inv;
    const auto inside = moving && (t > zero) && (t < one);
    const B g = qd * excess(q0 + t * qd, qh) + rd * excess(r0 + t * rd, rh);
    const auto take_left = inside && (g <= zero) && (t >= left);
    const auto take_right = inside && (g > zero) && (t <= right);
    left = vselect(take_left, t, left);
    g_left = vselect(take_left, g, g_left);
    right = vselect(take_right, t, right);
    g_right = vselect(take_right, g, g_right);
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
  if (all_lanes(at_start || at_end)) {
    // Every lane's minimum is at an end point: no kinks needed.
    return outside_distance_at(p0, d, h, vselect(at_start, zero, one));
  }
  B left = zero;
  B g_left = g0;
  B right = one;
  B g_right = g1;
  bracket_axis(p0.x, d.x, h.x, p0.y, d.y, h.y, p0.z, d.z, h.z, left, g_left, right, g_right);
  bracket_axis(p0.y, d.y, h.y, p0.z, d.z, h.z, p0.x, d.x, h.x, left, g_left, right, g_right);
  bracket_axis(p0.z, d.z, h.z, p0.x, d.x, h.x, p0.y, d.y, h.y, left, g_left, right, g_right);
  const B root = clamp01(left - g_left * (right - left) / (g_right - g_left));
  const B t = vselect(at_start, zero, vselect(at_end, one, root));
  return outside_distance_at(p0, d, h, t);
}

// Signed core distance of a segment: exact when separated, <= 0 when it meets the box.
template <class B>
inline B segment_box_signed(const Vec3<B>& p0, const Vec3<B>& d, const Vec3<B>& h) {
  const Vec3<B> p1{p0.x + d.x, p0.y + d.y, p0.z + d.z};
  return vmin(segment_box_unsigned(p0, d, h),
              vmin(point_box_signed(p0, h), point_box_signed(p1, h)));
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

}  // namespace tbe::kernels::simd::body
