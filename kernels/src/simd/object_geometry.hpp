// The object distance's geometry (object_distance.cpp derives why each formula is exact), lane-
// generic like simd/geometry.hpp: B = double for the scalar reference (object_distance.cpp,
// object_lanes), B = an xsimd batch in the SIMD kernel (arch/kernel_bodies.hpp, object_chunk),
// one pose per lane. Branches are
// selects, so every lane runs the same fixed number of steps (the iterative shapes included); a
// branch that all lanes agree on is taken as a branch (an early out, the same value).
//
// A robot primitive's core is a point (sphere) or the segment p0 + t d, t in [0, 1] (capsule);
// every function below gets the core in the geom's frame and returns the core's signed value:
// the exact distance from the core to the geom when they are disjoint, <= 0 otherwise.
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>

#include "simd/functors.hpp"
#include "simd/geometry.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace tbe::kernels::simd {

namespace body {

/// Newton steps of the point-to-ellipsoid root solve (see ellipsoid_value).
inline constexpr int kEllipsoidNewtonSteps = 24;
/// Newton steps of the solves that only give the bisection its slope's sign, warm-started from
/// the previous point's root (a nearby point: its root is close).
inline constexpr int kEllipsoidWarmSteps = 6;
/// The bisection along a segment stops when its bracket times the segment length is below this.
inline constexpr double kBisectionResolution = 1e-12;
/// Culling slack: a geom is skipped only if its lower bound beats the running minimum by this
/// much, so that rounding in the bound can never drop the true minimum.
inline constexpr double kCullSlack = 1e-9;

template <class B>
inline Vec3<B> add(const Vec3<B>& a, const Vec3<B>& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}

template <class B>
inline Vec3<B> sub(const Vec3<B>& a, const Vec3<B>& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}

template <class B>
inline Vec3<B> along(const Vec3<B>& p, const B& t, const Vec3<B>& d) {
  return {p.x + t * d.x, p.y + t * d.y, p.z + t * d.z};
}

template <class B>
inline B norm(const Vec3<B>& a) {
  return vsqrt(dot(a, a));
}

template <class B>
inline Vec3<B> splat(const double* v) {
  return {B(v[0]), B(v[1]), B(v[2])};
}

/// 1 / |v|^2 of a constant vector, 0 for v = 0 (templated on the lane type only to keep each
/// ISA's copy apart).
template <class B>
inline double inverse_square(const double* v) {
  const double vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
  return vv > 0.0 ? 1.0 / vv : 0.0;
}

/// Squared distance from p to the segment q0 + s e, s in [0, 1]; inv_ee = 1 / |e|^2 (0 if
/// e = 0), known per primitive or geom (a rotation keeps lengths), so no division per lane.
template <class B>
inline B point_segment_sq(const Vec3<B>& p, const Vec3<B>& q0, const Vec3<B>& e, const B& inv_ee) {
  const Vec3<B> r = sub(p, q0);
  const B s = clamp01(dot(r, e) * inv_ee);
  const Vec3<B> off = sub(r, Vec3<B>{s * e.x, s * e.y, s * e.z});
  return dot(off, off);
}

template <class B>
inline B point_segment(const Vec3<B>& p, const Vec3<B>& q0, const Vec3<B>& e, const B& inv_ee) {
  return vsqrt(point_segment_sq(p, q0, e, inv_ee));
}

/// Distance between the segments p0 + s d and q0 + t e, s, t in [0, 1] (inv_dd, inv_ee as in
/// point_segment_sq): the least of the four end-point-to-segment distances and of the pair at
/// the lines' clamped common perpendicular. Every candidate is the distance of a real pair of
/// points, and the closest pair is one of them (an end point of one segment, or interior points
/// of both, then on the common perpendicular).
template <class B>
inline B segment_segment(const Vec3<B>& p0, const Vec3<B>& d, const B& inv_dd, const Vec3<B>& q0,
                         const Vec3<B>& e, const B& inv_ee) {
  const Vec3<B> p1 = add(p0, d);
  const Vec3<B> q1 = add(q0, e);
  const B ends =
      vmin(vmin(point_segment_sq(p0, q0, e, inv_ee), point_segment_sq(p1, q0, e, inv_ee)),
           vmin(point_segment_sq(q0, p0, d, inv_dd), point_segment_sq(q1, p0, d, inv_dd)));
  const Vec3<B> r = sub(p0, q0);
  const B a = dot(d, d);
  const B b = dot(d, e);
  const B c = dot(d, r);
  const B ee = dot(e, e);
  const B f = dot(e, r);
  const B denom = a * ee - b * b;
  const auto proper = denom > B(1e-300);
  const B inv = B(1.0) / vselect(proper, denom, B(1.0));
  const B s = clamp01((b * f - c * ee) * inv);
  const B t = clamp01((a * f - b * c) * inv);
  const Vec3<B> gap = sub(along(p0, s, d), along(q0, t, e));
  return vsqrt(vselect(proper, vmin(ends, dot(gap, gap)), ends));
}

// ---------------------------------------------------------------------------------------------
// Point values, and the slope along a segment for the minimisation along it.

/// Signed distance of p to the cylinder |xy| <= R, |z| <= a. With slope: also a number with the
/// sign of the derivative along d (of a subgradient's component): outside the gradient is
/// (o_a u + o_b s e_z) / |(o_a, o_b)| (u the radial unit vector, s the sign of z), whose sign
/// along d is that of o_a (p_xy . d_xy) + o_b s d_z |p_xy| (o_b s d_z alone when o_a = 0);
/// inside, the nearest face's normal. One square root, no division.
template <class B>
inline B cylinder_value(const Vec3<B>& p, const B& radius, const B& half, const Vec3<B>* d,
                        B* slope) {
  const B zero(0.0);
  const B rxy = vsqrt(p.x * p.x + p.y * p.y);
  const B qa = rxy - radius;
  const B qb = vabs(p.z) - half;
  const B oa = vmax(qa, zero);
  const B ob = vmax(qb, zero);
  if (slope != nullptr) {
    const B radial = p.x * d->x + p.y * d->y;
    const B axial = vselect(p.z > zero, d->z, vselect(p.z < zero, -d->z, zero));
    const B outside_slope = vselect(oa > zero, oa * radial + ob * axial * rxy, ob * axial);
    const B inside_slope = vselect(qa > qb, radial, axial);
    *slope = vselect((qa > zero) || (qb > zero), outside_slope, inside_slope);
  }
  return vsqrt(oa * oa + ob * ob) + vmin(vmax(qa, qb), zero);
}

/// Ellipsoid with semi-axes a (a_min the least). Outside (sum (p_i / a_i)^2 > 1): the exact
/// distance; the closest point is x_i = a_i^2 p_i / (t + a_i^2) with t > 0 the root of
/// phi(t) = 1, phi = S^(-1/2), S(t) = sum (a_i p_i / (t + a_i^2))^2. phi is increasing and
/// concave on t >= 0 (a power mean of exponent -2 of the affine t + a_i^2), so Newton from
/// t = 0 < root climbs monotonically to the root, never past it, quadratically at the end (from
/// a start above the root its first step lands below it). Inside: (|p / a| - 1) a_min, which is
/// <= 0 and together with the outside distance convex along any line (its gradient at the
/// surface is the outward normal scaled by at most 1).
/// t: the Newton start on entry (>= 0), the root on exit; steps: Newton steps. With slope: a
/// number with the sign of the derivative along d ((p - x) . d outside, (p / a^2) . d inside).
template <class B>
inline B ellipsoid_value(const Vec3<B>& p, const double* a, double a_min, B& t, int steps,
                         const Vec3<B>* d, B* slope) {
  const B zero(0.0);
  const B one(1.0);
  const B a0(a[0]), a1(a[1]), a2(a[2]);
  const B s0 = (p.x / a0) * (p.x / a0) + (p.y / a1) * (p.y / a1) + (p.z / a2) * (p.z / a2);
  const auto inside = s0 <= one;
  // Inside lanes solve for a harmless outside point (their result is not used).
  const Vec3<B> y{vselect(inside, B(2.0 * a[0]), p.x), vselect(inside, zero, p.y),
                  vselect(inside, zero, p.z)};
  const B q0(a[0] * a[0]), q1(a[1] * a[1]), q2(a[2] * a[2]);
  // u_i = 1 / (t + a_i^2), the three from one division.
  B u0, u1, u2;
  const auto reciprocals = [&]() {
    const B b0 = t + q0;
    const B b1 = t + q1;
    const B b2 = t + q2;
    const B inv = one / (b0 * b1 * b2);
    u0 = b1 * b2 * inv;
    u1 = b0 * b2 * inv;
    u2 = b0 * b1 * inv;
  };
  reciprocals();
  for (int k = 0; k < steps; ++k) {
    const B w0 = a0 * y.x * u0;
    const B w1 = a1 * y.y * u1;
    const B w2 = a2 * y.z * u2;
    // Newton on phi = S^(-1/2): (1 - phi) / phi' = (sqrt(S) - 1) S / sum w_i^2 u_i.
    const B sq = w0 * w0 + w1 * w1 + w2 * w2;
    t = vmax(t + (vsqrt(sq) - one) * sq / (w0 * w0 * u0 + w1 * w1 * u1 + w2 * w2 * u2), zero);
    reciprocals();
  }
  const Vec3<B> e{y.x - q0 * y.x * u0, y.y - q1 * y.y * u1, y.z - q2 * y.z * u2};
  if (slope != nullptr) {
    const B inward = p.x * d->x / q0 + p.y * d->y / q1 + p.z * d->z / q2;
    *slope = vselect(inside, inward, dot(e, *d));
  }
  return vselect(inside, (vsqrt(s0) - one) * B(a_min), norm(e));
}

/// minimise_along's first stage: the least of the values at both ends, and the lanes whose
/// slope changes sign inside (their minimum may be inside).
template <class B>
struct AlongEnds {
  B value;
  decltype(B(0.0) < B(0.0)) interior;
};

template <class B, class Probe>
inline AlongEnds<B> along_ends(const Vec3<B>& p0, const Vec3<B>& d, const Probe& probe) {
  const B zero(0.0);
  B f0 = zero;
  B f1 = zero;
  const B s0 = probe(p0, &f0);
  const B s1 = probe(add(p0, d), &f1);
  return {vmin(f0, f1), (s0 < zero) && (s1 > zero)};
}

/// minimise_along's second stage on the lanes of `ends` (the probe's state as the first stage
/// left it): the bracket search, and min(ends, the value found) on the interior lanes.
template <bool Quarters, class B, class Probe>
inline B search_along(const Vec3<B>& p0, const Vec3<B>& d, int halvings, const Probe& probe,
                      const AlongEnds<B>& ends) {
  const B zero(0.0);
  B lo = zero;
  B hi(1.0);
  const B half(0.5);
  if constexpr (Quarters) {
    const B quarter(0.25);
    const B three_quarters(0.75);
    for (int k = 0; k < halvings; k += 2) {
      const B w = hi - lo;
      const B m1 = lo + quarter * w;
      const B m2 = lo + half * w;
      const B m3 = lo + three_quarters * w;
      const auto r1 = probe(along(p0, m1, d), static_cast<B*>(nullptr)) > zero;
      const auto r2 = probe(along(p0, m2, d), static_cast<B*>(nullptr)) > zero;
      const auto r3 = probe(along(p0, m3, d), static_cast<B*>(nullptr)) > zero;
      const B new_lo = vselect(r1, lo, vselect(r2, m1, vselect(r3, m2, m3)));
      hi = vselect(r1, m1, vselect(r2, m2, vselect(r3, m3, hi)));
      lo = new_lo;
    }
  } else {
    for (int k = 0; k < halvings; ++k) {
      const B mid = (lo + hi) * half;
      const auto rising = probe(along(p0, mid, d), static_cast<B*>(nullptr)) > zero;
      hi = vselect(rising, mid, hi);
      lo = vselect(rising, lo, mid);
    }
  }
  B inner = zero;
  probe(along(p0, (lo + hi) * half, d), &inner);
  return vselect(ends.interior, vmin(ends.value, inner), ends.value);
}

/// min over t in [0, 1] of a convex point value along p0 + t d: the least of the value at both
/// ends and, where the slope changes sign inside, the value at the middle of a bracket of the
/// slope's sign change after `halvings` halvings of it (lockstep across lanes). Quarters: each
/// step probes the bracket's three quarter points (independent probes, which a cheap probe
/// overlaps) and keeps the quarter where the slope first rises, two halvings per step; otherwise
/// one midpoint per step (for a probe that warm-starts from the previous one). probe(p, value)
/// returns the slope at p and, when value is not null, stores the exact value there.
template <bool Quarters, class B, class Probe>
inline B minimise_along(const Vec3<B>& p0, const Vec3<B>& d, int halvings, const Probe& probe) {
  const AlongEnds<B> ends = along_ends(p0, d, probe);
  if (!any_lane(ends.interior)) {
    return ends.value;
  }
  return search_along<Quarters>(p0, d, halvings, probe, ends);
}

/// Halvings that bring the bracket of a segment of this length below kBisectionResolution
/// (templated on the lane type only to keep each ISA's copy apart).
template <class B>
inline int bisection_steps_for(double length) {
  if (!(length > kBisectionResolution)) {
    return 0;
  }
  const double steps = std::ceil(std::log2(length / kBisectionResolution));
  return steps < 64.0 ? static_cast<int>(steps) : 64;
}

// ---------------------------------------------------------------------------------------------
// Convex hulls (face and edge records: see ObjectShape::hull_faces)

/// max over the faces of n . p - d: <= 0 exactly when p is in the hull (then minus the depth).
template <class B>
inline B hull_plane_value(const Vec3<B>& p, const double* faces, std::size_t n_faces) {
  B s(-std::numeric_limits<double>::infinity());
  for (std::size_t f = 0; f < n_faces; ++f) {
    const double* r = faces + f * detail::kFaceRecord;
    s = vmax(s, dot(p, splat<B>(r)) - B(r[3]));
  }
  return s;
}

/// Least distance from p to the faces whose triangle p projects into (plane distance).
template <class B>
inline B hull_face_distance(const Vec3<B>& p, const double* faces, std::size_t n_faces, B best) {
  for (std::size_t f = 0; f < n_faces; ++f) {
    const double* r = faces + f * detail::kFaceRecord;
    const auto in = (dot(p, splat<B>(r + 4)) >= B(r[7])) && (dot(p, splat<B>(r + 8)) >= B(r[11])) &&
                    (dot(p, splat<B>(r + 12)) >= B(r[15]));
    if (!any_lane(in)) {
      continue;
    }
    const B h = vabs(dot(p, splat<B>(r)) - B(r[3]));
    best = vselect(in, vmin(best, h), best);
  }
  return best;
}

/// Point p to the hull: outside, the least distance to a face (where p projects into it) or an
/// edge, which is the distance to the hull's surface; inside, the plane value.
template <class B>
inline B hull_point_value(const Vec3<B>& p, const detail::PreparedGeom& g, const double* faces,
                          const double* edges) {
  const double* fr = faces + g.face_begin * detail::kFaceRecord;
  const B s = hull_plane_value(p, fr, g.n_faces);
  const auto inside = s <= B(0.0);
  if (all_lanes(inside)) {
    return s;
  }
  B best = hull_face_distance(p, fr, g.n_faces, B(std::numeric_limits<double>::infinity()));
  const double* er = edges + g.edge_begin * detail::kEdgeRecord;
  for (std::size_t k = 0; k < g.n_edges; ++k) {
    const double* r = er + k * detail::kEdgeRecord;
    best = vmin(best, point_segment(p, splat<B>(r), splat<B>(r + 3), B(r[6])));
  }
  return vselect(inside, s, best);
}

/// Segment p0 + t d to the hull. Clipped against every face plane, the segment meets the hull iff
/// the interval left is not empty; then the value is min(0, plane values of its ends). Otherwise
/// the closest pair has an end point of the segment against a face it projects into, or a point
/// of the segment against a hull edge (a segment parallel to a face slides to one of those), so
/// the distance is the least of those face distances and segment-to-edge distances.
template <class B>
inline B hull_segment_value(const Vec3<B>& p0, const Vec3<B>& d, const B& inv_dd,
                            const detail::PreparedGeom& g, const double* faces,
                            const double* edges) {
  const B zero(0.0);
  const B one(1.0);
  const double* fr = faces + g.face_begin * detail::kFaceRecord;
  B t_in = zero;
  B t_out = one;
  B s0(-std::numeric_limits<double>::infinity());
  B s1 = s0;
  auto missed = zero > one;  // all false
  for (std::size_t f = 0; f < g.n_faces; ++f) {
    const double* r = fr + f * detail::kFaceRecord;
    const Vec3<B> n = splat<B>(r);
    const B num = B(r[3]) - dot(p0, n);  // n . p0 <= d  <=>  num >= 0
    const B den = dot(d, n);
    s0 = vmax(s0, -num);
    s1 = vmax(s1, den - num);
    const auto parallel = den == zero;
    missed = missed || (parallel && (num < zero));
    const B t = num / vselect(parallel, one, den);
    t_in = vselect(den < zero, vmax(t_in, t), t_in);
    t_out = vselect(den > zero, vmin(t_out, t), t_out);
  }
  const auto meets = !missed && (t_in <= t_out);
  const B inner = vmin(zero, vmin(s0, s1));
  if (all_lanes(meets)) {
    return inner;
  }
  B best = hull_face_distance(p0, fr, g.n_faces, B(std::numeric_limits<double>::infinity()));
  best = hull_face_distance(add(p0, d), fr, g.n_faces, best);
  const double* er = edges + g.edge_begin * detail::kEdgeRecord;
  for (std::size_t k = 0; k < g.n_edges; ++k) {
    const double* r = er + k * detail::kEdgeRecord;
    best = vmin(best, segment_segment(p0, d, inv_dd, splat<B>(r), splat<B>(r + 3), B(r[6])));
  }
  return vselect(meets, inner, best);
}

// ---------------------------------------------------------------------------------------------
// One core against one geom, and the minimum over primitives and geoms

/// A robot primitive's core in some frame: the point p0, or the segment p0 + t d.
template <class B>
struct Core {
  Vec3<B> p0;
  Vec3<B> d;
  bool segment = false;
  double inv_dd = 0.0;  // 1 / |d|^2 (0 for a zero-length segment)
  int steps = 0;        // bisection halvings for this segment's length
};

/// An ellipsoid geom's least semi-axis (templated on the lane type only to keep each ISA's copy
/// apart).
template <class B>
inline double ellipsoid_min_axis(const detail::PreparedGeom& g) {
  return g.size[0] < g.size[1] ? (g.size[0] < g.size[2] ? g.size[0] : g.size[2])
                               : (g.size[1] < g.size[2] ? g.size[1] : g.size[2]);
}

/// The probe of the search along a segment (direction *dir) against ellipsoid g: exact values
/// solve from t = 0 and leave their root in `warm`; the bisection's slopes warm-start from it.
template <class B>
inline auto ellipsoid_probe(const detail::PreparedGeom& g, const Vec3<B>* dir, B& warm) {
  const double a_min = ellipsoid_min_axis<B>(g);
  return [&g, a_min, dir, &warm](const Vec3<B>& p, B* value) {
    B slope(0.0);
    if (value != nullptr) {
      B t(0.0);
      *value = ellipsoid_value(p, g.size, a_min, t, kEllipsoidNewtonSteps, dir, &slope);
      warm = t;
    } else {
      ellipsoid_value(p, g.size, a_min, warm, kEllipsoidWarmSteps, dir, &slope);
    }
    return slope;
  };
}

/// The core's signed value against geom g (the core in g's frame).
template <class B>
inline B core_value(const Core<B>& c, const detail::PreparedGeom& g, const double* faces,
                    const double* edges) {
  const Vec3<B> origin{B(0.0), B(0.0), B(0.0)};
  switch (g.type) {
    case ShapeType::box: {
      const Vec3<B> h = splat<B>(g.size);
      return c.segment ? segment_box_signed(c.p0, c.d, h) : point_box_signed(c.p0, h);
    }
    case ShapeType::sphere:
      return (c.segment ? point_segment(origin, c.p0, c.d, B(c.inv_dd)) : norm(c.p0)) -
             B(g.size[0]);
    case ShapeType::capsule: {
      const Vec3<B> a0{B(0.0), B(0.0), B(-g.size[1])};
      const Vec3<B> axis{B(0.0), B(0.0), B(2.0 * g.size[1])};
      const B inv_axis(0.25 / (g.size[1] * g.size[1]));
      return (c.segment ? segment_segment(c.p0, c.d, B(c.inv_dd), a0, axis, inv_axis)
                        : point_segment(c.p0, a0, axis, inv_axis)) -
             B(g.size[0]);
    }
    case ShapeType::cylinder: {
      const B radius(g.size[0]);
      const B half(g.size[1]);
      if (!c.segment) {
        return cylinder_value(c.p0, radius, half, static_cast<const Vec3<B>*>(nullptr),
                              static_cast<B*>(nullptr));
      }
      // Where the segment's nearest approach to the axis line is off the side (|xy| >= R there,
      // |z| <= a), the distance is |xy| - R there: the signed distance is >= |xy| - R everywhere.
      const B dd = c.d.x * c.d.x + c.d.y * c.d.y;
      const B ts = clamp01(-(c.p0.x * c.d.x + c.p0.y * c.d.y) / vselect(dd > B(0.0), dd, B(1.0)));
      const Vec3<B> ps = along(c.p0, ts, c.d);
      const B rs = vsqrt(ps.x * ps.x + ps.y * ps.y);
      const auto side = (rs >= radius) && (vabs(ps.z) <= half);
      if (all_lanes(side)) {
        return rs - radius;
      }
      const Vec3<B>* dir = &c.d;
      const auto probe = [&](const Vec3<B>& p, B* value) {
        B slope(0.0);
        const B v = cylinder_value(p, radius, half, dir, &slope);
        if (value != nullptr) {
          *value = v;
        }
        return slope;
      };
      return vselect(side, rs - radius, minimise_along<true>(c.p0, c.d, c.steps, probe));
    }
    case ShapeType::ellipsoid: {
      B warm(0.0);
      const auto probe = ellipsoid_probe(g, &c.d, warm);
      B t(0.0);
      return c.segment
                 ? minimise_along<false>(c.p0, c.d, c.steps, probe)
                 : ellipsoid_value(c.p0, g.size, ellipsoid_min_axis<B>(g), t, kEllipsoidNewtonSteps,
                                   static_cast<const Vec3<B>*>(nullptr), static_cast<B*>(nullptr));
    }
    case ShapeType::convex:
      return c.segment ? hull_segment_value(c.p0, c.d, B(c.inv_dd), g, faces, edges)
                       : hull_point_value(c.p0, g, faces, edges);
  }
  return B(std::numeric_limits<double>::quiet_NaN());
}

/// A primitive's core in the body frame f (sphere: its centre; capsule: its axis segment).
template <class B>
inline Core<B> core_in_body(const Primitive& prim, const Frame<B>& f) {
  Core<B> c;
  if (prim.type == PrimitiveType::capsule) {
    const double a = prim.size[1];
    const Vec3<B> end0{B(prim.pos[0] - a * prim.mat[2]), B(prim.pos[1] - a * prim.mat[5]),
                       B(prim.pos[2] - a * prim.mat[8])};
    const Vec3<B> axis{B(2.0 * a * prim.mat[2]), B(2.0 * a * prim.mat[5]),
                       B(2.0 * a * prim.mat[8])};
    c.p0 = to_local_point(f, end0);
    c.d = to_local_dir(f, axis);
    c.segment = true;
    c.steps = bisection_steps_for<B>(2.0 * a);
    c.inv_dd = a > 0.0 ? 0.25 / (a * a) : 0.0;
  } else {
    c.p0 = to_local_point(f, splat<B>(prim.pos));
    c.d = Vec3<B>{B(0.0), B(0.0), B(0.0)};
  }
  return c;
}

/// The same core in geom g's frame (g.rot maps geom to body; its transpose maps back).
template <class B>
inline Core<B> core_in_geom(const Core<B>& body_core, const detail::PreparedGeom& g) {
  const double* m = g.rot;
  const auto to_geom = [m](const Vec3<B>& v) {
    return Vec3<B>{B(m[0]) * v.x + B(m[3]) * v.y + B(m[6]) * v.z,
                   B(m[1]) * v.x + B(m[4]) * v.y + B(m[7]) * v.z,
                   B(m[2]) * v.x + B(m[5]) * v.y + B(m[8]) * v.z};
  };
  Core<B> c = body_core;
  c.p0 = to_geom(sub(body_core.p0, splat<B>(g.pos)));
  if (c.segment) {
    c.d = to_geom(body_core.d);
  }
  return c;
}

/// Distance from the core to the axis of geom g's bounding capsule (a segment inside g).
template <class B>
inline B axis_distance(const Core<B>& c, const detail::PreparedGeom& g) {
  const Vec3<B> a0 = splat<B>(g.axis0);
  if (g.axis[0] == 0.0 && g.axis[1] == 0.0 && g.axis[2] == 0.0) {
    return c.segment ? point_segment(a0, c.p0, c.d, B(c.inv_dd)) : norm(sub(c.p0, a0));
  }
  const Vec3<B> axis = splat<B>(g.axis);
  const B inv_axis(inverse_square<B>(g.axis));
  return c.segment ? segment_segment(c.p0, c.d, B(c.inv_dd), a0, axis, inv_axis)
                   : point_segment(c.p0, a0, axis, inv_axis);
}

/// The least upper bound of the value over primitives and geoms: min of q - r (q the core's
/// distance to the geom's bounding-capsule axis, r the primitive's radius).
template <class B>
B upper_bound(const ObjectDistanceArgs& a, const Frame<B>& f) {
  B best_upper(std::numeric_limits<double>::infinity());
  for (std::size_t k = 0; k < a.n_primitives; ++k) {
    const Core<B> body_core = core_in_body(a.primitives[k], f);
    for (std::size_t j = 0; j < a.n_geoms; ++j) {
      const B q = axis_distance(core_in_geom(body_core, a.geoms[j]), a.geoms[j]);
      best_upper = vmin(best_upper, q - B(a.primitives[k].size[0]));
    }
  }
  return best_upper;
}

/// One pose (the scalar reference; the SIMD kernel is object_chunk, the same steps per lane):
/// min over primitives and geoms. With q the distance from the core to a
/// geom's bounding-capsule axis (inside the geom), q - r bounds the value above and
/// q - r - radius below (also in penetration: see object_distance.cpp), so a pair whose lower
/// bound is above every upper bound, or not below the running minimum, is skipped (exact).
template <class B>
B object_lanes(const ObjectDistanceArgs& a, const Frame<B>& f) {
  constexpr double infinity = std::numeric_limits<double>::infinity();
  const B best_upper = upper_bound(a, f);
  B best(infinity);
  for (std::size_t k = 0; k < a.n_primitives; ++k) {
    const Primitive& prim = a.primitives[k];
    const Core<B> body_core = core_in_body(prim, f);
    for (std::size_t j = 0; j < a.n_geoms; ++j) {
      const detail::PreparedGeom& g = a.geoms[j];
      const Core<B> c = core_in_geom(body_core, g);
      const B lower = axis_distance(c, g) - B(prim.size[0] + g.radius + kCullSlack);
      if (all_lanes((lower > best_upper) || (lower >= best))) {
        continue;
      }
      best = vmin(best, core_value(c, g, a.faces, a.edges) - B(prim.size[0]));
    }
  }
  return best;
}

/// Poses per chunk of the SIMD kernel (object_chunk): a multiple of every batch width.
inline constexpr std::size_t kChunkPoses = 128;

/// Whether the SIMD kernel evaluates a geom type on compacted lanes (object_chunk): the types
/// whose value costs far more than the culling bound (iterative searches, hull features).
template <class B>
inline bool compacts(ShapeType t) {
  return t == ShapeType::ellipsoid || t == ShapeType::cylinder || t == ShapeType::convex;
}

/// The SIMD kernel on n <= kChunkPoses poses (pose: the 7 pose columns, padded to a whole
/// number of batches with real poses): out[i] = object_lanes of pose i, bit for bit. Each pose's
/// lane takes object_lanes' steps (the same bounds, the same pairs culled, the same values in
/// the same order), but the pairs are not evaluated batch by batch: where a costly geom type
/// (compacts) survives the culling on only some lanes of a batch, the surviving poses' cores
/// are gathered into full batches first, so that a batch never evaluates the search of a pose
/// that the scalar reference skips; a segment against an ellipsoid is taken in minimise_along's
/// two stages, the values at its ends on every survivor and then the search on the survivors
/// whose minimum may be inside, gathered again (42 % of them on tbe_bench_distance's poses). The
/// other types are evaluated on the batch and kept only on the surviving lanes.
template <class B>
void object_chunk(const ObjectDistanceArgs& a, const double (&pose)[7][kChunkPoses], std::size_t n,
                  double* out) {
  constexpr std::size_t width = B::size;
  constexpr double infinity = std::numeric_limits<double>::infinity();
  const std::size_t n_batches = (n + width - 1) / width;
  alignas(64) double upper[kChunkPoses];
  alignas(64) double best[kChunkPoses];
  alignas(64) double core[6][kChunkPoses];  // a pair's cores in the geom frame: p0, d
  alignas(64) double keep[kChunkPoses];
  alignas(64) double ends[kChunkPoses];  // an ellipsoid search's end values, and its warm start
  alignas(64) double warm[kChunkPoses];
  std::size_t list[kChunkPoses];
  std::size_t searching[kChunkPoses];
  const auto frame_at = [&pose](std::size_t o) {
    return make_frame(B::load_aligned(pose[0] + o), B::load_aligned(pose[1] + o),
                      B::load_aligned(pose[2] + o), B::load_aligned(pose[3] + o),
                      B::load_aligned(pose[4] + o), B::load_aligned(pose[5] + o),
                      B::load_aligned(pose[6] + o));
  };
  for (std::size_t o = 0; o < n_batches * width; o += width) {
    upper_bound(a, frame_at(o)).store_aligned(upper + o);
    B(infinity).store_aligned(best + o);
  }
  for (std::size_t k = 0; k < a.n_primitives; ++k) {
    const Primitive& prim = a.primitives[k];
    const B radius(prim.size[0]);
    for (std::size_t j = 0; j < a.n_geoms; ++j) {
      const detail::PreparedGeom& g = a.geoms[j];
      const bool compact = compacts<B>(g.type);
      Core<B> c;
      std::size_t m = 0;  // surviving poses of a costly type, in list
      for (std::size_t o = 0; o < n_batches * width; o += width) {
        c = core_in_geom(core_in_body(prim, frame_at(o)), g);
        const B lower = axis_distance(c, g) - B(prim.size[0] + g.radius + kCullSlack);
        B b = B::load_aligned(best + o);
        const auto survives = !((lower > B::load_aligned(upper + o)) || (lower >= b));
        if (!any_lane(survives)) {
          continue;
        }
        if (!compact) {
          b = vselect(survives, vmin(b, core_value(c, g, a.faces, a.edges) - radius), b);
          b.store_aligned(best + o);
          continue;
        }
        const B coords[6] = {c.p0.x, c.p0.y, c.p0.z, c.d.x, c.d.y, c.d.z};
        for (std::size_t v = 0; v < 6; ++v) {
          coords[v].store_aligned(core[v] + o);
        }
        vselect(survives, B(1.0), B(0.0)).store_aligned(keep + o);
        for (std::size_t l = 0; l < width && o + l < n; ++l) {
          if (keep[o + l] != 0.0) {
            list[m++] = o + l;
          }
        }
      }
      // A segment against an ellipsoid searches along it only where its minimum may be inside
      // (minimise_along): the ends first, then the search on those poses alone, gathered again.
      const bool two_stages = g.type == ShapeType::ellipsoid && c.segment;
      std::size_t n_searching = 0;
      // The survivors, a full batch at a time (the last one padded with its last survivor).
      alignas(64) double gathered[9][width];  // p0, d, best, and for a search its ends and warm
      const auto gather = [&](const std::size_t* from, std::size_t count, std::size_t s,
                              bool search) {
        for (std::size_t l = 0; l < width; ++l) {
          const std::size_t i = from[s + l < count ? s + l : count - 1];
          for (std::size_t v = 0; v < 6; ++v) {
            gathered[v][l] = core[v][i];
          }
          gathered[6][l] = best[i];
          if (search) {
            gathered[7][l] = ends[i];
            gathered[8][l] = warm[i];
          }
        }
        c.p0 = {B::load_aligned(gathered[0]), B::load_aligned(gathered[1]),
                B::load_aligned(gathered[2])};
        c.d = {B::load_aligned(gathered[3]), B::load_aligned(gathered[4]),
               B::load_aligned(gathered[5])};
      };
      const auto scatter_best = [&](const std::size_t* to, std::size_t count, std::size_t s,
                                    const B& value) {
        vmin(B::load_aligned(gathered[6]), value - radius).store_aligned(gathered[6]);
        for (std::size_t l = 0; l < width && s + l < count; ++l) {
          best[to[s + l]] = gathered[6][l];
        }
      };
      for (std::size_t s = 0; s < m; s += width) {
        gather(list, m, s, false);
        if (!two_stages) {
          scatter_best(list, m, s, core_value(c, g, a.faces, a.edges));
          continue;
        }
        B t(0.0);
        const AlongEnds<B> e = along_ends(c.p0, c.d, ellipsoid_probe(g, &c.d, t));
        alignas(64) double inside[width];
        vselect(e.interior, B(1.0), B(0.0)).store_aligned(inside);
        e.value.store_aligned(gathered[7]);
        t.store_aligned(gathered[8]);
        const B b = vmin(B::load_aligned(gathered[6]), e.value - radius);
        b.store_aligned(gathered[6]);
        for (std::size_t l = 0; l < width && s + l < m; ++l) {
          const std::size_t i = list[s + l];
          if (inside[l] != 0.0) {
            ends[i] = gathered[7][l];
            warm[i] = gathered[8][l];
            searching[n_searching++] = i;
          } else {
            best[i] = gathered[6][l];
          }
        }
      }
      for (std::size_t s = 0; s < n_searching; s += width) {
        gather(searching, n_searching, s, true);
        B t = B::load_aligned(gathered[8]);
        const AlongEnds<B> e{B::load_aligned(gathered[7]), B(0.0) == B(0.0)};
        scatter_best(searching, n_searching, s,
                     search_along<false>(c.p0, c.d, c.steps, ellipsoid_probe(g, &c.d, t), e));
      }
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = best[i];
  }
}

}  // namespace body
}  // namespace tbe::kernels::simd
