// Candidate targets in objects that are not one box (issue 34, sample_point_in_object): uniform
// in the volume of the union of the object's geoms (a mesh: its hull), checked by counting the
// points of 20,000 draws in cells of exactly known volume (cells in each geom's own coordinates:
// rings of equal area, shells of equal volume, sectors, slabs, the triangles of a subdivided
// prism section, grid cells of a union of boxes) against a chi-square bound (p = 1e-4). The box
// keeps sample_point_in_box's draws, bit for bit; the shipped scenes' objects are covered too.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <numbers>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/planning/candidates.hpp"

namespace {

using tbe::kernels::ObjectGeom;
using tbe::kernels::ShapeType;
using Vec3 = std::array<double, 3>;
constexpr double kPi = std::numbers::pi;
constexpr int kDraws = 20000;

tbe::SceneObject object_of(std::vector<ObjectGeom> geoms) {
  tbe::SceneObject o;
  o.shape = std::make_shared<const tbe::kernels::ObjectShape>(std::move(geoms));
  const tbe::ObjectBound b = tbe::object_bound(*o.shape);
  o.bound_centre = b.centre;
  o.bound_half = b.half;
  return o;
}

ObjectGeom geom(ShapeType type, Vec3 size, Vec3 pos = {},
                std::array<double, 4> quat = {1, 0, 0, 0}) {
  ObjectGeom g;
  g.type = type;
  g.size = size;
  g.pos = pos;
  const double n =
      std::sqrt(quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3]);
  for (double& q : quat) q /= n;
  g.quat = quat;
  return g;
}

// q^-1 (w - t): a world point in the frame at (t, q).
Vec3 into(const Vec3& t, const std::array<double, 4>& q, const Vec3& w) {
  mjtNum d[3] = {w[0] - t[0], w[1] - t[1], w[2] - t[2]};
  mjtNum inv[4] = {q[0], -q[1], -q[2], -q[3]};
  mjtNum out[3];
  mju_rotVecQuat(out, d, inv);
  return {out[0], out[1], out[2]};
}

// The bin of a body-frame point; -1 if it lies in no bin (outside the object: a failure).
using Binner = std::function<int(const Vec3&)>;

// Draws kDraws targets in `o` at a turned and shifted pose, bins them in the body frame, and
// checks the counts against `p` (the exact probability of each bin) by Pearson's chi-square.
void check_uniform(const tbe::SceneObject& o, const Binner& bin, const std::vector<double>& p) {
  const tbe::Pose pose{{0.47, -0.06, 0.31}, tbe::with_yaw(2.1, {0.95, 0.1, -0.2, 0.2})};
  tbe::Pose unit = pose;
  const double n = std::sqrt(pose.quat[0] * pose.quat[0] + pose.quat[1] * pose.quat[1] +
                             pose.quat[2] * pose.quat[2] + pose.quat[3] * pose.quat[3]);
  for (double& q : unit.quat) q /= n;
  std::vector<double> count(p.size(), 0.0);
  int outside = 0;
  tbe::Rng rng(17);
  for (int i = 0; i < kDraws; ++i) {
    const Vec3 local = into(unit.pos, unit.quat, tbe::sample_point_in_object(pose, o, rng));
    const int b = bin(local);
    if (b < 0) {
      ++outside;
    } else {
      count[static_cast<std::size_t>(b)] += 1;
    }
  }
  CHECK(outside == 0);
  double sum_p = 0, chi2 = 0;
  for (std::size_t b = 0; b < p.size(); ++b) {
    sum_p += p[b];
    const double e = kDraws * p[b];
    chi2 += (count[b] - e) * (count[b] - e) / e;
  }
  CHECK(sum_p == doctest::Approx(1.0).epsilon(1e-12));
  // The chi-square quantile at 1 - 1e-4 (Wilson-Hilferty; z = 3.719).
  const double df = static_cast<double>(p.size() - 1);
  const double c = 1 - 2 / (9 * df) + 3.719 * std::sqrt(2 / (9 * df));
  const double bound = df * c * c * c;
  MESSAGE("chi-square " << chi2 << " over " << p.size() << " cells (bound " << bound << ")");
  CHECK(chi2 < bound);
}

int cell(double u, int n) {  // u in [0, 1] into one of n cells
  return std::clamp(static_cast<int>(u * n), 0, n - 1);
}

// 4 rings of equal area x 4 sectors x 4 slabs of a cylinder (geom frame), -1 outside.
int cylinder_bin(const Vec3& x, double r, double h) {
  const double rho2 = (x[0] * x[0] + x[1] * x[1]) / (r * r);
  if (rho2 > 1 + 1e-9 || std::abs(x[2]) > h * (1 + 1e-9)) return -1;
  const int ring = cell(rho2, 4);
  const int sector = cell((std::atan2(x[1], x[0]) + kPi) / (2 * kPi), 4);
  const int slab = cell((x[2] + h) / (2 * h), 4);
  return ring + 4 * sector + 16 * slab;
}

// 4 shells of equal volume x 8 octants of a unit ball, -1 outside.
int ball_bin(const Vec3& x) {
  const double r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
  if (r2 > 1 + 1e-9) return -1;
  return cell(r2 * std::sqrt(r2), 4) + 4 * ((x[0] > 0) + 2 * (x[1] > 0) + 4 * (x[2] > 0));
}

std::vector<double> equal(std::size_t n) {
  return std::vector<double>(n, 1.0 / static_cast<double>(n));
}

const std::array<double, 4> kTurn{0.8, 0.3, -0.4, 0.33};  // a geom turned in its body
const Vec3 kShift{0.01, -0.02, 0.015};                    // and off its origin

}  // namespace

TEST_CASE("object targets: a box object keeps the box's draws, bit for bit") {
  const auto scene = tbe::PandaScene::load(TBE_SCENE_DIR "/panda_box.xml");
  REQUIRE(scene.index.object.is_box());
  const tbe::Pose pose{{0.5, 0.1, 0.03}, tbe::with_yaw(0.7)};
  tbe::Rng a(3), b(3);
  for (int i = 0; i < 100; ++i) {
    const Vec3 p = tbe::sample_point_in_object(pose, scene.index.object, a);
    const Vec3 q = tbe::sample_point_in_box(pose, {0.05, 0.025, 0.03}, b);
    CHECK(p == q);
  }
}

TEST_CASE("object targets: uniform in a cylinder, turned and off the body origin") {
  const double r = 0.025, h = 0.05;
  const auto o = object_of({geom(ShapeType::cylinder, {r, h, 0}, kShift, kTurn)});
  const auto& g = o.shape->geoms()[0];
  check_uniform(
      o, [&](const Vec3& x) { return cylinder_bin(into(g.pos, g.quat, x), r, h); }, equal(64));
}

TEST_CASE("object targets: uniform in a sphere and in an ellipsoid") {
  SUBCASE("sphere") {
    const double r = 0.03;
    const auto o = object_of({geom(ShapeType::sphere, {r, 0, 0}, kShift)});
    check_uniform(
        o,
        [&](const Vec3& x) {
          const Vec3 u = into(kShift, {1, 0, 0, 0}, x);
          return ball_bin({u[0] / r, u[1] / r, u[2] / r});
        },
        equal(32));
  }
  SUBCASE("ellipsoid") {
    const Vec3 a{0.05, 0.02, 0.03};
    const auto o = object_of({geom(ShapeType::ellipsoid, a, kShift, kTurn)});
    const auto& g = o.shape->geoms()[0];
    check_uniform(
        o,
        [&](const Vec3& x) {
          const Vec3 u = into(g.pos, g.quat, x);
          return ball_bin({u[0] / a[0], u[1] / a[1], u[2] / a[2]});
        },
        equal(32));
  }
}

TEST_CASE("object targets: uniform in a capsule (its cylinder and its two caps)") {
  const double r = 0.015, h = 0.04;
  const auto o = object_of({geom(ShapeType::capsule, {r, h, 0}, kShift, kTurn)});
  const auto& g = o.shape->geoms()[0];
  const double v_cyl = kPi * r * r * 2 * h, v_cap = 2.0 / 3.0 * kPi * r * r * r;
  const double v = v_cyl + 2 * v_cap;
  std::vector<double> p(64 + 2 * 16);
  for (int b = 0; b < 64; ++b) p[static_cast<std::size_t>(b)] = v_cyl / v / 64;
  for (int b = 64; b < 96; ++b) p[static_cast<std::size_t>(b)] = v_cap / v / 16;
  check_uniform(
      o,
      [&](const Vec3& x) {
        const Vec3 u = into(g.pos, g.quat, x);
        if (std::abs(u[2]) <= h) return cylinder_bin(u, r, h);
        const double side = u[2] > 0 ? 1.0 : -1.0;
        // The cap's half ball: 4 shells x the 4 quadrants in x and y.
        const int b = ball_bin({u[0] / r, u[1] / r, (u[2] - side * h) / r});
        if (b < 0) return -1;
        const int shell = b % 4, octant = b / 4;
        return 64 + (side > 0 ? 16 : 0) + shell + 4 * (octant & 3);
      },
      p);
}

TEST_CASE("object targets: uniform in a convex mesh (a prism's hull, extra points inside)") {
  // The wedge's section, triangle A B C in x-z, extruded along y; one more point inside the hull
  // that the hull leaves out.
  const double L = 0.10, W = 0.05, H = 0.06;
  ObjectGeom g = geom(ShapeType::convex, {}, kShift, kTurn);
  const std::array<std::array<double, 2>, 3> tri{{{-L / 2, -H / 2}, {L / 2, -H / 2}, {0, H / 2}}};
  for (const double y : {-W / 2, W / 2}) {
    for (const auto& v : tri) g.vertices.insert(g.vertices.end(), {v[0], y, v[1]});
  }
  g.vertices.insert(g.vertices.end(), {0.0, 0.0, 0.0});
  const auto o = object_of({g});
  const auto& gg = o.shape->geoms()[0];
  // 4 slabs along y x the 16 equal triangles of the section subdivided in 4 x 4: a point's cell
  // is floor(4 lambda) of its barycentric coordinates (i, j, k), i + j + k = 2 or 3.
  std::map<std::array<int, 3>, int> index;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      for (int k = 0; k < 4; ++k) {
        if (i + j + k == 2 || i + j + k == 3) index[{i, j, k}] = static_cast<int>(index.size());
      }
    }
  }
  REQUIRE(index.size() == 16);
  check_uniform(
      o,
      [&](const Vec3& x) {
        const Vec3 u = into(gg.pos, gg.quat, x);
        if (std::abs(u[1]) > W / 2 * (1 + 1e-9)) return -1;
        // Barycentric coordinates in the section.
        const double x0 = tri[0][0], z0 = tri[0][1];
        const double ax = tri[1][0] - x0, az = tri[1][1] - z0;
        const double bx = tri[2][0] - x0, bz = tri[2][1] - z0;
        const double det = ax * bz - az * bx;
        const double lb = ((u[0] - x0) * bz - (u[2] - z0) * bx) / det;
        const double lc = (ax * (u[2] - z0) - az * (u[0] - x0)) / det;
        const double la = 1 - lb - lc;
        if (la < -1e-9 || lb < -1e-9 || lc < -1e-9) return -1;
        const std::array<int, 3> key{cell(la, 4), cell(lb, 4), cell(lc, 4)};
        const auto it = index.find(key);
        if (it == index.end()) return -1;
        return it->second + 16 * cell((u[1] + W / 2) / W, 4);
      },
      equal(64));
}

TEST_CASE("object targets: uniform in a union of two overlapping boxes (a T)") {
  // The bar: half sizes (0.06, 0.015, 0.015) at z = 0.045; the stem: (0.015, 0.015, 0.045) at the
  // origin, overlapping the bar by 0.03 x 0.03 x 0.015 m. Cells: a 4 x 4 x 4 grid of the bound,
  // each of probability vol(union in cell) / vol(union), exact for boxes.
  struct Aabb {
    Vec3 lo, hi;
  };
  const Aabb bar{{-0.06, -0.015, 0.03}, {0.06, 0.015, 0.06}};
  const Aabb stem{{-0.015, -0.015, -0.045}, {0.015, 0.015, 0.045}};
  const auto centre = [](const Aabb& b) {
    return Vec3{(b.lo[0] + b.hi[0]) / 2, (b.lo[1] + b.hi[1]) / 2, (b.lo[2] + b.hi[2]) / 2};
  };
  const auto half = [](const Aabb& b) {
    return Vec3{(b.hi[0] - b.lo[0]) / 2, (b.hi[1] - b.lo[1]) / 2, (b.hi[2] - b.lo[2]) / 2};
  };
  const auto o = object_of({geom(ShapeType::box, half(bar), centre(bar)),
                            geom(ShapeType::box, half(stem), centre(stem))});
  const Vec3 lo{-0.06, -0.015, -0.045}, hi{0.06, 0.015, 0.06};
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(o.bound_centre[k] == doctest::Approx((lo[k] + hi[k]) / 2));
    CHECK(o.bound_half[k] == doctest::Approx((hi[k] - lo[k]) / 2));
  }
  const auto overlap = [](const Aabb& a, const Aabb& b) {
    double v = 1;
    for (std::size_t k = 0; k < 3; ++k) {
      v *= std::max(0.0, std::min(a.hi[k], b.hi[k]) - std::max(a.lo[k], b.lo[k]));
    }
    return v;
  };
  const Aabb both{{-0.015, -0.015, 0.03}, {0.015, 0.015, 0.045}};
  const double total = overlap(bar, bar) + overlap(stem, stem) - overlap(both, both);
  std::vector<double> p(64);
  for (int b = 0; b < 64; ++b) {
    const int idx[3] = {b % 4, (b / 4) % 4, b / 16};
    Aabb c;
    for (std::size_t k = 0; k < 3; ++k) {
      const double w = (hi[k] - lo[k]) / 4;
      c.lo[k] = lo[k] + w * idx[k];
      c.hi[k] = c.lo[k] + w;
    }
    p[static_cast<std::size_t>(b)] =
        (overlap(c, bar) + overlap(c, stem) - overlap(c, both)) / total;
  }
  // Cells the union misses get no points; the statistic runs over those it reaches.
  std::vector<int> keep;
  std::vector<double> kept_p;
  for (int b = 0; b < 64; ++b) {
    if (p[static_cast<std::size_t>(b)] > 0) {
      keep.push_back(b);
      kept_p.push_back(p[static_cast<std::size_t>(b)]);
    }
  }
  check_uniform(
      o,
      [&](const Vec3& x) {
        int b = 0, stride = 1;
        for (std::size_t k = 0; k < 3; ++k) {
          if (x[k] < lo[k] - 1e-9 || x[k] > hi[k] + 1e-9) return -1;
          b += stride * cell((x[k] - lo[k]) / (hi[k] - lo[k]), 4);
          stride *= 4;
        }
        const auto it = std::find(keep.begin(), keep.end(), b);
        return it == keep.end() ? -1 : static_cast<int>(it - keep.begin());
      },
      kept_p);
}

TEST_CASE("object targets: the shipped scenes' objects (the bottle: belly and neck by volume)") {
  const auto s = tbe::PandaScene::load(TBE_SCENE_DIR "/panda_bottle.xml");
  const tbe::SceneObject& o = s.index.object;
  const auto geoms = o.shape->geoms();
  REQUIRE(geoms.size() == 2);
  const double v0 = kPi * geoms[0].size[0] * geoms[0].size[0] * 2 * geoms[0].size[1];
  const double v1 = kPi * geoms[1].size[0] * geoms[1].size[0] * 2 * geoms[1].size[1];
  std::vector<double> p(128);
  for (int b = 0; b < 64; ++b) {
    p[static_cast<std::size_t>(b)] = v0 / (v0 + v1) / 64;
    p[static_cast<std::size_t>(64 + b)] = v1 / (v0 + v1) / 64;
  }
  check_uniform(
      o,
      [&](const Vec3& x) {
        for (int i = 0; i < 2; ++i) {
          const auto& g = geoms[static_cast<std::size_t>(i)];
          const int b = cylinder_bin(into(g.pos, g.quat, x), g.size[0], g.size[1]);
          if (b >= 0) return 64 * i + b;
        }
        return -1;
      },
      p);
}
