// Robot primitives to an object of geoms (issue 34): the SIMD kernel against the scalar reference
// on every instruction set this CPU has, both against an independent oracle written here (closest
// point projections: box and cylinder by clamping, ellipsoid by bisection on the Lagrange
// equation, hull by Ericson's closest point on each triangle; segments by golden section) and
// against dense sampling of both surfaces; the sign at near-touching radii, the box kernel's own
// bits for a centred box, the hull's structure, and the argument checks.

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <doctest/doctest.h>

#include "kernels/kernel_test_support.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace {

using tbe::kernels::Isa;
using tbe::kernels::object_distance;
using tbe::kernels::object_distance_scalar;
using tbe::kernels::ObjectGeom;
using tbe::kernels::ObjectPoses;
using tbe::kernels::ObjectShape;
using tbe::kernels::Primitive;
using tbe::kernels::PrimitiveType;
using tbe::kernels::ShapeType;
namespace kt = tbe::kernels::test;

// ----------------------------------------------------------------------------------------------
// Test-local geometry (independent of the kernel's code)

using tbe::kernels::test::cross;
using tbe::kernels::test::dot;
using tbe::kernels::test::norm;
using tbe::kernels::test::V3;

using Quat = std::array<double, 4>;  // w, x, y, z

Quat random_quat(std::mt19937_64& g) {
  std::normal_distribution<double> n;
  Quat q{n(g), n(g), n(g), n(g)};
  const double s = 1.0 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& v : q) v *= s;
  return q;
}

// Rotate v by unit q (local -> parent), and back.
V3 rotate(const Quat& q, V3 v) {
  const V3 u{q[1], q[2], q[3]};
  const V3 t = 2.0 * cross(u, v);
  return v + q[0] * t + cross(u, t);
}
V3 unrotate(const Quat& q, V3 v) {
  return rotate({q[0], -q[1], -q[2], -q[3]}, v);
}

V3 random_in(std::mt19937_64& g, double h) {
  return {kt::uniform(g, -h, h), kt::uniform(g, -h, h), kt::uniform(g, -h, h)};
}

// Closest point of a convex geom (in its frame) to p; p itself when inside.
using Projector = V3 (*)(const ObjectGeom&, V3);

double clampd(double v, double lo, double hi) {
  return std::min(std::max(v, lo), hi);
}

V3 project_box(const ObjectGeom& g, V3 p) {
  return {clampd(p.x, -g.size[0], g.size[0]), clampd(p.y, -g.size[1], g.size[1]),
          clampd(p.z, -g.size[2], g.size[2])};
}

V3 project_sphere(const ObjectGeom& g, V3 p) {
  const double r = norm(p);
  return r <= g.size[0] ? p : (g.size[0] / r) * p;
}

V3 project_capsule(const ObjectGeom& g, V3 p) {
  const V3 axis{0.0, 0.0, clampd(p.z, -g.size[1], g.size[1])};
  const V3 off = p - axis;
  const double r = norm(off);
  return r <= g.size[0] ? p : axis + (g.size[0] / r) * off;
}

// A cylinder is a disc times an interval: project each factor.
V3 project_cylinder(const ObjectGeom& g, V3 p) {
  const double r = std::hypot(p.x, p.y);
  const double k = r <= g.size[0] ? 1.0 : g.size[0] / r;
  return {k * p.x, k * p.y, clampd(p.z, -g.size[1], g.size[1])};
}

// Bisection on the Lagrange condition sum (a_i p_i / (t + a_i^2))^2 = 1 over t in [0, a_max |p|].
V3 project_ellipsoid(const ObjectGeom& g, V3 p) {
  const double a[3] = {g.size[0], g.size[1], g.size[2]};
  const double y[3] = {p.x, p.y, p.z};
  double s0 = 0.0;
  for (int i = 0; i < 3; ++i) s0 += (y[i] / a[i]) * (y[i] / a[i]);
  if (s0 <= 1.0) {
    return p;
  }
  const auto excess = [&](double t) {
    double s = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double w = a[i] * y[i] / (t + a[i] * a[i]);
      s += w * w;
    }
    return s - 1.0;
  };
  double lo = 0.0;
  double hi = std::max({a[0], a[1], a[2]}) * norm(p);
  for (int it = 0; it < 200 && hi > lo; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    (excess(mid) > 0.0 ? lo : hi) = mid;
  }
  const double t = 0.5 * (lo + hi);
  return {a[0] * a[0] * y[0] / (t + a[0] * a[0]), a[1] * a[1] * y[1] / (t + a[1] * a[1]),
          a[2] * a[2] * y[2] / (t + a[2] * a[2])};
}

// Ericson, Real-Time Collision Detection 5.1.5: closest point of triangle abc to p.
V3 closest_on_triangle(V3 p, V3 a, V3 b, V3 c) {
  const V3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const V3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const V3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  return a + (vb * denom) * ab + (vc * denom) * ac;
}

// Hull projection from the hull's triangles (inside: every triangle's plane, from the triangle's
// own cross product, has p behind it).
const ObjectShape::Hull* g_hull = nullptr;
V3 project_hull(const ObjectGeom&, V3 p) {
  const ObjectShape::Hull& h = *g_hull;
  const auto vert = [&](int i) {
    return V3{h.vertices[3 * static_cast<std::size_t>(i)],
              h.vertices[3 * static_cast<std::size_t>(i) + 1],
              h.vertices[3 * static_cast<std::size_t>(i) + 2]};
  };
  bool inside = true;
  V3 best = p;
  double best_d = std::numeric_limits<double>::infinity();
  for (std::size_t t = 0; t + 2 < h.triangles.size(); t += 3) {
    const V3 a = vert(h.triangles[t]), b = vert(h.triangles[t + 1]), c = vert(h.triangles[t + 2]);
    if (dot(cross(b - a, c - a), p - a) > 0.0) inside = false;
    const V3 q = closest_on_triangle(p, a, b, c);
    if (norm(p - q) < best_d) {
      best_d = norm(p - q);
      best = q;
    }
  }
  return inside ? p : best;
}

Projector projector(ShapeType t) {
  switch (t) {
    case ShapeType::box:
      return project_box;
    case ShapeType::sphere:
      return project_sphere;
    case ShapeType::capsule:
      return project_capsule;
    case ShapeType::cylinder:
      return project_cylinder;
    case ShapeType::ellipsoid:
      return project_ellipsoid;
    case ShapeType::convex:
      return project_hull;
  }
  return nullptr;
}

// A robot primitive's core in world: end points (equal for a sphere).
struct CoreW {
  V3 a, b;
};
CoreW core_of(const Primitive& p) {
  const V3 c{p.pos[0], p.pos[1], p.pos[2]};
  if (p.type == PrimitiveType::sphere) return {c, c};
  const V3 axis{p.mat[2], p.mat[5], p.mat[8]};
  return {c - p.size[1] * axis, c + p.size[1] * axis};
}

// Unsigned distance (0 when they meet) from a world core to geom g of a body at (pos, quat):
// golden section over the core (the distance to a convex set is convex along a segment).
double oracle_core_geom(const CoreW& core, const ObjectGeom& g, V3 body_pos, const Quat& body_q) {
  const Quat gq{g.quat[0], g.quat[1], g.quat[2], g.quat[3]};
  const V3 gpos{g.pos[0], g.pos[1], g.pos[2]};
  const auto local = [&](V3 w) { return unrotate(gq, unrotate(body_q, w - body_pos) - gpos); };
  const V3 a = local(core.a), b = local(core.b);
  const Projector proj = projector(g.type);
  const auto f = [&](double s) {
    const V3 p = a + s * (b - a);
    return norm(p - proj(g, p));
  };
  const double gr = (std::sqrt(5.0) - 1.0) / 2.0;
  double lo = 0.0, hi = 1.0;
  double x1 = hi - gr * (hi - lo), x2 = lo + gr * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  for (int it = 0; it < 120; ++it) {
    if (f1 <= f2) {
      hi = x2, x2 = x1, f2 = f1, x1 = hi - gr * (hi - lo), f1 = f(x1);
    } else {
      lo = x1, x1 = x2, f1 = f2, x2 = lo + gr * (hi - lo), f2 = f(x2);
    }
  }
  return std::min({f1, f2, f(0.0), f(1.0)});
}

// ----------------------------------------------------------------------------------------------
// Random inputs

ObjectGeom random_geom(std::mt19937_64& g, ShapeType type, bool offset) {
  ObjectGeom geom;
  geom.type = type;
  for (double& s : geom.size) s = kt::uniform(g, 0.01, 0.05);
  if (offset) {
    const V3 p = random_in(g, 0.04);
    geom.pos = {p.x, p.y, p.z};
    geom.quat = random_quat(g);
  }
  if (type == ShapeType::convex) {
    // A random polytope: points on an ellipsoid-ish shell, some inside.
    const int count = static_cast<int>(kt::uniform_index(g, 4, 40));
    for (int i = 0; i < count; ++i) {
      const V3 v = random_in(g, 0.04);
      geom.vertices.insert(geom.vertices.end(), {v.x, v.y, v.z});
    }
  }
  return geom;
}

Primitive random_primitive(std::mt19937_64& g, bool capsule) {
  Primitive p;
  p.type = capsule ? PrimitiveType::capsule : PrimitiveType::sphere;
  p.size[0] = kt::uniform(g, 0.0, 0.02);
  p.size[1] = kt::uniform_index(g, 0, 5) == 0 ? 0.0 : kt::uniform(g, 0.0, 0.06);
  const V3 c = random_in(g, 0.05);
  p.pos[0] = c.x, p.pos[1] = c.y, p.pos[2] = c.z;
  const Quat q = random_quat(g);
  const V3 cols[3] = {rotate(q, {1, 0, 0}), rotate(q, {0, 1, 0}), rotate(q, {0, 0, 1})};
  for (int k = 0; k < 3; ++k) {
    p.mat[k] = cols[k].x, p.mat[3 + k] = cols[k].y, p.mat[6 + k] = cols[k].z;
  }
  return p;
}

struct Poses {
  std::vector<double> x, y, z, qw, qx, qy, qz;
  ObjectPoses view() const { return {x, y, z, qw, qx, qy, qz}; }
  void push(V3 p, const Quat& q) {
    x.push_back(p.x), y.push_back(p.y), z.push_back(p.z);
    qw.push_back(q[0]), qx.push_back(q[1]), qy.push_back(q[2]), qz.push_back(q[3]);
  }
  V3 pos(std::size_t i) const { return {x[i], y[i], z[i]}; }
  Quat quat(std::size_t i) const { return {qw[i], qx[i], qy[i], qz[i]}; }
};

Poses random_poses(std::mt19937_64& g, std::size_t n, double spread) {
  Poses p;
  for (std::size_t i = 0; i < n; ++i) p.push(random_in(g, spread), random_quat(g));
  return p;
}

const ShapeType kTypes[6] = {ShapeType::box,      ShapeType::sphere,    ShapeType::capsule,
                             ShapeType::cylinder, ShapeType::ellipsoid, ShapeType::convex};

std::string type_name(ShapeType t) {
  const char* names[6] = {"box", "sphere", "capsule", "cylinder", "ellipsoid", "convex"};
  return names[static_cast<int>(t)];
}

std::vector<double> run(std::span<const Primitive> prims, const ObjectShape& s, const Poses& p,
                        Isa isa) {
  std::vector<double> out(p.x.size(), -1.0);
  object_distance(prims, s, p.view(), out, isa);
  return out;
}

// ----------------------------------------------------------------------------------------------

TEST_CASE("object_distance: SIMD equals scalar on every shape and on unions") {
  auto g = kt::rng(11);
  for (int trial = 0; trial < 7 * 12; ++trial) {
    const int kind = trial % 7;  // 0..5: one geom of that type (offset or not); 6: a union
    std::vector<ObjectGeom> geoms;
    if (kind < 6) {
      geoms.push_back(random_geom(g, kTypes[kind], trial % 2 == 1));
    } else {
      for (const ShapeType t : kTypes) geoms.push_back(random_geom(g, t, true));
    }
    const ObjectShape shape(geoms);
    std::vector<Primitive> prims;
    const std::size_t n_prims = kt::uniform_index(g, 1, 5);
    for (std::size_t k = 0; k < n_prims; ++k) prims.push_back(random_primitive(g, k % 3 != 0));
    const Poses poses = random_poses(g, kt::uniform_index(g, 1, 37), 0.08);
    const std::vector<double> ref = run(prims, shape, poses, Isa::scalar);
    std::vector<double> ref2(ref.size());
    object_distance_scalar(prims, shape, poses.view(), ref2);
    CHECK(ref2 == ref);
    for (const Isa isa : kt::simd_isas_here()) {
      const std::vector<double> out = run(prims, shape, poses, isa);
      for (std::size_t i = 0; i < out.size(); ++i) {
        INFO("trial " << trial << " kind " << kind << " isa " << kt::name(isa) << " pose " << i);
        CHECK(std::isfinite(out[i]));
        CHECK(out[i] == ref[i]);  // the same steps on a lane as on a double
      }
    }
  }
}

TEST_CASE("object_distance: SIMD equals scalar over many poses, culled pairs compacted") {
  // The SIMD kernel takes the poses in chunks and evaluates a costly geom's surviving poses
  // gathered into full batches (simd::body::object_chunk): pose counts across several chunks,
  // primitives spread so that each culls a different share of the poses.
  auto g = kt::rng(13);
  for (int trial = 0; trial < 12; ++trial) {
    std::vector<ObjectGeom> geoms;
    const ShapeType costly[3] = {ShapeType::ellipsoid, ShapeType::cylinder, ShapeType::convex};
    geoms.push_back(random_geom(g, costly[trial % 3], true));
    if (trial % 2 == 1) geoms.push_back(random_geom(g, kTypes[trial % 6], true));
    const ObjectShape shape(geoms);
    std::vector<Primitive> prims;
    for (std::size_t k = 0; k < 6; ++k) prims.push_back(random_primitive(g, k % 3 != 0));
    for (std::size_t k = 0; k < prims.size(); ++k) prims[k].pos[0] += 0.03 * static_cast<double>(k);
    const std::size_t n = kt::uniform_index(g, 129, 700);
    const Poses poses = random_poses(g, n, 0.12);
    const std::vector<double> ref = run(prims, shape, poses, Isa::scalar);
    for (const Isa isa : kt::simd_isas_here()) {
      const std::vector<double> out = run(prims, shape, poses, isa);
      std::size_t differ = 0;
      for (std::size_t i = 0; i < n; ++i) {
        differ +=
            std::bit_cast<std::uint64_t>(out[i]) == std::bit_cast<std::uint64_t>(ref[i]) ? 0 : 1;
      }
      INFO("trial " << trial << " isa " << kt::name(isa) << " poses " << n);
      CHECK(differ == 0);
    }
  }
}

TEST_CASE("object_distance: every shape against the independent oracle") {
  auto g = kt::rng(23);
  for (const ShapeType type : kTypes) {
    INFO("shape " << type_name(type));
    int positive = 0;
    int meeting = 0;
    for (int trial = 0; trial < 60; ++trial) {
      const ObjectShape shape({random_geom(g, type, trial % 2 == 0)});
      g_hull = type == ShapeType::convex ? &shape.hulls()[0] : nullptr;
      std::vector<Primitive> prims{random_primitive(g, trial % 3 != 0)};
      prims[0].size[0] = 0.0;  // compare cores
      const Poses poses = random_poses(g, 9, 0.08);
      const CoreW core = core_of(prims[0]);
      for (const Isa isa : {Isa::scalar, Isa::best}) {
        const std::vector<double> out = run(prims, shape, poses, isa);
        for (std::size_t i = 0; i < out.size(); ++i) {
          const double d = oracle_core_geom(core, shape.geoms()[0], poses.pos(i), poses.quat(i));
          INFO("trial " << trial << " pose " << i << " isa " << kt::name(isa) << " oracle " << d
                        << " kernel " << out[i]);
          if (d > 1e-9) {
            CHECK(std::abs(out[i] - d) <= 1e-10);
            ++positive;
          } else {
            CHECK(out[i] <= 1e-9);
            ++meeting;
          }
        }
      }
    }
    CHECK(positive > 100);  // both regimes are exercised
    CHECK(meeting > 20);
  }
  g_hull = nullptr;
}

// Dense points on the surface of geom g (its frame), about `step` apart.
std::vector<V3> surface_samples(const ObjectGeom& g, const ObjectShape& shape, double step) {
  std::vector<V3> out;
  const double pi = 3.14159265358979323846;
  const auto grid = [step](double length) { return std::max(2, static_cast<int>(length / step)); };
  const auto fibonacci = [&](int n, const auto& emit) {
    for (int i = 0; i < n; ++i) {
      const double z = 1.0 - 2.0 * (i + 0.5) / n;
      const double r = std::sqrt(1.0 - z * z);
      const double a = pi * (3.0 - std::sqrt(5.0)) * i;
      emit(V3{r * std::cos(a), r * std::sin(a), z});
    }
  };
  const double* sz = g.size.data();
  switch (g.type) {
    case ShapeType::box:
      for (int axis = 0; axis < 3; ++axis) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        const int nu = grid(2 * sz[u]), nv = grid(2 * sz[v]);
        for (const double side : {-1.0, 1.0}) {
          for (int i = 0; i <= nu; ++i) {
            for (int j = 0; j <= nv; ++j) {
              double c[3];
              c[axis] = side * sz[axis];
              c[u] = -sz[u] + 2 * sz[u] * i / nu;
              c[v] = -sz[v] + 2 * sz[v] * j / nv;
              out.push_back({c[0], c[1], c[2]});
            }
          }
        }
      }
      break;
    case ShapeType::sphere:
    case ShapeType::ellipsoid: {
      const V3 a = g.type == ShapeType::sphere ? V3{sz[0], sz[0], sz[0]} : V3{sz[0], sz[1], sz[2]};
      const double big = std::max({a.x, a.y, a.z});
      fibonacci(4 * grid(pi * big) * grid(pi * big), [&](V3 q) {
        out.push_back({a.x * q.x, a.y * q.y, a.z * q.z});
      });
      break;
    }
    case ShapeType::capsule:
    case ShapeType::cylinder: {
      const int na = grid(2 * pi * sz[0]), nz = grid(2 * sz[1]);
      for (int i = 0; i < na; ++i) {
        const double a = 2 * pi * i / na;
        for (int j = 0; j <= nz; ++j) {
          out.push_back({sz[0] * std::cos(a), sz[0] * std::sin(a), -sz[1] + 2 * sz[1] * j / nz});
        }
      }
      if (g.type == ShapeType::capsule) {
        fibonacci(4 * grid(pi * sz[0]) * grid(pi * sz[0]), [&](V3 q) {
          out.push_back({sz[0] * q.x, sz[0] * q.y, sz[0] * q.z + (q.z > 0 ? sz[1] : -sz[1])});
        });
      } else {
        const int nr = grid(sz[0]);
        for (const double side : {-1.0, 1.0}) {
          for (int k = 1; k <= nr; ++k) {
            const double r = sz[0] * k / nr;
            const int nk = grid(2 * pi * r);
            for (int i = 0; i < nk; ++i) {
              const double a = 2 * pi * i / nk;
              out.push_back({r * std::cos(a), r * std::sin(a), side * sz[1]});
            }
          }
        }
      }
      break;
    }
    case ShapeType::convex: {
      const ObjectShape::Hull& h = shape.hulls()[0];
      const auto vert = [&](int i) {
        const std::size_t k = 3 * static_cast<std::size_t>(i);
        return V3{h.vertices[k], h.vertices[k + 1], h.vertices[k + 2]};
      };
      for (std::size_t t = 0; t + 2 < h.triangles.size(); t += 3) {
        const V3 a = vert(h.triangles[t]), b = vert(h.triangles[t + 1]),
                 c = vert(h.triangles[t + 2]);
        const int n = grid(std::max({norm(b - a), norm(c - a), norm(c - b)}));
        for (int i = 0; i <= n; ++i) {
          for (int j = 0; i + j <= n; ++j) {
            out.push_back(a + (static_cast<double>(i) / n) * (b - a) +
                          (static_cast<double>(j) / n) * (c - a));
          }
        }
      }
      break;
    }
  }
  return out;
}

TEST_CASE("object_distance: every shape against dense sampling of both surfaces") {
  // The least distance between ~1 mm samples of the core and of the geom's surface is a real
  // pair's distance (never below the kernel's) and within the samples' spacing of the truth.
  auto g = kt::rng(37);
  const double step = 1e-3;
  for (const ShapeType type : kTypes) {
    INFO("shape " << type_name(type));
    int tested = 0;
    for (int trial = 0; trial < 24; ++trial) {
      const ObjectGeom geom = random_geom(g, type, true);
      const ObjectShape shape({geom});
      const std::vector<V3> surface = surface_samples(geom, shape, step);
      Primitive prim = random_primitive(g, trial % 2 == 0);
      prim.size[0] = 0.0;
      const Poses one = random_poses(g, 1, 0.08);
      const double kernel = run({&prim, 1}, shape, one, Isa::best)[0];
      if (!(kernel > 2e-3)) continue;  // separated: both surfaces are the boundaries
      ++tested;
      const CoreW core = core_of(prim);
      const Quat gq{geom.quat[0], geom.quat[1], geom.quat[2], geom.quat[3]};
      const V3 gpos{geom.pos[0], geom.pos[1], geom.pos[2]};
      const auto local = [&](V3 w) {
        return unrotate(gq, unrotate(one.quat(0), w - one.pos(0)) - gpos);
      };
      const V3 a = local(core.a), b = local(core.b);
      const int n_core = std::max(1, static_cast<int>(norm(b - a) / step));
      double sampled = std::numeric_limits<double>::infinity();
      for (int i = 0; i <= n_core; ++i) {
        const V3 p = a + (static_cast<double>(i) / n_core) * (b - a);
        for (const V3& q : surface) sampled = std::min(sampled, norm(p - q));
      }
      INFO("trial " << trial << " kernel " << kernel << " sampled " << sampled);
      CHECK(sampled >= kernel - 1e-12);
      CHECK(sampled - kernel <= 1.5e-3);
    }
    CHECK(tested >= 8);
  }
}

TEST_CASE("object_distance: ellipsoids of extreme aspect against the oracle") {
  // Semi-axes log-uniform over four decades: the Newton solve's hardest cases.
  auto g = kt::rng(29);
  int positive = 0;
  for (int trial = 0; trial < 300; ++trial) {
    ObjectGeom e = random_geom(g, ShapeType::ellipsoid, true);
    for (double& a : e.size) a = std::exp(kt::uniform(g, std::log(1e-5), std::log(0.1)));
    const ObjectShape shape({e});
    std::vector<Primitive> prims{random_primitive(g, trial % 2 == 0)};
    prims[0].size[0] = 0.0;
    const Poses poses = random_poses(g, 4, 0.06);
    const std::vector<double> out = run(prims, shape, poses, Isa::best);
    for (std::size_t i = 0; i < out.size(); ++i) {
      const double d = oracle_core_geom(core_of(prims[0]), e, poses.pos(i), poses.quat(i));
      INFO("trial " << trial << " pose " << i << " oracle " << d << " kernel " << out[i]);
      if (d > 1e-9) {
        CHECK(std::abs(out[i] - d) <= 1e-10);
        ++positive;
      } else {
        CHECK(out[i] <= 1e-9);
      }
    }
  }
  CHECK(positive > 500);
}

TEST_CASE("object_distance: near touching, the sign and the exact gap") {
  // A radius just below / above the core's oracle distance: the value is the gap (> 0) or <= 0.
  auto g = kt::rng(31);
  for (const ShapeType type : kTypes) {
    INFO("shape " << type_name(type));
    int tested = 0;
    for (int trial = 0; trial < 80; ++trial) {
      const ObjectShape shape({random_geom(g, type, true)});
      g_hull = type == ShapeType::convex ? &shape.hulls()[0] : nullptr;
      Primitive prim = random_primitive(g, trial % 2 == 0);
      const Poses one = random_poses(g, 1, 0.08);
      const double d = oracle_core_geom(core_of(prim), shape.geoms()[0], one.pos(0), one.quat(0));
      if (!(d > 1e-4)) continue;
      ++tested;
      for (const double gap : {1e-4, 1e-7, 1e-9}) {
        for (const Isa isa : {Isa::scalar, Isa::best}) {
          INFO("trial " << trial << " gap " << gap << " isa " << kt::name(isa));
          prim.size[0] = d - gap;
          const double separated = run({&prim, 1}, shape, one, isa)[0];
          CHECK(separated > 0.0);
          CHECK(std::abs(separated - gap) <= 1e-10);
          prim.size[0] = d + gap;
          CHECK(run({&prim, 1}, shape, one, isa)[0] <= 0.0);
        }
      }
    }
    CHECK(tested > 20);
  }
  g_hull = nullptr;
}

TEST_CASE("object_distance: a union is the minimum over its geoms") {
  auto g = kt::rng(41);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<ObjectGeom> geoms;
    for (const ShapeType t : kTypes) geoms.push_back(random_geom(g, t, true));
    const ObjectShape all(geoms);
    std::vector<Primitive> prims{random_primitive(g, true), random_primitive(g, false)};
    const Poses poses = random_poses(g, 13, 0.1);
    for (const Isa isa : {Isa::scalar, Isa::best}) {
      const std::vector<double> out = run(prims, all, poses, isa);
      std::vector<double> least(out.size(), std::numeric_limits<double>::infinity());
      for (const ObjectGeom& geom : geoms) {
        const std::vector<double> one = run(prims, ObjectShape({geom}), poses, isa);
        for (std::size_t i = 0; i < out.size(); ++i) least[i] = std::min(least[i], one[i]);
      }
      CHECK(out == least);  // the culling is exact
    }
  }
}

TEST_CASE("object_distance: a single centred box is box_distance, bit for bit") {
  auto g = kt::rng(53);
  const ObjectShape shape = ObjectShape::box({0.05, 0.03, 0.02});
  CHECK(shape.single_centred_box());
  CHECK(shape.box_half_size() == std::array<double, 3>{0.05, 0.03, 0.02});
  std::vector<Primitive> prims{random_primitive(g, true), random_primitive(g, false)};
  Primitive box = random_primitive(g, false);
  box.type = PrimitiveType::box;
  box.size[0] = 0.01, box.size[1] = 0.02, box.size[2] = 0.015;
  prims.push_back(box);  // allowed here only
  const Poses poses = random_poses(g, 29, 0.08);
  for (const Isa isa : {Isa::scalar, Isa::best}) {
    std::vector<double> expect(poses.x.size());
    tbe::kernels::box_distance(prims, {0.05, 0.03, 0.02}, poses.view(), expect, isa);
    const std::vector<double> out = run(prims, shape, poses, isa);
    for (std::size_t i = 0; i < out.size(); ++i) {
      CHECK(std::bit_cast<std::uint64_t>(out[i]) == std::bit_cast<std::uint64_t>(expect[i]));
    }
  }
  // An offset or turned box is not the centred case: a box primitive is refused there.
  ObjectGeom moved;
  moved.size = {0.05, 0.03, 0.02};
  moved.pos = {0.01, 0.0, 0.0};
  const ObjectShape offset({moved});
  CHECK_FALSE(offset.single_centred_box());
  CHECK_THROWS_AS(static_cast<void>(offset.box_half_size()), std::logic_error);
  std::vector<double> out(poses.x.size());
  CHECK_THROWS_WITH_AS(object_distance(prims, offset, poses.view(), out),
                       "object_distance: primitive 2: a box primitive needs an object that is a "
                       "single centred box",
                       std::invalid_argument);
  // Its value for spheres and capsules is box_distance at the moved poses.
  prims.pop_back();
  Poses moved_poses = poses;
  for (std::size_t i = 0; i < poses.x.size(); ++i) {
    const V3 c = poses.pos(i) + rotate(poses.quat(i), {0.01, 0.0, 0.0});
    moved_poses.x[i] = c.x, moved_poses.y[i] = c.y, moved_poses.z[i] = c.z;
  }
  std::vector<double> expect(poses.x.size());
  tbe::kernels::box_distance(prims, {0.05, 0.03, 0.02}, moved_poses.view(), expect);
  const std::vector<double> got = run(prims, offset, poses, Isa::best);
  for (std::size_t i = 0; i < got.size(); ++i)
    CHECK(got[i] == doctest::Approx(expect[i]).epsilon(1e-12));
}

TEST_CASE("ObjectShape: the hull of a point set") {
  auto g = kt::rng(61);
  SUBCASE("a cube's corners with points inside and on its faces") {
    ObjectGeom geom;
    geom.type = ShapeType::convex;
    for (int i = 0; i < 8; ++i) {
      geom.vertices.insert(geom.vertices.end(), {(i & 1) ? 0.02 : -0.02, (i & 2) ? 0.03 : -0.03,
                                                 (i & 4) ? 0.01 : -0.01});
    }
    for (int i = 0; i < 50; ++i) {
      const V3 v{kt::uniform(g, -0.02, 0.02), kt::uniform(g, -0.03, 0.03), i % 2 ? 0.01 : -0.005};
      geom.vertices.insert(geom.vertices.end(), {v.x, v.y, v.z});
    }
    const ObjectShape shape({geom});
    const ObjectShape::Hull& h = shape.hulls()[0];
    CHECK(h.vertices.size() == 8 * 3);
    CHECK(h.triangles.size() == 12 * 3);
    // The hull of the corners is the box: the same distances.
    ObjectGeom box;
    box.size = {0.02, 0.03, 0.01};
    box.pos = {1e-3, 0.0, 0.0};  // not the centred case, so both go through the object kernel
    geom.pos = box.pos;
    std::vector<Primitive> prims{random_primitive(g, true), random_primitive(g, false)};
    const Poses poses = random_poses(g, 40, 0.08);
    const std::vector<double> a = run(prims, ObjectShape({geom}), poses, Isa::best);
    const std::vector<double> b = run(prims, ObjectShape({box}), poses, Isa::best);
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (b[i] > 0.0) {
        CHECK(a[i] == doctest::Approx(b[i]).epsilon(1e-12).scale(1e-3));
      } else {
        CHECK(a[i] <= 1e-15);
      }
    }
  }
  SUBCASE("clouds: closed, outward, counter-clockwise, every point inside") {
    for (int trial = 0; trial < 22; ++trial) {
      ObjectGeom geom;
      geom.type = ShapeType::convex;
      const int count = trial < 10 ? 12 : 2000;
      if (trial >= 20) {
        // A 32-gon prism with points on its caps and sides: many coplanar points.
        for (int i = 0; i < 32; ++i) {
          const double a = 2.0 * 3.14159265358979323846 * i / 32.0;
          for (const double z : {-0.04, 0.0, 0.04}) {
            geom.vertices.insert(geom.vertices.end(), {0.03 * std::cos(a), 0.03 * std::sin(a), z});
            geom.vertices.insert(geom.vertices.end(),
                                 {0.01 * std::cos(a), 0.02 * std::sin(a), 0.04});
          }
        }
      }
      for (int i = 0; i < count && trial < 20; ++i) {
        V3 v = random_in(g, 0.05);
        if (trial % 2 == 0) v = (0.05 / norm(v)) * v;  // all on a sphere: many hull vertices
        geom.vertices.insert(geom.vertices.end(), {v.x, v.y, v.z});
      }
      const ObjectShape shape({geom});
      const ObjectShape::Hull& h = shape.hulls()[0];
      const std::size_t n_tri = h.triangles.size() / 3;
      const std::size_t n_vert = h.vertices.size() / 3;
      REQUIRE(h.planes.size() == 4 * n_tri);
      std::set<std::pair<int, int>> directed;
      for (std::size_t t = 0; t < n_tri; ++t) {
        const int* tri = &h.triangles[3 * t];
        for (int k = 0; k < 3; ++k) {
          CHECK(directed.insert({tri[k], tri[(k + 1) % 3]}).second);  // each directed edge once
        }
        const auto vert = [&](int i) {
          return V3{h.vertices[3 * static_cast<std::size_t>(i)],
                    h.vertices[3 * static_cast<std::size_t>(i) + 1],
                    h.vertices[3 * static_cast<std::size_t>(i) + 2]};
        };
        const V3 a = vert(tri[0]);
        const V3 nrm = cross(vert(tri[1]) - a, vert(tri[2]) - a);
        const V3 plane{h.planes[4 * t], h.planes[4 * t + 1], h.planes[4 * t + 2]};
        CHECK(norm(plane) == doctest::Approx(1.0).epsilon(1e-12));
        CHECK(dot(nrm, plane) > 0.0);  // counter-clockwise seen from outside
        double outside = -1.0;  // the largest excess of an input point over this face's plane
        for (std::size_t i = 0; i < geom.vertices.size(); i += 3) {
          const V3 p{geom.vertices[i], geom.vertices[i + 1], geom.vertices[i + 2]};
          outside = std::max(outside, dot(plane, p) - h.planes[4 * t + 3]);
        }
        CHECK(outside <= 1e-11);
      }
      for (const auto& [u, v] : directed) CHECK(directed.count({v, u}) == 1);  // closed
      CHECK(static_cast<long>(n_vert) - static_cast<long>(directed.size() / 2) +
                static_cast<long>(n_tri) ==
            2);                                                              // Euler
      if (trial % 2 == 0 && count == 12 && trial < 20) CHECK(n_vert == 12);  // on a sphere
      if (trial >= 20) CHECK(n_vert == 64);  // the prism's corners only
    }
  }
}

TEST_CASE("ObjectShape: checks, one-line messages naming the geom") {
  const auto fails = [](std::vector<ObjectGeom> geoms, const std::string& message) {
    CHECK_THROWS_WITH_AS(ObjectShape(std::move(geoms)), message.c_str(), std::invalid_argument);
  };
  fails({}, "ObjectShape: no geoms");
  ObjectGeom ok;
  ok.size = {0.01, 0.02, 0.03};
  ObjectGeom bad = ok;
  bad.size[2] = 0.0;
  fails({ok, bad}, "ObjectShape: geom 1 (box): size[2] must be finite and > 0");
  bad = ok;
  bad.type = ShapeType::cylinder;
  bad.size = {0.01, std::nan(""), 0.0};
  fails({bad}, "ObjectShape: geom 0 (cylinder): size[1] must be finite and > 0");
  bad.size = {0.01, 0.02, 0.0};  // size[2] unused by a cylinder
  CHECK_NOTHROW(ObjectShape({bad}));
  bad = ok;
  bad.quat = {1.0, 0.01, 0.0, 0.0};
  fails({bad}, "ObjectShape: geom 0 (box): quat must be a unit quaternion (to 1e-6)");
  bad.quat = {1.0, 0.0, 0.0, 0.0};
  bad.pos = {0.0, std::numeric_limits<double>::infinity(), 0.0};
  fails({bad}, "ObjectShape: geom 0 (box): pos must be finite");
  bad = ok;
  bad.type = static_cast<ShapeType>(9);
  fails({bad}, "ObjectShape: geom 0: unknown type");
  ObjectGeom hull;
  hull.type = ShapeType::convex;
  hull.vertices = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  fails({ok, hull}, "ObjectShape: geom 1 (convex): a convex geom needs at least 4 points, has 3");
  hull.vertices.insert(hull.vertices.end(), {1, 1, 0, 0.5, 0.5, 0});
  fails({hull}, "ObjectShape: geom 0 (convex): points are coplanar");
  hull.vertices = {0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3};
  fails({hull}, "ObjectShape: geom 0 (convex): points are collinear");
  hull.vertices = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  fails({hull}, "ObjectShape: geom 0 (convex): vertices must hold 3 coordinates per point");
  hull.vertices = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, std::nan("")};
  fails({hull}, "ObjectShape: geom 0 (convex): vertices must be finite");
}

TEST_CASE("object_distance: contract") {
  auto g = kt::rng(71);
  ObjectGeom cyl;
  cyl.type = ShapeType::cylinder;
  cyl.size = {0.03, 0.05, 0.0};
  const ObjectShape shape({cyl});
  const Poses poses = random_poses(g, 5, 0.1);
  std::vector<double> out(5, -1.0);
  object_distance({}, shape, poses.view(), out);
  for (double v : out) CHECK(v == std::numeric_limits<double>::infinity());
  std::vector<double> wrong(4);
  CHECK_THROWS_WITH_AS(object_distance({}, shape, poses.view(), wrong),
                       "object_distance: every box column must have the length of distance (4), "
                       "one has 5",
                       std::invalid_argument);
  Primitive p = random_primitive(g, true);
  p.size[0] = -1.0;
  CHECK_THROWS_WITH_AS(object_distance({&p, 1}, shape, poses.view(), out),
                       "object_distance: primitive 0: size must be finite and >= 0",
                       std::invalid_argument);
  // Analytic: a sphere on the cylinder's axis above its cap, and beside its side.
  Primitive s;
  s.size[0] = 0.01;
  s.pos[2] = 0.2;
  Poses home;
  home.push({0, 0, 0}, {1, 0, 0, 0});
  std::vector<double> one(1);
  object_distance({&s, 1}, shape, home.view(), one);
  CHECK(one[0] == doctest::Approx(0.2 - 0.05 - 0.01).epsilon(1e-15));
  s.pos[2] = 0.0;
  s.pos[0] = 0.1;
  object_distance({&s, 1}, shape, home.view(), one);
  CHECK(one[0] == doctest::Approx(0.1 - 0.03 - 0.01).epsilon(1e-15));
}

}  // namespace
