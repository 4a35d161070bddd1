// The grasp on any rigid object (task/grasp.hpp, issue 34): on a box it answers as the box
// predicate on every particle; on a cylinder its boundaries are where the geometry puts them;
// the load-time check and the grasp target.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "tbe/engine/core/angles.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/object_geometry.hpp"
#include "tbe/engine/task/grasp.hpp"

using namespace tbe;
using kernels::ObjectGeom;
using kernels::ObjectShape;
using kernels::ShapeType;

namespace {

constexpr double kPi = std::numbers::pi;
const std::array<double, 3> kHalf{0.05, 0.025, 0.03};

// The box as one convex geom (its eight corners): the general path.
ObjectShape box_hull(const std::array<double, 3>& h) {
  ObjectGeom g;
  g.type = ShapeType::convex;
  for (int c = 0; c < 8; ++c) {
    g.vertices.push_back(c & 1 ? h[0] : -h[0]);
    g.vertices.push_back(c & 2 ? h[1] : -h[1]);
    g.vertices.push_back(c & 4 ? h[2] : -h[2]);
  }
  return ObjectShape({g});
}

// The same box as a box geom turned a quarter turn in the body (sizes swapped): the general
// path too.
ObjectShape box_turned(const std::array<double, 3>& h) {
  ObjectGeom g;
  g.type = ShapeType::box;
  g.size = {h[1], h[0], h[2]};
  g.quat = {std::cos(kPi / 4), 0, 0, std::sin(kPi / 4)};
  return ObjectShape({g});
}

ObjectShape cylinder(double r, double half_height) {
  return ObjectShape({ObjectGeom{ShapeType::cylinder, {r, half_height, 0}, {}, {1, 0, 0, 0}, {}}});
}

// A particle `along` and `across` the estimate's frame and turned by `yaw` from it.
Pose offset(const Pose& est, double along, double across, double yaw) {
  const double ye = yaw_of(est.quat), c = std::cos(ye), s = std::sin(ye);
  return {{est.pos[0] + c * along - s * across, est.pos[1] + s * along + c * across, est.pos[2]},
          with_yaw(yaw, est.quat)};
}

Belief random_belief(std::mt19937_64& rng, std::size_t n) {
  std::normal_distribution<double> pos(0, 0.015), yaw(0, 0.5);
  std::uniform_real_distribution<double> u(-3, 0);
  Belief b(n);
  const double y0 = 0.3 * u(rng);
  for (std::size_t i = 0; i < n; ++i) {
    const double side = i % 3 == 0 ? 0.06 : 0.0;  // a second mode
    b.set_pose(i, {{0.5 + pos(rng), side + pos(rng), 0.03}, with_yaw(y0 + yaw(rng))});
    b.log_w[i] = u(rng);
  }
  b.normalise();
  return b;
}

}  // namespace

TEST_CASE("object grasp: on a box the general path answers as the box predicate") {
  std::mt19937_64 rng(11);
  GraspConfig other;  // margins and a tolerance other than the defaults
  other.lateral_margin = 0.003;
  other.end_margin = 0.012;
  other.yaw_tolerance = 0.4;
  for (const GraspConfig& g : {GraspConfig{}, other}) {
    const ObjectShape hull = box_hull(kHalf), turned = box_turned(kHalf);
    std::uniform_real_distribution<double> along(-0.06, 0.06), across(-0.03, 0.03), yaw(-1.2, 1.2);
    std::uniform_real_distribution<double> ex(0.4, 0.6), ey(-0.2, 0.2), eyaw(-kPi, kPi);
    int successes = 0, pairs = 0;
    for (int k = 0; k < 20000; ++k) {
      const Pose est{{ex(rng), ey(rng), 0.03}, with_yaw(eyaw(rng))};
      const Pose p = offset(est, along(rng), across(rng), yaw(rng));
      const bool box = grasp_succeeds_on(est, p, kHalf, g);
      INFO("pair ", k);
      CHECK(grasp_succeeds_on(est, p, hull, g) == box);
      CHECK(grasp_succeeds_on(est, p, turned, g) == box);
      CHECK(grasp_succeeds_on(est, p, ObjectShape::box(kHalf), g) == box);
      successes += box;
      ++pairs;
    }
    MESSAGE(successes, " of ", pairs, " pairs succeed");
    CHECK(successes > 1000);  // both sides of the boundary are exercised
    CHECK(successes < 19000);

    // grasp_estimate and P(grasp) on random beliefs: the single centred box takes the box's code
    // (the same bits); the hull the general path (the same pose to rounding, the same share).
    for (int trial = 0; trial < 6; ++trial) {
      const Belief b = random_belief(rng, 150);
      const GraspEstimate e = grasp_estimate(b, kHalf, g);
      const GraspEstimate same = grasp_estimate(b, ObjectShape::box(kHalf), g);
      CHECK(same.probability == e.probability);
      CHECK(same.pose.pos == e.pose.pos);
      CHECK(same.pose.quat == e.pose.quat);
      const GraspEstimate h = grasp_estimate(b, hull, g);
      CHECK(h.probability == e.probability);
      for (int c = 0; c < 3; ++c)
        CHECK(h.pose.pos[c] == doctest::Approx(e.pose.pos[c]).epsilon(1e-12));
      CHECK(std::abs(wrap_half_turn(yaw_of(h.pose.quat) - yaw_of(e.pose.quat))) < 1e-12);
      CHECK(grasp_success_probability(b, hull, g) == e.probability);
      // On every particle, the estimate's grasp succeeds by both paths alike.
      for (std::size_t i = 0; i < b.size(); ++i) {
        CHECK(grasp_succeeds_on(e.pose, b.pose(i), hull, g) ==
              grasp_succeeds_on(e.pose, b.pose(i), kHalf, g));
      }
    }
  }
}

TEST_CASE("object grasp: a standing cylinder's boundaries, at any yaw") {
  // Radius 0.025 m: the fingers' axes at open_width / 2 + finger_radius keep finger_radius +
  // lateral_margin from it up to open_width / 2 - lateral_margin - 0.025 m across; the closing
  // line passes within pivot_offset of its centre.
  const ObjectShape cyl = cylinder(0.025, 0.03);
  const GraspConfig g;
  GraspConfig loose = g;
  loose.pivot_offset = 1.0;
  const double across = 0.5 * g.open_width - g.lateral_margin - 0.025;
  const double ends = 0.025 - g.end_margin;
  REQUIRE(across > 0.01);
  REQUIRE(ends > g.pivot_offset + 0.005);
  constexpr double d = 1e-4;
  const Pose est{{0.5, 0.0, 0.03}, with_yaw(0.4)};
  CHECK(grasp_succeeds_on(est, est, cyl, g));
  for (const double yaw : {0.0, 0.9, 2.0, -1.4}) {  // round: no yaw tolerance
    INFO("yaw ", yaw);
    CHECK(grasp_succeeds_on(est, offset(est, 0, across - d, yaw), cyl, g));
    CHECK_FALSE(grasp_succeeds_on(est, offset(est, 0, across + d, yaw), cyl, g));
    CHECK(grasp_succeeds_on(est, offset(est, 0, -across + d, yaw), cyl, g));
    CHECK_FALSE(grasp_succeeds_on(est, offset(est, 0, -across - d, yaw), cyl, g));
    CHECK(grasp_succeeds_on(est, offset(est, g.pivot_offset - d, 0, yaw), cyl, g));
    CHECK_FALSE(grasp_succeeds_on(est, offset(est, g.pivot_offset + d, 0, yaw), cyl, g));
    CHECK(grasp_succeeds_on(est, offset(est, -g.pivot_offset + d, 0, yaw), cyl, g));
    CHECK_FALSE(grasp_succeeds_on(est, offset(est, -g.pivot_offset - d, 0, yaw), cyl, g));
    // Without the pivot, the end margin: the exits end_margin inside its 0.025 m extent.
    CHECK(grasp_succeeds_on(est, offset(est, ends - d, 0, yaw), cyl, loose));
    CHECK_FALSE(grasp_succeeds_on(est, offset(est, ends + d, 0, yaw), cyl, loose));
    CHECK_FALSE(grasp_succeeds_on(est, offset(est, 0.04, 0, yaw), cyl, g));  // the line misses
  }
  // A wide belief: P(grasp) in (0, 1), the estimate near the particles' centre.
  std::mt19937_64 rng(3);
  const Belief b = random_belief(rng, 200);
  const GraspEstimate e = grasp_estimate(b, cyl, g);
  CHECK(e.probability > 0);
  CHECK(e.probability < 1);
  CHECK(grasp_success_probability(b, cyl, g) == e.probability);
}

TEST_CASE("object grasp: a lying capsule closes across its axis, with the yaw tolerance") {
  // Axis along body x (a quarter turn about y): 2 r = 0.04 m across, 0.04 + 2 r along.
  ObjectGeom cap{
      ShapeType::capsule, {0.02, 0.04, 0}, {}, {std::cos(kPi / 4), 0, std::sin(kPi / 4), 0}, {}};
  const ObjectShape shape({cap});
  const GraspConfig g;
  const Pose est{{0.5, 0.1, 0.02}, with_yaw(-0.3)};
  const NarrowestWidth n = narrowest_width(shape, est);
  CHECK_FALSE(n.round);
  CHECK(n.width == doctest::Approx(0.04).epsilon(1e-9));
  const GraspTarget t = grasp_target(est, shape, g);
  CHECK(std::abs(wrap_half_turn(t.yaw - (-0.3))) < 1e-9);  // the hand's y across the axis
  CHECK(t.position[0] == doctest::Approx(0.5));
  CHECK(t.position[1] == doctest::Approx(0.1));
  CHECK(grasp_succeeds_on(est, offset(est, 0, 0, g.yaw_tolerance - 0.01), shape, g));
  CHECK_FALSE(grasp_succeeds_on(est, offset(est, 0, 0, g.yaw_tolerance + 0.01), shape, g));
  // Along its axis: within pivot_offset of its centre; without the pivot, the exits end_margin
  // inside its 0.06 m extent.
  CHECK(grasp_succeeds_on(est, offset(est, g.pivot_offset - 1e-4, 0, 0), shape, g));
  CHECK_FALSE(grasp_succeeds_on(est, offset(est, g.pivot_offset + 1e-4, 0, 0), shape, g));
  GraspConfig loose = g;
  loose.pivot_offset = 1.0;
  CHECK(grasp_succeeds_on(est, offset(est, 0.06 - g.end_margin - 1e-4, 0, 0), shape, loose));
  CHECK_FALSE(grasp_succeeds_on(est, offset(est, 0.06 - g.end_margin + 1e-4, 0, 0), shape, loose));
}

TEST_CASE("object grasp: the grasp target") {
  const GraspConfig g;
  const Pose est{{0.5, -0.05, 0.0299}, with_yaw(0.25)};
  // The box's: the estimate raised by grasp_height, its yaw; the single centred box alike.
  const GraspTarget box = grasp_target(est, g);
  CHECK(box.position == std::array<double, 3>{0.5, -0.05, 0.0299 + g.grasp_height});
  CHECK(box.yaw == yaw_of(est.quat));
  const GraspTarget same = grasp_target(est, ObjectShape::box(kHalf), g);
  CHECK(same.position == box.position);
  CHECK(same.yaw == box.yaw);
  // A standing cylinder centred on its body: the same target (so execute_grasp on the estimate
  // is this grasp), and a low puck's tcp kept finger_depth + support_clearance above its base.
  const GraspTarget cyl = grasp_target(est, cylinder(0.025, 0.03), g);
  for (int c = 0; c < 3; ++c) CHECK(cyl.position[c] == doctest::Approx(box.position[c]));
  CHECK(cyl.yaw == doctest::Approx(box.yaw));
  const Pose puck{{0.5, 0, 0.008}, {1, 0, 0, 0}};
  CHECK(grasp_target(puck, cylinder(0.02, 0.008), g).position[2] ==
        doctest::Approx(0.0 + g.finger_depth + g.support_clearance));
  // A 16 cm bottle: the tcp goes up until the hand's underside clears its top by
  // support_clearance (the pads close on the neck), not to its middle.
  const ObjectShape bottle(
      {ObjectGeom{ShapeType::cylinder, {0.03, 0.05, 0}, {}, {1, 0, 0, 0}, {}},
       ObjectGeom{ShapeType::cylinder, {0.012, 0.03, 0}, {0, 0, 0.08}, {1, 0, 0, 0}, {}}});
  const Pose standing{{0.5, 0, 0.05}, {1, 0, 0, 0}};
  CHECK(grasp_target(standing, bottle, g).position[2] ==
        doctest::Approx(0.05 + 0.11 + g.support_clearance - g.hand_height));
  // A sphere off its body origin: the target follows the footprint's centre.
  const ObjectShape ball(
      {ObjectGeom{ShapeType::sphere, {0.02, 0, 0}, {0.03, 0, 0}, {1, 0, 0, 0}, {}}});
  const GraspTarget bt = grasp_target({{0.5, 0, 0.02}, with_yaw(kPi / 2)}, ball, g);
  CHECK(bt.position[0] == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(bt.position[1] == doctest::Approx(0.03).epsilon(1e-12));
}
