// Damped-least-squares IK of the tcp on the real Panda scene: reachable targets from forward
// kinematics, fingers-down targets with free and fixed yaw, joint limits, clean failure.
#include <doctest/doctest.h>

#include <cmath>
#include <memory>
#include <numbers>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/kinematics/inverse_kinematics.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/scene.hpp"

namespace {

struct Fixture {
  tbe::PandaScene scene = tbe::PandaScene::load(TBE_SCENE_DIR "/panda_box.xml");
  tbe::DataPtr data = tbe::make_data(*scene.model);
  const mjModel& m() const { return *scene.model; }
  mjData& d() { return *data; }
  const tbe::PandaIndex& ix() const { return scene.index; }
  tbe::ArmConfig home() const {
    tbe::ArmConfig q{};
    for (int j = 0; j < 7; ++j)
      q[j] = m().key_qpos[scene.index.home_key * m().nq + ix().arm_qpos[j]];
    return q;
  }
};

bool within_limits(const tbe::PandaIndex& ix, const tbe::ArmConfig& q) {
  for (int j = 0; j < 7; ++j) {
    if (!(q[j] >= ix.q_min[j] && q[j] <= ix.q_max[j])) return false;
  }
  return true;
}

double distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

}  // namespace

TEST_CASE("ik: the home pose points the fingers down with yaw 0") {
  Fixture f;
  const tbe::TcpPose p = tbe::tcp_pose(f.m(), f.d(), f.ix(), f.home());
  CHECK(p.rotation[8] < -0.999);  // tcp z . world z
  CHECK(std::abs(tbe::tcp_yaw(p.rotation)) < 1e-2);
}

TEST_CASE("ik: reaches positions of random configurations to 1e-4 m within the limits") {
  Fixture f;
  tbe::Rng rng(21);
  int solved = 0;
  const int trials = 60;
  for (int t = 0; t < trials; ++t) {
    tbe::ArmConfig q{};
    for (int j = 0; j < 7; ++j) {
      const double mid = 0.5 * (f.ix().q_min[j] + f.ix().q_max[j]);
      const double half = 0.5 * (f.ix().q_max[j] - f.ix().q_min[j]);
      q[j] = mid + 0.9 * half * (2 * rng.uniform() - 1);
    }
    const auto truth = tbe::tcp_pose(f.m(), f.d(), f.ix(), q);
    tbe::IkTarget target;
    target.position = truth.position;
    target.orientation = tbe::TcpOrientation::position_only;
    const tbe::IkResult r =
        tbe::solve_ik(f.m(), f.d(), f.ix(), target, f.home(), tbe::IkConfig{}, rng.split(t));
    CHECK(within_limits(f.ix(), r.q));
    // The reported error is the true one.
    const auto reached = tbe::tcp_pose(f.m(), f.d(), f.ix(), r.q);
    CHECK(std::abs(distance(reached.position, truth.position) - r.position_error) < 1e-12);
    if (r.success) {
      ++solved;
      CHECK(r.position_error < 1e-4);
    }
    CHECK(r.attempts >= 1);
  }
  MESSAGE("position-only IK solved " << solved << " / " << trials);
  CHECK(solved == trials);
}

TEST_CASE("ik: fingers-down targets over the table, free and fixed yaw") {
  Fixture f;
  tbe::Rng rng(22);
  int solved_free = 0, solved_fixed = 0, iters = 0;
  const int trials = 60;
  for (int t = 0; t < trials; ++t) {
    tbe::IkTarget target;
    target.position = {rng.uniform(0.3, 0.7), rng.uniform(-0.3, 0.3), rng.uniform(0.02, 0.3)};
    target.orientation = tbe::TcpOrientation::down_free_yaw;
    const tbe::IkResult r =
        tbe::solve_ik(f.m(), f.d(), f.ix(), target, f.home(), tbe::IkConfig{}, rng.split(2 * t));
    CHECK(within_limits(f.ix(), r.q));
    iters += r.iterations;
    if (r.success) {
      ++solved_free;
      const auto p = tbe::tcp_pose(f.m(), f.d(), f.ix(), r.q);
      CHECK(distance(p.position, target.position) < 1e-4);
      CHECK(std::acos(std::min(1.0, -p.rotation[8])) < 1e-3);
    }
    // An explicit yaw (the grasp case), accepted modulo pi.
    target.orientation = tbe::TcpOrientation::down_fixed_yaw;
    target.yaw = rng.uniform(-std::numbers::pi / 2, std::numbers::pi / 2);
    target.yaw_modulo_pi = true;
    const tbe::IkResult rf = tbe::solve_ik(f.m(), f.d(), f.ix(), target, f.home(), tbe::IkConfig{},
                                           rng.split(2 * t + 1));
    CHECK(within_limits(f.ix(), rf.q));
    if (rf.success) {
      ++solved_fixed;
      const auto p = tbe::tcp_pose(f.m(), f.d(), f.ix(), rf.q);
      CHECK(distance(p.position, target.position) < 1e-4);
      CHECK(p.rotation[8] < -0.99999);
      const double dy = std::remainder(tbe::tcp_yaw(p.rotation) - target.yaw, std::numbers::pi);
      CHECK(std::abs(dy) < 1e-3);
    }
  }
  MESSAGE("fingers-down IK solved free " << solved_free << ", fixed yaw " << solved_fixed << " / "
                                         << trials << ", mean iterations (free) "
                                         << iters / trials);
  CHECK(solved_free == trials);
  CHECK(solved_fixed == trials);
}

TEST_CASE("ik: an explicit yaw without the pi symmetry is met exactly") {
  Fixture f;
  tbe::IkTarget target;
  target.position = {0.5, 0.05, 0.1};
  target.orientation = tbe::TcpOrientation::down_fixed_yaw;
  target.yaw = 0.6;
  const tbe::IkResult r =
      tbe::solve_ik(f.m(), f.d(), f.ix(), target, f.home(), tbe::IkConfig{}, tbe::Rng(3));
  REQUIRE(r.success);
  const auto p = tbe::tcp_pose(f.m(), f.d(), f.ix(), r.q);
  CHECK(tbe::tcp_yaw(p.rotation) == doctest::Approx(0.6).epsilon(1e-4));
  CHECK(r.orientation_error < 1e-4);
}

TEST_CASE("ik: an unreachable target 2 m away fails cleanly") {
  Fixture f;
  tbe::IkTarget target;
  target.position = {2.0, 0.0, 0.333};
  target.orientation = tbe::TcpOrientation::down_free_yaw;
  tbe::IkConfig cfg;
  const tbe::IkResult r = tbe::solve_ik(f.m(), f.d(), f.ix(), target, f.home(), cfg, tbe::Rng(4));
  CHECK_FALSE(r.success);
  CHECK(r.attempts == cfg.restarts + 1);
  CHECK(r.position_error > 0.8);
  CHECK(std::isfinite(r.orientation_error));
  CHECK(within_limits(f.ix(), r.q));
  MESSAGE("unreachable: error " << r.position_error << " m after " << r.iterations
                                << " iterations in " << r.attempts << " attempts");
}

TEST_CASE("ik: deterministic for a fixed stream, and non-finite input throws") {
  Fixture f;
  tbe::IkTarget target;
  target.position = {0.45, -0.2, 0.05};
  const auto a =
      tbe::solve_ik(f.m(), f.d(), f.ix(), target, f.home(), tbe::IkConfig{}, tbe::Rng(5));
  const auto b =
      tbe::solve_ik(f.m(), f.d(), f.ix(), target, f.home(), tbe::IkConfig{}, tbe::Rng(5));
  CHECK(a.q == b.q);
  CHECK(a.iterations == b.iterations);
  target.position[1] = std::nan("");
  CHECK_THROWS_AS(
      tbe::solve_ik(f.m(), f.d(), f.ix(), target, f.home(), tbe::IkConfig{}, tbe::Rng(5)),
      tbe::InputError);
}
