// The object's horizontal and vertical geometry (core/object_geometry.hpp) against a second way:
// dense samples of each geom's surface, placed in the world by Rodrigues' formula (not the
// rotation matrices the module uses), for every geom type at random poses and for a union.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "tbe/engine/core/object_geometry.hpp"

using namespace tbe;
using kernels::ObjectGeom;
using kernels::ObjectShape;
using kernels::ShapeType;

namespace {

using Vec3 = std::array<double, 3>;
constexpr double kPi = std::numbers::pi;

Vec3 cross3(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// v rotated by the unit quaternion q: v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z).
Vec3 rotate(const std::array<double, 4>& q, const Vec3& v) {
  const Vec3 u{q[1], q[2], q[3]};
  const Vec3 t = cross3(u, v);
  const Vec3 tt = cross3(u, t);
  return {v[0] + 2 * q[0] * t[0] + 2 * tt[0], v[1] + 2 * q[0] * t[1] + 2 * tt[1],
          v[2] + 2 * q[0] * t[2] + 2 * tt[2]};
}

std::array<double, 4> random_quat(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  std::array<double, 4> q{n(rng), n(rng), n(rng), n(rng)};
  const double s = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& c : q) c /= s;
  return q;
}

Vec3 unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  Vec3 v{n(rng), n(rng), n(rng)};
  const double s = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  return {v[0] / s, v[1] / s, v[2] / s};
}

// Points on the geom's surface, in its own frame: a dense, independent cover of it.
std::vector<Vec3> surface(const ObjectGeom& g, std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<double> u(-1, 1);
  const auto& s = g.size;
  std::vector<Vec3> pts;
  for (int k = 0; k < n; ++k) {
    switch (g.type) {
      case ShapeType::box: {
        Vec3 p{u(rng), u(rng), u(rng)};
        p[k % 3] = p[k % 3] < 0 ? -1 : 1;  // onto a face, or the corners first
        if (k < 8) p = {k & 1 ? 1.0 : -1.0, k & 2 ? 1.0 : -1.0, k & 4 ? 1.0 : -1.0};
        pts.push_back({p[0] * s[0], p[1] * s[1], p[2] * s[2]});
        break;
      }
      case ShapeType::sphere: {
        const Vec3 v = unit(rng);
        pts.push_back({s[0] * v[0], s[0] * v[1], s[0] * v[2]});
        break;
      }
      case ShapeType::ellipsoid: {
        const Vec3 v = unit(rng);
        pts.push_back({s[0] * v[0], s[1] * v[1], s[2] * v[2]});
        break;
      }
      case ShapeType::capsule: {
        const double a = kPi * u(rng);
        if (k % 2 == 0) {  // the side
          pts.push_back({s[0] * std::cos(a), s[0] * std::sin(a), s[1] * u(rng)});
        } else {  // a cap: a hemisphere about an end
          const Vec3 v = unit(rng);
          const double end = v[2] >= 0 ? s[1] : -s[1];
          pts.push_back({s[0] * v[0], s[0] * v[1], end + s[0] * v[2]});
        }
        break;
      }
      case ShapeType::cylinder: {
        const double a = kPi * u(rng);
        if (k % 2 == 0) {  // the side
          pts.push_back({s[0] * std::cos(a), s[0] * std::sin(a), s[1] * u(rng)});
        } else {  // a cap's rim or disc
          const double r = s[0] * std::sqrt(0.5 * (u(rng) + 1));
          const double rr = k % 4 == 1 ? s[0] : r;
          pts.push_back({rr * std::cos(a), rr * std::sin(a), u(rng) < 0 ? -s[1] : s[1]});
        }
        break;
      }
      case ShapeType::convex: {  // the hull's points are its vertices' convex combinations
        const std::size_t v = g.vertices.size() / 3;
        const std::size_t i = static_cast<std::size_t>(k) % v;
        pts.push_back({g.vertices[3 * i], g.vertices[3 * i + 1], g.vertices[3 * i + 2]});
        break;
      }
    }
  }
  return pts;
}

// The object's surface samples in the world at `pose`.
std::vector<Vec3> world_samples(const std::vector<ObjectGeom>& geoms, const Pose& pose, int n) {
  std::mt19937_64 rng(99);
  std::vector<Vec3> out;
  for (const ObjectGeom& g : geoms) {
    for (const Vec3& p : surface(g, rng, n)) {
      const Vec3 b = rotate(g.quat, p);
      const Vec3 body{b[0] + g.pos[0], b[1] + g.pos[1], b[2] + g.pos[2]};
      const Vec3 w = rotate(pose.quat, body);
      out.push_back({w[0] + pose.pos[0], w[1] + pose.pos[1], w[2] + pose.pos[2]});
    }
  }
  return out;
}

double sample_support(const std::vector<Vec3>& pts, const Point2& u) {
  double h = -1e300;
  for (const Vec3& p : pts) h = std::max(h, u[0] * p[0] + u[1] * p[1]);
  return h;
}

ObjectGeom geom(ShapeType t, Vec3 size, std::mt19937_64& rng) {
  ObjectGeom g;
  g.type = t;
  g.size = size;
  std::uniform_real_distribution<double> off(-0.02, 0.02);
  g.pos = {off(rng), off(rng), off(rng)};
  g.quat = random_quat(rng);
  if (t == ShapeType::convex) {  // a wedge: a triangular prism
    g.vertices = {0, 0, 0, 0.06, 0, 0, 0, 0.03, 0, 0, 0, 0.04, 0.06, 0, 0.04, 0, 0.03, 0.04};
  }
  return g;
}

// Each geom type alone, then a union of all of them.
std::vector<std::vector<ObjectGeom>> objects(std::mt19937_64& rng) {
  std::vector<std::vector<ObjectGeom>> out;
  const std::vector<ObjectGeom> each = {
      geom(ShapeType::box, {0.05, 0.025, 0.03}, rng),
      geom(ShapeType::sphere, {0.03, 0, 0}, rng),
      geom(ShapeType::capsule, {0.02, 0.04, 0}, rng),
      geom(ShapeType::cylinder, {0.03, 0.05, 0}, rng),
      geom(ShapeType::ellipsoid, {0.05, 0.02, 0.03}, rng),
      geom(ShapeType::convex, {}, rng),
  };
  for (const ObjectGeom& g : each) out.push_back({g});
  out.push_back(each);
  return out;
}

Pose random_pose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  return {{0.5 + u(rng), u(rng), 0.05 + u(rng)}, random_quat(rng)};
}

// The largest radius of a curved geom, the footprint's sampling bound.
double rho(const std::vector<ObjectGeom>& geoms) {
  double r = 0;
  for (const ObjectGeom& g : geoms) {
    if (g.type == ShapeType::ellipsoid) {
      r = std::max(r, *std::max_element(g.size.begin(), g.size.end()));
    } else if (g.type != ShapeType::box && g.type != ShapeType::convex) {
      r = std::max(r, g.size[0]);
    }
  }
  return r;
}

}  // namespace

TEST_CASE("object geometry: support, width and vertical extent match dense surface samples") {
  std::mt19937_64 rng(5);
  for (const auto& geoms : objects(rng)) {
    const ObjectShape shape(geoms);
    for (int trial = 0; trial < 4; ++trial) {
      const Pose pose = random_pose(rng);
      const auto pts = world_samples(geoms, pose, 20000);
      INFO("geoms ", geoms.size(), " type ", static_cast<int>(geoms[0].type), " trial ", trial);
      for (int k = 0; k < 16; ++k) {
        const double a = 2 * kPi * k / 16 + 0.1;
        const Point2 u{std::cos(a), std::sin(a)};
        const double exact = horizontal_support(shape, pose, u);
        const double sampled = sample_support(pts, u);
        CHECK(sampled <= exact + 1e-12);  // no surface point beyond the support
        CHECK(sampled >= exact - 2e-4);   // and the support is attained
        CHECK(horizontal_width(shape, pose, u) ==
              doctest::Approx(exact + horizontal_support(shape, pose, {-u[0], -u[1]}))
                  .epsilon(1e-12));
      }
      double lo = 1e300, hi = -1e300;
      for (const Vec3& p : pts) lo = std::min(lo, p[2]), hi = std::max(hi, p[2]);
      const VerticalExtent v = vertical_extent(shape, pose);
      CHECK(v.lowest <= lo + 1e-12);
      CHECK(v.lowest >= lo - 2e-4);
      CHECK(v.highest >= hi - 1e-12);
      CHECK(v.highest <= hi + 2e-4);
    }
  }
}

TEST_CASE("object geometry: the footprint is the samples' outline, within its sampling bound") {
  std::mt19937_64 rng(6);
  for (const auto& geoms : objects(rng)) {
    const ObjectShape shape(geoms);
    const double bound = rho(geoms) * (1 - std::cos(kPi / kFootprintSamples)) + 1e-12;
    for (int trial = 0; trial < 4; ++trial) {
      const Pose pose = random_pose(rng);
      const auto pts = world_samples(geoms, pose, 20000);
      const std::vector<Point2> poly = footprint(shape, pose);
      INFO("geoms ", geoms.size(), " type ", static_cast<int>(geoms[0].type), " trial ", trial);
      REQUIRE(poly.size() >= 3);
      // Convex, counter-clockwise.
      for (std::size_t i = 0; i < poly.size(); ++i) {
        const Point2& a = poly[i];
        const Point2& b = poly[(i + 1) % poly.size()];
        const Point2& c = poly[(i + 2) % poly.size()];
        CHECK((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 0);
      }
      // Inscribed in the true outline, and covering every surface sample but for the bound.
      for (int k = 0; k < 64; ++k) {
        const double a = 2 * kPi * k / 64 + 0.05;
        const Point2 u{std::cos(a), std::sin(a)};
        CHECK(polygon_support(poly, u) <= horizontal_support(shape, pose, u) + 1e-12);
        CHECK(polygon_support(poly, u) >= sample_support(pts, u) - bound);
      }
      double worst = 0;
      for (std::size_t i = 0; i < pts.size(); i += 7) {
        worst = std::max(worst, polygon_distance(poly, {pts[i][0], pts[i][1]}));
      }
      CHECK(worst <= bound);
    }
  }
}

TEST_CASE("object geometry: the narrowest width matches a dense search over directions") {
  std::mt19937_64 rng(7);
  for (const auto& geoms : objects(rng)) {
    const ObjectShape shape(geoms);
    for (int trial = 0; trial < 3; ++trial) {
      const Pose pose = random_pose(rng);
      const auto pts = world_samples(geoms, pose, 5000);
      // The exact width on a 0.05 degree grid, and the samples' width on a 0.5 degree one.
      double exact = 1e300, sampled = 1e300;
      for (int k = 0; k < 3600; ++k) {
        const double a = kPi * k / 3600;
        const Point2 u{std::cos(a), std::sin(a)};
        exact = std::min(exact, horizontal_width(shape, pose, u));
        if (k % 10 == 0) {
          sampled = std::min(sampled, sample_support(pts, u) + sample_support(pts, {-u[0], -u[1]}));
        }
      }
      const NarrowestWidth n = narrowest_width(shape, pose);
      INFO("geoms ", geoms.size(), " type ", static_cast<int>(geoms[0].type));
      CHECK(std::hypot(n.direction[0], n.direction[1]) == doctest::Approx(1.0));
      CHECK(n.width == doctest::Approx(horizontal_width(shape, pose, n.direction)).epsilon(1e-12));
      // Not wider than the grid's narrowest (the grid misses at most 1e-7 m of a width's
      // curvature), not narrower than the samples across its own direction, and near the
      // samples' narrowest.
      CHECK(n.width <= exact + 1e-7);
      CHECK(n.width >= sample_support(pts, n.direction) +
                           sample_support(pts, {-n.direction[0], -n.direction[1]}) - 1e-12);
      CHECK(n.width >= sampled - 4e-4);
      CHECK(n.width <= sampled + 4e-4);
      CHECK(n.round == (geoms.size() == 1 && geoms[0].type == ShapeType::sphere));
    }
  }
}

TEST_CASE("object geometry: a box's footprint and narrowest width are exact") {
  const ObjectShape box({ObjectGeom{ShapeType::box, {0.05, 0.025, 0.03}, {}, {1, 0, 0, 0}, {}}});
  const double yaw = 0.3;
  const Pose pose{{0.5, 0.1, 0.03}, with_yaw(yaw)};
  const std::vector<Point2> poly = footprint(box, pose);
  REQUIRE(poly.size() == 4);
  const double c = std::cos(yaw), s = std::sin(yaw);
  for (const Point2& p : poly) {
    const double along = c * (p[0] - 0.5) + s * (p[1] - 0.1);
    const double across = -s * (p[0] - 0.5) + c * (p[1] - 0.1);
    CHECK(std::abs(along) == doctest::Approx(0.05).epsilon(1e-12));
    CHECK(std::abs(across) == doctest::Approx(0.025).epsilon(1e-12));
  }
  const NarrowestWidth n = narrowest_width(box, pose);
  CHECK(n.width == doctest::Approx(0.05).epsilon(1e-12));
  CHECK(std::abs(-s * n.direction[0] + c * n.direction[1]) == doctest::Approx(1.0));  // across y
  CHECK_FALSE(n.round);
  const VerticalExtent v = vertical_extent(box, pose);
  CHECK(v.lowest == doctest::Approx(0.0));
  CHECK(v.highest == doctest::Approx(0.06));
}

TEST_CASE("object geometry: round footprints, turned footprints and planar turns") {
  std::mt19937_64 rng(8);
  // A sphere, a standing cylinder and capsule, and a union of them on one axis are round: the
  // direction is then the pose's y axis.
  const ObjectGeom sphere{ShapeType::sphere, {0.03, 0, 0}, {0, 0, 0.01}, {1, 0, 0, 0}, {}};
  const ObjectGeom cylinder{ShapeType::cylinder, {0.02, 0.05, 0}, {}, {1, 0, 0, 0}, {}};
  const ObjectGeom capsule{ShapeType::capsule, {0.025, 0.03, 0}, {}, {1, 0, 0, 0}, {}};
  const Pose pose{{0.5, 0, 0.05}, with_yaw(0.7)};
  for (const auto& geoms : std::vector<std::vector<ObjectGeom>>{
           {sphere}, {cylinder}, {capsule}, {sphere, cylinder, capsule}}) {
    const NarrowestWidth n = narrowest_width(ObjectShape(geoms), pose);
    CHECK(n.round);
    CHECK(n.direction[0] == doctest::Approx(-std::sin(0.7)));
    CHECK(n.direction[1] == doctest::Approx(std::cos(0.7)));
  }
  // A cylinder lying on its side is not round: narrowest across its axis, 2 r.
  ObjectGeom lying = cylinder;
  lying.quat = {std::sqrt(0.5), 0, std::sqrt(0.5), 0};  // its axis along body x
  const NarrowestWidth n =
      narrowest_width(ObjectShape({lying}), Pose{{0.5, 0, 0.02}, {1, 0, 0, 0}});
  CHECK_FALSE(n.round);
  CHECK(n.width == doctest::Approx(0.04).epsilon(1e-12));
  CHECK(std::abs(n.direction[1]) == doctest::Approx(1.0));
  CHECK(footprint(ObjectShape({lying}), Pose{{0.5, 0, 0.02}, {1, 0, 0, 0}}).size() == 4);

  // Turning the pose about the vertical turns the footprint (the grasp relies on it), and
  // planar_turn finds the turn even for a body whose x axis is vertical.
  for (const auto& geoms : objects(rng)) {
    const ObjectShape shape(geoms);
    const Pose p = random_pose(rng);
    const double psi = 1.1;
    Pose q = p;
    q.quat = with_yaw(psi, p.quat);
    q.pos = {0.2, -0.1, p.pos[2]};
    const PlanarTurn t = planar_turn(p.quat, q.quat);
    CHECK(t.planar);
    CHECK(t.yaw == doctest::Approx(psi).epsilon(1e-12));
    const auto a = footprint(shape, p);
    const auto b = footprint(shape, q);
    REQUIRE(a.size() == b.size());
    for (int k = 0; k < 32; ++k) {
      const double ang = 2 * kPi * k / 32;
      const Point2 u{std::cos(ang), std::sin(ang)};
      const Point2 back{std::cos(ang - psi), std::sin(ang - psi)};  // u turned into p's frame
      CHECK(polygon_support(b, u) - (u[0] * q.pos[0] + u[1] * q.pos[1]) ==
            doctest::Approx(polygon_support(a, back) - (back[0] * p.pos[0] + back[1] * p.pos[1]))
                .epsilon(1e-9));
    }
  }
  // planar_footprint turned to a pose's yaw and moved to its (x, y) is its footprint.
  for (const auto& geoms : objects(rng)) {
    const ObjectShape shape(geoms);
    const Pose p = random_pose(rng);
    const auto local = planar_footprint(shape, p.quat);
    const auto world = footprint(shape, p);
    const double yaw = yaw_of(p.quat);
    for (int k = 0; k < 16; ++k) {
      const double ang = 2 * kPi * k / 16;
      const Point2 u{std::cos(ang), std::sin(ang)};
      const Point2 back{std::cos(ang - yaw), std::sin(ang - yaw)};
      CHECK(polygon_support(world, u) - (u[0] * p.pos[0] + u[1] * p.pos[1]) ==
            doctest::Approx(polygon_support(local, back)).epsilon(1e-9));
    }
  }
  const std::array<double, 4> up{std::sqrt(0.5), 0, -std::sqrt(0.5), 0};  // body x vertical
  const PlanarTurn t = planar_turn(up, with_yaw(-2.5, up));
  CHECK(t.planar);
  CHECK(t.yaw == doctest::Approx(-2.5));
  CHECK_FALSE(planar_turn(up, {1, 0, 0, 0}).planar);
}

TEST_CASE("object geometry: polygon distance and support on a unit square") {
  const std::vector<Point2> sq{{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  CHECK(polygon_distance(sq, {0.5, 0.5}) == 0.0);
  CHECK(polygon_distance(sq, {1.0, 0.5}) == 0.0);
  CHECK(polygon_distance(sq, {2.0, 0.5}) == doctest::Approx(1.0));
  CHECK(polygon_distance(sq, {2.0, 2.0}) == doctest::Approx(std::sqrt(2.0)));
  CHECK(polygon_distance(sq, {-0.5, 0.5}) == doctest::Approx(0.5));
  CHECK(polygon_support(sq, {1, 1}) == doctest::Approx(2.0));
  CHECK(polygon_support(sq, {-1, 0}) == doctest::Approx(0.0));
}
