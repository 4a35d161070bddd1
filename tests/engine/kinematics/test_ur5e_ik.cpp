// Inverse kinematics of a 6-joint arm (issue 35): the UR5e of scenes/ur5e_box.xml, named by the
// robot section of tools/configs/ur5e.yaml. Random reachable tcp poses (the forward kinematics
// of random configurations) solved from perturbed seeds and checked back against the UR5e's DH
// table, the second way to compute the tcp, to 1e-6 m and 1e-6 rad.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>

#include <mujoco/mujoco.h>
#include <Eigen/Dense>

#include "support/ur5e_dh.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/kinematics/inverse_kinematics.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/task/config.hpp"

namespace {

tbe::RobotDescription ur5e_robot() {
  return tbe::load_episode_config(TBE_SOURCE_DIR "/tools/configs/ur5e.yaml").robot;
}

struct Ur5e {
  tbe::PandaScene scene =
      tbe::PandaScene::load(TBE_SCENE_DIR "/ur5e_box.xml", tbe::ObjectSelection{}, ur5e_robot());
  tbe::DataPtr data = tbe::make_data(*scene.model);
  const mjModel& m() const { return *scene.model; }
  const tbe::PandaIndex& ix() const { return scene.index; }
};

// The smallest singular value of the tcp's 6 x 6 Jacobian at q (rows m and rad).
double smallest_singular_value(Ur5e& u, const tbe::ArmConfig& q) {
  tbe::tcp_pose(u.m(), *u.data, u.ix(), q);
  std::vector<mjtNum> jac(6 * static_cast<std::size_t>(u.m().nv));
  mj_comPos(&u.m(), u.data.get());
  mj_jacSite(&u.m(), u.data.get(), jac.data(), jac.data() + 3 * u.m().nv, u.ix().tcp_site);
  Eigen::Matrix<double, 6, 6> j;
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c)
      j(r, c) = jac[static_cast<std::size_t>(r * u.m().nv + u.ix().arm_dof[c])];
  }
  return Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>>(j).singularValues()[5];
}

}  // namespace

TEST_CASE("ur5e ik: the index holds 6 joints and pads the seventh slot") {
  Ur5e u;
  CHECK(u.ix().joints == 6);
  for (int j = 0; j < 6; ++j) CHECK(u.ix().arm_qpos[j] == j);
  CHECK(u.ix().arm_joint[6] == -1);
  CHECK(u.ix().arm_dof[6] == -1);
  CHECK(u.ix().q_min[6] == 0);
  CHECK(u.ix().q_max[6] == 0);
  CHECK(u.ix().tau_max[3] == 28);
}

TEST_CASE("ur5e ik: random reachable tcp poses round-trip to 1e-6 m and 1e-6 rad") {
  Ur5e u;
  tbe::IkConfig cfg;
  cfg.position_tolerance = 1e-8;
  cfg.orientation_tolerance = 1e-8;
  cfg.max_iterations = 400;
  cfg.nullspace_gain = 0;
  tbe::Rng rng(35);
  int solved = 0, trials = 0;
  double worst_p = 0, worst_r = 0;
  while (trials < 100) {
    // A configuration inside +-pi (inside every joint's range) away from singularities.
    tbe::ArmConfig q{};
    for (int j = 0; j < 6; ++j) q[j] = rng.uniform(-3.0, 3.0);
    if (smallest_singular_value(u, q) < 0.05) continue;
    ++trials;
    const tbe::TcpPose want = tbe::tcp_pose(u.m(), *u.data, u.ix(), q);
    tbe::IkTarget target;
    target.position = want.position;
    target.orientation = tbe::TcpOrientation::full_rotation;
    target.rotation = want.rotation;
    tbe::ArmConfig seed = q;
    for (int j = 0; j < 6; ++j) seed[j] += rng.uniform(-0.3, 0.3);
    const tbe::IkResult r =
        tbe::solve_ik(u.m(), *u.data, u.ix(), target, seed, cfg, rng.split(trials));
    if (!r.success) continue;
    ++solved;
    CHECK(r.q[6] == 0);  // the padding slot never moves
    for (int j = 0; j < 6; ++j) {
      CHECK(r.q[j] >= u.ix().q_min[j]);
      CHECK(r.q[j] <= u.ix().q_max[j]);
    }
    // Back through the DH table, not MuJoCo.
    const Eigen::Isometry3d tcp =
        tbe::test::ur5e_tcp({r.q[0], r.q[1], r.q[2], r.q[3], r.q[4], r.q[5]});
    const Eigen::Vector3d p_want(want.position[0], want.position[1], want.position[2]);
    const Eigen::Matrix3d r_want =
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(want.rotation.data());
    worst_p = std::max(worst_p, (tcp.translation() - p_want).norm());
    worst_r = std::max(worst_r, Eigen::AngleAxisd(tcp.rotation() * r_want.transpose()).angle());
  }
  MESSAGE("solved ", solved, " of ", trials, "; worst ", worst_p, " m, ", worst_r, " rad");
  CHECK(solved == trials);
  CHECK(worst_p < 1e-6);
  CHECK(worst_r < 1e-6);
}

TEST_CASE("ur5e ik: fingers-down targets over the table are reached from home") {
  Ur5e u;
  const tbe::ArmConfig home = [&] {
    tbe::ArmConfig q{};
    for (int j = 0; j < 6; ++j)
      q[j] = u.m().key_qpos[u.ix().home_key * u.m().nq + u.ix().arm_qpos[j]];
    return q;
  }();
  tbe::Rng rng(7);
  for (int t = 0; t < 30; ++t) {
    tbe::IkTarget target;
    target.position = {rng.uniform(0.35, 0.65), rng.uniform(-0.2, 0.2), rng.uniform(0.05, 0.3)};
    target.orientation = tbe::TcpOrientation::down_fixed_yaw;
    target.yaw = rng.uniform(-1.5, 1.5);
    const tbe::IkResult r = tbe::solve_ik(u.m(), *u.data, u.ix(), target, home, {}, rng.split(t));
    CAPTURE(t);
    CHECK(r.success);
    const tbe::TcpPose p = tbe::tcp_pose(u.m(), *u.data, u.ix(), r.q);
    const Eigen::Isometry3d dh =
        tbe::test::ur5e_tcp({r.q[0], r.q[1], r.q[2], r.q[3], r.q[4], r.q[5]});
    for (int k = 0; k < 3; ++k) {
      CHECK(std::abs(p.position[k] - target.position[k]) < 1e-5);
      CHECK(std::abs(dh.translation()[k] - target.position[k]) < 1e-5);
    }
    CHECK(dh.rotation()(2, 2) < -0.9999);  // tcp z down
  }
}

TEST_CASE("ur5e ik: a full_rotation target that is not a rotation is refused") {
  Ur5e u;
  tbe::IkTarget target;
  target.position = {0.5, 0, 0.2};
  target.orientation = tbe::TcpOrientation::full_rotation;
  target.rotation = {1, 0, 0, 0, 1, 0, 0, 0, -1};  // a reflection
  CHECK_THROWS_WITH_AS(tbe::solve_ik(u.m(), *u.data, u.ix(), target, {}, {}, tbe::Rng(1)),
                       "inverse kinematics: the target rotation is not a rotation",
                       tbe::InputError);
}
