#include "tbe/engine/core/object_geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "tbe/engine/core/angles.hpp"

namespace tbe {
namespace {

using kernels::ObjectGeom;
using kernels::ShapeType;
using Vec3 = std::array<double, 3>;
using Quat = std::array<double, 4>;

Quat multiply(const Quat& a, const Quat& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
          a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
          a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

// The rotation matrix of a unit quaternion (w x y z), row-major.
using Rot = std::array<Vec3, 3>;
Rot rotation(const Quat& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
           {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
           {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

Vec3 apply(const Rot& r, const Vec3& v) {
  return {r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
          r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
          r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2]};
}

Vec3 apply_transposed(const Rot& r, const Vec3& v) {
  return {r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
          r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
          r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2]};
}

double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// One geom placed in the world: its centre and its rotation (geom-local -> world).
struct Placed {
  const ObjectGeom* geom;
  Vec3 centre;
  Rot rot;
};

std::vector<Placed> place(const kernels::ObjectShape& shape, const Pose& pose) {
  const Rot body = rotation(pose.quat);
  std::vector<Placed> out;
  for (const ObjectGeom& g : shape.geoms()) {
    const Vec3 off = apply(body, g.pos);
    out.push_back({&g,
                   {pose.pos[0] + off[0], pose.pos[1] + off[1], pose.pos[2] + off[2]},
                   rotation(multiply(pose.quat, g.quat))});
  }
  return out;
}

bool polytope(const ObjectGeom& g) {
  return g.type == ShapeType::box || g.type == ShapeType::convex;
}

// max over the geom's points x (geom frame) of w . x.
double local_support(const ObjectGeom& g, const Vec3& w) {
  const auto& s = g.size;
  switch (g.type) {
    case ShapeType::box:
      return s[0] * std::abs(w[0]) + s[1] * std::abs(w[1]) + s[2] * std::abs(w[2]);
    case ShapeType::sphere:
      return s[0] * std::sqrt(dot(w, w));
    case ShapeType::capsule:
      return s[1] * std::abs(w[2]) + s[0] * std::sqrt(dot(w, w));
    case ShapeType::cylinder:
      return s[1] * std::abs(w[2]) + s[0] * std::hypot(w[0], w[1]);
    case ShapeType::ellipsoid:
      return std::sqrt(s[0] * s[0] * w[0] * w[0] + s[1] * s[1] * w[1] * w[1] +
                       s[2] * s[2] * w[2] * w[2]);
    case ShapeType::convex: {
      double h = -std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k + 2 < g.vertices.size(); k += 3) {
        h = std::max(h, w[0] * g.vertices[k] + w[1] * g.vertices[k + 1] + w[2] * g.vertices[k + 2]);
      }
      return h;
    }
  }
  return 0;
}

double support(const std::vector<Placed>& placed, const Vec3& v) {
  double h = -std::numeric_limits<double>::infinity();
  for (const Placed& p : placed) {
    h = std::max(h, dot(v, p.centre) + local_support(*p.geom, apply_transposed(p.rot, v)));
  }
  return h;
}

double cross(const Point2& o, const Point2& a, const Point2& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

// The convex hull, counter-clockwise from the lowest-x (then lowest-y) point, without collinear
// points (Andrew's monotone chain).
std::vector<Point2> convex_hull(std::vector<Point2> pts) {
  std::sort(pts.begin(), pts.end());
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  if (pts.size() < 3) return pts;
  std::vector<Point2> h(2 * pts.size());
  std::size_t k = 0;
  for (const Point2& p : pts) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p) <= 0) --k;
    h[k++] = p;
  }
  const std::size_t lower = k + 1;
  for (std::size_t i = pts.size() - 1; i-- > 0;) {
    while (k >= lower && cross(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
    h[k++] = pts[i];
  }
  h.resize(k - 1);
  return h;
}

double segment_distance(const Point2& a, const Point2& b, const Point2& p) {
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  const double len2 = dx * dx + dy * dy;
  double t = len2 > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p[0] - (a[0] + t * dx), p[1] - (a[1] + t * dy));
}

}  // namespace

double horizontal_support(const kernels::ObjectShape& shape, const Pose& pose, const Point2& u) {
  return support(place(shape, pose), {u[0], u[1], 0.0});
}

double horizontal_width(const kernels::ObjectShape& shape, const Pose& pose, const Point2& u) {
  const auto placed = place(shape, pose);
  return support(placed, {u[0], u[1], 0.0}) + support(placed, {-u[0], -u[1], 0.0});
}

std::vector<Point2> footprint(const kernels::ObjectShape& shape, const Pose& pose) {
  std::vector<Point2> pts;
  const double yaw = yaw_of(pose.quat);
  for (const Placed& p : place(shape, pose)) {
    const ObjectGeom& g = *p.geom;
    const auto add = [&](const Vec3& local) {
      const Vec3 x = apply(p.rot, local);
      pts.push_back({p.centre[0] + x[0], p.centre[1] + x[1]});
    };
    if (g.type == ShapeType::box) {
      for (int c = 0; c < 8; ++c) {
        add({(c & 1 ? 1 : -1) * g.size[0], (c & 2 ? 1 : -1) * g.size[1],
             (c & 4 ? 1 : -1) * g.size[2]});
      }
    } else if (g.type == ShapeType::convex) {
      for (std::size_t k = 0; k + 2 < g.vertices.size(); k += 3) {
        add({g.vertices[k], g.vertices[k + 1], g.vertices[k + 2]});
      }
    } else {
      // kFootprintSamples points evenly spread on outlines that project onto the geom's:
      // a sphere's (and a capsule's ends') circle of radius r in the plane, a cylinder's two
      // rims, an ellipsoid's projected ellipse c + M (cos t, sin t), M the symmetric square root
      // of (P A)(P A)^T, A = R diag(size), P the projection onto xy. The angles in the plane
      // start at the body's yaw, so the samples turn with it.
      const auto& sz = g.size;
      const auto ring = [&](const Vec3& centre_local, const std::array<double, 4>& m) {
        const Vec3 c = apply(p.rot, centre_local);
        for (int k = 0; k < kFootprintSamples; ++k) {
          const double a = yaw + 2.0 * std::numbers::pi * k / kFootprintSamples;
          const double ca = std::cos(a), sa = std::sin(a);
          pts.push_back({p.centre[0] + c[0] + m[0] * ca + m[1] * sa,
                         p.centre[1] + c[1] + m[2] * ca + m[3] * sa});
        }
      };
      const std::array<double, 4> circle{sz[0], 0, 0, sz[0]};
      if (g.type == ShapeType::sphere) {
        ring({0, 0, 0}, circle);
      } else if (g.type == ShapeType::capsule) {
        ring({0, 0, -sz[1]}, circle);
        ring({0, 0, sz[1]}, circle);
      } else if (g.type == ShapeType::cylinder) {
        for (const double end : {-sz[1], sz[1]}) {
          for (int k = 0; k < kFootprintSamples; ++k) {
            const double a = 2.0 * std::numbers::pi * k / kFootprintSamples;
            add({sz[0] * std::cos(a), sz[0] * std::sin(a), end});
          }
        }
      } else {  // ellipsoid
        double s00 = 0, s01 = 0, s11 = 0;
        for (int j = 0; j < 3; ++j) {
          const double a0 = p.rot[0][j] * sz[j], a1 = p.rot[1][j] * sz[j];
          s00 += a0 * a0, s01 += a0 * a1, s11 += a1 * a1;
        }
        const double root_det = std::sqrt(std::max(s00 * s11 - s01 * s01, 0.0));
        const double t = std::sqrt(s00 + s11 + 2 * root_det);
        ring({0, 0, 0}, {(s00 + root_det) / t, s01 / t, s01 / t, (s11 + root_det) / t});
      }
    }
  }
  return convex_hull(std::move(pts));
}

std::vector<Point2> planar_footprint(const kernels::ObjectShape& shape,
                                     const std::array<double, 4>& quat) {
  return footprint(shape, {{0, 0, 0}, with_yaw(-yaw_of(quat), quat)});
}

NarrowestWidth narrowest_width(const kernels::ObjectShape& shape, const Pose& pose) {
  const auto placed = place(shape, pose);
  const auto width = [&](double a) {
    const double c = std::cos(a), s = std::sin(a);
    return support(placed, {c, s, 0.0}) + support(placed, {-c, -s, 0.0});
  };
  const double pi = std::numbers::pi;
  // Candidates: across every footprint edge (where a polytope's minimum lies) and evenly
  // spread directions, each angle in [0, pi).
  std::vector<double> angles;
  const std::vector<Point2> poly = footprint(shape, pose);
  for (std::size_t i = 0; poly.size() >= 2 && i < poly.size(); ++i) {
    const Point2& a = poly[i];
    const Point2& b = poly[(i + 1) % poly.size()];
    double t = std::atan2(-(b[0] - a[0]), b[1] - a[1]);
    if (t < 0) t += pi;
    angles.push_back(t >= pi ? t - pi : t);
  }
  constexpr int kSpread = 2 * kFootprintSamples;
  for (int k = 0; k < kSpread; ++k) angles.push_back(pi * k / kSpread);
  std::sort(angles.begin(), angles.end());
  std::vector<double> widths;
  for (const double a : angles) widths.push_back(width(a));
  const double best_w0 = *std::min_element(widths.begin(), widths.end());
  const double widest = *std::max_element(widths.begin(), widths.end());
  // Ties (a square's two sides): the direction turned least from the pose's x axis, so that the
  // choice turns with the body.
  const double yaw = yaw_of(pose.quat);
  const auto from_x = [&](double a) { return a - yaw - pi * std::floor((a - yaw) / pi); };
  double best = 0, best_w = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < angles.size(); ++i) {
    if (widths[i] > best_w0 + 1e-12) continue;
    if (best_w == std::numeric_limits<double>::infinity() ||
        from_x(angles[i]) < from_x(best) - 1e-9) {
      best = angles[i], best_w = widths[i];
    }
  }
  NarrowestWidth out;
  if (widest - best_w0 <= 1e-9) {
    out.width = best_w;
    out.direction = {-std::sin(yaw), std::cos(yaw)};
    out.round = true;
    return out;
  }
  if (std::any_of(placed.begin(), placed.end(),
                  [](const Placed& p) { return !polytope(*p.geom); })) {
    // A curved geom's minimum may lie between the candidates: golden-section refinement within
    // one spread step either side, kept only where it is narrower.
    const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
    double lo = best - pi / kSpread, hi = best + pi / kSpread;
    double x1 = hi - phi * (hi - lo), x2 = lo + phi * (hi - lo);
    double w1 = width(x1), w2 = width(x2);
    while (hi - lo > 1e-9) {
      if (w1 < w2) {
        hi = x2, x2 = x1, w2 = w1;
        x1 = hi - phi * (hi - lo), w1 = width(x1);
      } else {
        lo = x1, x1 = x2, w1 = w2;
        x2 = lo + phi * (hi - lo), w2 = width(x2);
      }
    }
    const double a = 0.5 * (lo + hi), w = width(a);
    if (w < best_w) best = a, best_w = w;
    best = std::remainder(best - 0.5 * pi, pi) + 0.5 * pi;  // into [0, pi)
    if (best >= pi) best -= pi;
  }
  out.width = best_w;
  out.direction = {std::cos(best), std::sin(best)};
  return out;
}

VerticalExtent vertical_extent(const kernels::ObjectShape& shape, const Pose& pose) {
  const auto placed = place(shape, pose);
  return {-support(placed, {0, 0, -1}), support(placed, {0, 0, 1})};
}

PlanarTurn planar_turn(const std::array<double, 4>& from, const std::array<double, 4>& to) {
  Quat r = multiply(to, {from[0], -from[1], -from[2], -from[3]});
  if (r[0] < 0) r = {-r[0], -r[1], -r[2], -r[3]};
  return {wrap_angle(2.0 * std::atan2(r[3], r[0])),
          std::abs(r[1]) <= 1e-9 && std::abs(r[2]) <= 1e-9};
}

double polygon_support(const std::vector<Point2>& poly, const Point2& u) {
  double h = -std::numeric_limits<double>::infinity();
  for (const Point2& p : poly) h = std::max(h, u[0] * p[0] + u[1] * p[1]);
  return h;
}

double polygon_distance(const std::vector<Point2>& poly, const Point2& p) {
  const std::size_t n = poly.size();
  if (n == 1) return std::hypot(p[0] - poly[0][0], p[1] - poly[0][1]);
  bool inside = n >= 3;
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    const Point2& a = poly[i];
    const Point2& b = poly[(i + 1) % n];
    if (cross(a, b, p) < 0) inside = false;
    d = std::min(d, segment_distance(a, b, p));
  }
  return inside ? 0.0 : d;
}

}  // namespace tbe
