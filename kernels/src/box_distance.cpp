// Primitive-to-box signed distances: argument checks, the scalar reference and the run-time
// dispatch of the SIMD kernel (simd::BoxDistanceKernel, whose body is in arch/kernel_bodies.hpp).
//
// Why these formulas are exact.
//  * Everything is done in the frame of one box (centred, axis-aligned, half-sizes h), where the
//    signed distance of a point p is |max(q, 0)| + min(max_i q_i, 0) with q = |p| - h.
//  * Segment p(t) = p0 + t d, t in [0, 1]: the squared outside distance
//    g(t) = sum_i e_i(t)^2, e_i = p_i - clamp(p_i, -h_i, h_i), is convex and C1, and
//    g'(t) / 2 = sum_i d_i e_i(t) is non-decreasing and piecewise linear with kinks only where a
//    coordinate crosses -h_i or +h_i (at most six kinks; at its own kink an axis' term d_i e_i
//    is exactly 0, so only the other two axes are evaluated there). If g'(0) > 0 the minimum is
//    at t = 0, if g'(1) <= 0 at t = 1; otherwise take L = the largest of {0, kinks in (0, 1)}
//    with g' <= 0 and R = the smallest of {1, kinks in (0, 1)} with g' > 0: no kink lies
//    strictly between them, so g' is linear on [L, R] and its root is found by one
//    interpolation, exactly up to rounding. The
//    distance is then evaluated at that point of the segment (so it is never below the truth by
//    more than rounding, and a small error in t changes it only to second order).
//  * Box A to box B: if they are disjoint, one point of a closest pair lies on an edge of A or of
//    B (face-face and face-edge contacts always include an edge point, vertex-face contacts a
//    vertex), so the distance is the minimum over the 12 + 12 edge segments of the segment-to-
//    other-box distance. If they intersect, some edge of one meets the other (the boundaries cross
//    along curves that end on edges, or one box contains the other), so that minimum is 0.
//  * Penetration values: the segment's core value is min(unsigned distance, signed distance of
//    its end points); a box's is min(edge distances, signed distances of its vertices). Both are
//    exact when separated and <= 0 otherwise, and do not depend on which minimiser a zero-distance
//    segment has (so the scalar and SIMD paths agree there too).
//  * Culling (exact: the minimum is unchanged). With c the box centre, |h| its half-diagonal, r
//    the capsule radius and q the distance from c to the primitive's core (capsule segment or
//    hand box): value <= q - r (c lies in the box; for boxes r = 0), and value >= q - r - |h|,
//    also in penetration (a point p of the box at depth d satisfies |p - c| + d <= |h|, because
//    the ball of radius d around p lies in the box). A sphere is computed exactly first; a
//    capsule or box whose lower bound exceeds the smallest upper bound, or is not below the
//    running minimum, cannot be the minimum and is skipped.

#include "tbe/kernels/box_distance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "distance_checks.hpp"
#include "simd/dispatch.hpp"

namespace tbe::kernels {
namespace detail {
namespace {

[[noreturn]] void fail_primitive(const char* kernel, std::size_t index, const char* what) {
  throw std::invalid_argument(std::string(kernel) + ": primitive " + std::to_string(index) + ": " +
                              what);
}

void check_primitive(const char* kernel, const Primitive& p, std::size_t index) {
  int n_sizes = 0;
  switch (p.type) {
    case PrimitiveType::sphere:
      n_sizes = 1;
      break;
    case PrimitiveType::capsule:
      n_sizes = 2;
      break;
    case PrimitiveType::box:
      n_sizes = 3;
      break;
    default:
      fail_primitive(kernel, index, "unknown type");
  }
  for (int i = 0; i < n_sizes; ++i) {
    if (!(std::isfinite(p.size[i]) && p.size[i] >= 0.0)) {
      fail_primitive(kernel, index, "size must be finite and >= 0");
    }
  }
  for (double v : p.pos) {
    if (!std::isfinite(v)) {
      fail_primitive(kernel, index, "position must be finite");
    }
  }
  // Rotation: R R^T = I to 1e-6 and det(R) > 0.
  const double* m = p.mat;
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) {
      const double rr =
          m[3 * i] * m[3 * j] + m[3 * i + 1] * m[3 * j + 1] + m[3 * i + 2] * m[3 * j + 2];
      if (!(std::abs(rr - (i == j ? 1.0 : 0.0)) <= 1e-6)) {
        fail_primitive(kernel, index, "mat is not a rotation matrix");
      }
    }
  }
  const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                     m[2] * (m[3] * m[7] - m[4] * m[6]);
  if (!(det > 0.0)) {
    fail_primitive(kernel, index, "mat is not a rotation matrix");
  }
}

}  // namespace

void check_pose_columns(const char* kernel, const BoxPoses& poses, std::size_t n) {
  const std::span<const double> columns[7] = {poses.x,  poses.y,  poses.z, poses.qw,
                                              poses.qx, poses.qy, poses.qz};
  for (const auto& column : columns) {
    if (column.size() != n) {
      throw std::invalid_argument(
          std::string(kernel) + ": every box column must have the length of distance (" +
          std::to_string(n) + "), one has " + std::to_string(column.size()));
    }
  }
}

void check_primitives(const char* kernel, std::span<const Primitive> primitives) {
  for (std::size_t k = 0; k < primitives.size(); ++k) {
    check_primitive(kernel, primitives[k], k);
  }
}

}  // namespace detail

namespace {

using simd::BoxDistanceArgs;

// ---------------------------------------------------------------------------------------------
// Argument checks

[[noreturn]] void fail(const std::string& what) {
  throw std::invalid_argument("box_distance: " + what);
}

bool finite_non_negative(double v) {
  return std::isfinite(v) && v >= 0.0;
}

BoxDistanceArgs make_args(std::span<const Primitive> primitives,
                          const std::array<double, 3>& half_size, const BoxPoses& boxes,
                          std::span<double> distance) {
  const std::size_t n = distance.size();
  detail::check_pose_columns("box_distance", boxes, n);
  for (double h : half_size) {
    if (!finite_non_negative(h)) {
      fail("half_size must be finite and >= 0");
    }
  }
  detail::check_primitives("box_distance", primitives);
  BoxDistanceArgs args;
  args.primitives = primitives.data();
  args.n_primitives = primitives.size();
  std::copy(half_size.begin(), half_size.end(), args.half);
  detail::set_pose_columns(args, boxes, distance);
  return args;
}

// ---------------------------------------------------------------------------------------------
// Scalar reference

struct Vec3 {
  double x, y, z;
};

Vec3 operator+(const Vec3& a, const Vec3& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
Vec3 operator-(const Vec3& a, const Vec3& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
double dot(const Vec3& a, const Vec3& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}

// A box: centre c and local axes e0, e1, e2 (columns of its rotation), in the world.
struct Frame {
  Vec3 c, e0, e1, e2;
};

Vec3 to_local_dir(const Frame& f, const Vec3& v) {
  return {dot(f.e0, v), dot(f.e1, v), dot(f.e2, v)};
}
Vec3 to_local_point(const Frame& f, const Vec3& p) {
  return to_local_dir(f, p - f.c);
}

double clamp01(double t) {
  return std::min(std::max(t, 0.0), 1.0);
}

double point_box_signed(const Vec3& p, const Vec3& h) {
  const double qx = std::abs(p.x) - h.x;
  const double qy = std::abs(p.y) - h.y;
  const double qz = std::abs(p.z) - h.z;
  const double ox = std::max(qx, 0.0);
  const double oy = std::max(qy, 0.0);
  const double oz = std::max(qz, 0.0);
  const double inside = std::min(std::max(qx, std::max(qy, qz)), 0.0);
  return std::sqrt(ox * ox + oy * oy + oz * oz) + inside;
}

double excess(double p, double h) {
  return p - std::min(std::max(p, -h), h);
}

double half_slope(const Vec3& p0, const Vec3& d, const Vec3& h, double t) {
  return d.x * excess(p0.x + t * d.x, h.x) + d.y * excess(p0.y + t * d.y, h.y) +
         d.z * excess(p0.z + t * d.z, h.z);
}

double outside_distance_at(const Vec3& p0, const Vec3& d, const Vec3& h, double t) {
  const double ex = excess(p0.x + t * d.x, h.x);
  const double ey = excess(p0.y + t * d.y, h.y);
  const double ez = excess(p0.z + t * d.z, h.z);
  return std::sqrt(ex * ex + ey * ey + ez * ez);
}

double segment_box_unsigned(const Vec3& p0, const Vec3& d, const Vec3& h) {
  const double g0 = half_slope(p0, d, h, 0.0);
  if (g0 > 0.0) {
    return outside_distance_at(p0, d, h, 0.0);
  }
  const double g1 = half_slope(p0, d, h, 1.0);
  if (g1 <= 0.0) {
    return outside_distance_at(p0, d, h, 1.0);
  }
  double left = 0.0;
  double g_left = g0;
  double right = 1.0;
  double g_right = g1;
  // Kinks strictly inside (0, 1); at its own kink an axis' term of the slope is exactly 0.
  const double p[3] = {p0.x, p0.y, p0.z};
  const double dir[3] = {d.x, d.y, d.z};
  const double half[3] = {h.x, h.y, h.z};
  for (int i = 0; i < 3; ++i) {
    if (!(std::abs(dir[i]) > 1e-300)) {
      continue;  // this coordinate never crosses a face plane
    }
    const int j = (i + 1) % 3;
    const int k = (i + 2) % 3;
    const double inv = 1.0 / dir[i];
    for (double side : {-half[i], half[i]}) {
      const double t = (side - p[i]) * inv;
      if (!(t > 0.0 && t < 1.0)) {
        continue;
      }
      const double g =
          dir[j] * excess(p[j] + t * dir[j], half[j]) + dir[k] * excess(p[k] + t * dir[k], half[k]);
      if (g <= 0.0) {
        if (t >= left) {
          left = t;
          g_left = g;
        }
      } else if (t <= right) {
        right = t;
        g_right = g;
      }
    }
  }
  const double t = clamp01(left - g_left * (right - left) / (g_right - g_left));
  return outside_distance_at(p0, d, h, t);
}

double segment_box_signed(const Vec3& p0, const Vec3& d, const Vec3& h) {
  return std::min(segment_box_unsigned(p0, d, h),
                  std::min(point_box_signed(p0, h), point_box_signed(p0 + d, h)));
}

// Box with centre t and half-edge vectors u[k], in the frame of the box h: min over its vertices
// (signed) and edges (unsigned) of the distance to that box.
double box_edges_to_box(const Vec3& t, const Vec3 (&u)[3], const Vec3& h) {
  double best = std::numeric_limits<double>::infinity();
  Vec3 vertex[8];
  for (int i = 0; i < 8; ++i) {
    vertex[i] = t;
    for (int k = 0; k < 3; ++k) {
      vertex[i] = (i & (1 << k)) != 0 ? vertex[i] + u[k] : vertex[i] - u[k];
    }
    best = std::min(best, point_box_signed(vertex[i], h));
  }
  for (int k = 0; k < 3; ++k) {
    const Vec3 edge = u[k] + u[k];
    for (int i = 0; i < 8; ++i) {
      if ((i & (1 << k)) == 0) {
        best = std::min(best, segment_box_unsigned(vertex[i], edge, h));
      }
    }
  }
  return best;
}

double norm(const Vec3& v) {
  return std::sqrt(dot(v, v));
}

Frame make_frame(double cx, double cy, double cz, double w, double x, double y, double z) {
  const double s = 2.0 / (w * w + x * x + y * y + z * z);
  Frame f;
  f.c = {cx, cy, cz};
  f.e0 = {1.0 - s * (y * y + z * z), s * (x * y + w * z), s * (x * z - w * y)};
  f.e1 = {s * (x * y - w * z), 1.0 - s * (x * x + z * z), s * (y * z + w * x)};
  f.e2 = {s * (x * z + w * y), s * (y * z - w * x), 1.0 - s * (x * x + y * y)};
  return f;
}

// Bounds of a capsule's or a box primitive's value: lower <= value <= upper (see the culling
// note at the top).
void primitive_bounds(const Primitive& prim, const Frame& f, double h_radius, double& lower,
                      double& upper) {
  const Vec3 rel = f.c - Vec3{prim.pos[0], prim.pos[1], prim.pos[2]};
  if (prim.type == PrimitiveType::capsule) {
    const double a = prim.size[1];
    const Vec3 axis{prim.mat[2], prim.mat[5], prim.mat[8]};
    const double t = std::min(std::max(dot(rel, axis), -a), a);
    const Vec3 off{rel.x - t * axis.x, rel.y - t * axis.y, rel.z - t * axis.z};
    upper = std::sqrt(dot(off, off)) - prim.size[0];
  } else {
    double sq = 0.0;
    for (int k = 0; k < 3; ++k) {
      const Vec3 ax{prim.mat[k], prim.mat[3 + k], prim.mat[6 + k]};
      const double e = std::max(std::abs(dot(ax, rel)) - prim.size[k], 0.0);
      sq = sq + e * e;
    }
    upper = std::sqrt(sq);
  }
  lower = upper - h_radius;
}

double capsule_box(const Primitive& prim, const Frame& f, const Vec3& h) {
  const double r = prim.size[0];
  const double a = prim.size[1];
  // Axis = local z = column 2 of the row-major matrix.
  const Vec3 axis{2.0 * a * prim.mat[2], 2.0 * a * prim.mat[5], 2.0 * a * prim.mat[8]};
  const Vec3 end0{prim.pos[0] - a * prim.mat[2], prim.pos[1] - a * prim.mat[5],
                  prim.pos[2] - a * prim.mat[8]};
  return segment_box_signed(to_local_point(f, end0), to_local_dir(f, axis), h) - r;
}

double box_box(const Primitive& prim, const Frame& f, const Vec3& h) {
  const Vec3 offset = Vec3{prim.pos[0], prim.pos[1], prim.pos[2]} - f.c;
  const Vec3 hh{prim.size[0], prim.size[1], prim.size[2]};
  const Vec3 ax[3] = {{prim.mat[0], prim.mat[3], prim.mat[6]},
                      {prim.mat[1], prim.mat[4], prim.mat[7]},
                      {prim.mat[2], prim.mat[5], prim.mat[8]}};
  const Vec3 e[3] = {f.e0, f.e1, f.e2};
  const double bh[3] = {hh.x, hh.y, hh.z};
  const double bp[3] = {h.x, h.y, h.z};
  double m[3][3];  // m[j][k] = e_j . a_k
  for (int j = 0; j < 3; ++j) {
    for (int k = 0; k < 3; ++k) {
      m[j][k] = dot(e[j], ax[k]);
    }
  }
  Vec3 u[3];  // hand half-edges in the particle frame
  Vec3 v[3];  // particle half-edges in the hand frame
  for (int k = 0; k < 3; ++k) {
    u[k] = {m[0][k] * bh[k], m[1][k] * bh[k], m[2][k] * bh[k]};
    v[k] = {m[k][0] * bp[k], m[k][1] * bp[k], m[k][2] * bp[k]};
  }
  const Vec3 hand_in_particle = to_local_dir(f, offset);
  const Vec3 particle_in_hand{-dot(ax[0], offset), -dot(ax[1], offset), -dot(ax[2], offset)};
  return std::min(box_edges_to_box(hand_in_particle, u, h),
                  box_edges_to_box(particle_in_hand, v, hh));
}

void run_scalar(const BoxDistanceArgs& args) {
  const Vec3 h{args.half[0], args.half[1], args.half[2]};
  const double h_radius = norm(h);
  constexpr double infinity = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < args.n; ++i) {
    const Frame f =
        make_frame(args.x[i], args.y[i], args.z[i], args.qw[i], args.qx[i], args.qy[i], args.qz[i]);
    // Spheres exactly; the best upper bound of the others.
    double best = infinity;
    double best_upper = infinity;
    for (std::size_t k = 0; k < args.n_primitives; ++k) {
      const Primitive& prim = args.primitives[k];
      if (prim.type == PrimitiveType::sphere) {
        best = std::min(
            best, point_box_signed(to_local_point(f, {prim.pos[0], prim.pos[1], prim.pos[2]}), h) -
                      prim.size[0]);
      } else {
        double lower = 0.0;
        double upper = 0.0;
        primitive_bounds(prim, f, h_radius, lower, upper);
        best_upper = std::min(best_upper, upper);
      }
    }
    // Capsules, then boxes, unless their lower bound cannot win (the order of the SIMD path).
    for (PrimitiveType type : {PrimitiveType::capsule, PrimitiveType::box}) {
      for (std::size_t k = 0; k < args.n_primitives; ++k) {
        const Primitive& prim = args.primitives[k];
        if (prim.type != type) {
          continue;
        }
        double lower = 0.0;
        double upper = 0.0;
        primitive_bounds(prim, f, h_radius, lower, upper);
        if (lower > best_upper || lower >= best) {
          continue;
        }
        best = std::min(
            best, type == PrimitiveType::capsule ? capsule_box(prim, f, h) : box_box(prim, f, h));
      }
    }
    args.distance[i] = best;
  }
}

}  // namespace

void box_distance(std::span<const Primitive> primitives, const std::array<double, 3>& half_size,
                  const BoxPoses& boxes, std::span<double> distance, Isa isa) {
  const BoxDistanceArgs args = make_args(primitives, half_size, boxes, distance);
  if (isa == Isa::scalar) {
    run_scalar(args);
    return;
  }
  simd::call<simd::BoxDistanceKernel>(isa, "box_distance", args);
}

void box_distance_scalar(std::span<const Primitive> primitives,
                         const std::array<double, 3>& half_size, const BoxPoses& boxes,
                         std::span<double> distance) {
  run_scalar(make_args(primitives, half_size, boxes, distance));
}

}  // namespace tbe::kernels
