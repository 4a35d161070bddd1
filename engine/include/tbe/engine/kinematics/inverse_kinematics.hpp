// Inverse kinematics of the robot's tcp site (any arm of 6 or 7 joints, PandaIndex::joints):
// damped least squares on MuJoCo's site Jacobian over the arm's dofs, joint limits respected,
// restarts from perturbed seeds, failures reported as data.
//
// Orientation targets are "fingers down" (tcp z axis = -world z) with either a free yaw about
// the vertical or a given yaw. Yaw convention: the fingers-down tcp frame with yaw psi is
//   R(psi) = RotZ(psi) * diag(1, -1, -1),
// i.e. tcp x = (cos psi, sin psi, 0), tcp y = (sin psi, -cos psi, 0), tcp z = (0, 0, -1). The
// Panda's home pose has psi = 0. The fingers close along tcp y, so a top grasp across the 5 cm
// width (box y axis) of a box with yaw phi uses psi = phi (or phi + pi: `yaw_modulo_pi`).
//
// The solver writes the arm's qpos of the caller's mjData and runs mj_kinematics + mj_comPos on
// it (other qpos entries are left as they are; the tcp does not depend on them). Per iteration
// it allocates nothing: the Jacobian buffers are allocated once per call.
#pragma once

#include <array>
#include <optional>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/mujoco/scene.hpp"

namespace tbe {

using ArmConfig = std::array<double, kMaxArmDof>;  // joint1..joint7, rad

enum class TcpOrientation {
  position_only,   // 3 task rows
  down_free_yaw,   // tcp z = -world z, any yaw: 5 task rows
  down_fixed_yaw,  // tcp frame = R(yaw) as above: 6 task rows
  full_rotation,   // tcp frame = IkTarget::rotation, any orientation: 6 task rows
};

struct IkTarget {
  std::array<double, 3> position{};  // m, world frame
  TcpOrientation orientation = TcpOrientation::down_free_yaw;
  double yaw = 0.0;            // rad, used by down_fixed_yaw
  bool yaw_modulo_pi = false;  // down_fixed_yaw: yaw and yaw + pi are both accepted
  // full_rotation: the tcp frame, row-major 3x3 (columns the tcp axes in the world frame, as
  // TcpPose::rotation); a proper rotation.
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
};

struct IkConfig {
  int max_iterations = 300;             // per attempt
  int restarts = 8;                     // extra attempts from perturbed seeds after a failure
  double position_tolerance = 1e-5;     // m
  double orientation_tolerance = 1e-4;  // rad
  double damping = 1e-2;                // lambda of (J J^T + lambda^2 I), task units (m)
  double orientation_weight = 0.3;      // m per rad: scales the rotation rows against positions
  double max_joint_step = 0.2;          // rad, largest |dq_j| per iteration
  double nullspace_gain = 0.1;          // share of (q_rest - q) pulled per iteration in null space
  double limit_margin = 1e-3;           // rad kept inside each joint range
  double restart_sigma = 0.5;           // rad, std dev of the seed perturbation on a restart
  // The posture the null-space term pulls toward; the seed when unset.
  std::optional<ArmConfig> rest_posture;
};

struct IkResult {
  bool success = false;
  ArmConfig q{};                 // best configuration found (the converged one on success)
  double position_error = 0;     // m, |p_target - p_tcp| at q
  double orientation_error = 0;  // rad: angle between tcp z and -world z (free yaw), angle of
                                 // the rotation to the target frame (fixed yaw), 0 (position)
  int iterations = 0;            // over all attempts
  int attempts = 0;              // 1 + restarts used
};

// The tcp pose at q: sets the arm qpos of d and runs mj_kinematics (and mj_comPos).
struct TcpPose {
  std::array<double, 3> position{};  // m, world
  std::array<double, 9> rotation{};  // row-major 3x3, columns are the tcp axes in world frame
};
TcpPose tcp_pose(const mjModel& m, mjData& d, const PandaIndex& ix, const ArmConfig& q);

// The fingers-down yaw of a tcp rotation (row-major 3x3): the angle of its x axis projected on
// the world xy plane, in (-pi, pi].
double tcp_yaw(const std::array<double, 9>& rotation);

// Solves from `seed` (clamped into the joint range); on failure restarts up to cfg.restarts
// times from seed + N(0, restart_sigma^2) per joint (clamped), attempt r drawing from
// rng.split(r). Returns the first converged attempt, else the attempt with the smallest error
// (success = false). Never throws for an unreachable target. Throws InputError for a non-finite
// target or seed or an invalid config (a full_rotation target that is not a rotation), MujocoError
// if MuJoCo fails.
IkResult solve_ik(const mjModel& m, mjData& d, const PandaIndex& ix, const IkTarget& target,
                  const ArmConfig& seed, const IkConfig& cfg, const Rng& rng);

}  // namespace tbe
