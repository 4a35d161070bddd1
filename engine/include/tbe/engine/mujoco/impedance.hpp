// Joint impedance control with gravity compensation, the Panda's low-level law, used both by the
// planner's rollouts and by the simulated robot (paper, Appendix E "Low-level control").
//
//   tau = K (q_d - q) + D (dq_d - dq) + c(q, dq),   c = MuJoCo's qfrc_bias (gravity + Coriolis)
//
// clipped to the actuators' torque limits.
#pragma once

#include <array>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/joint_trajectory.hpp"
#include "tbe/engine/mujoco/scene.hpp"

namespace tbe {

struct ImpedanceGains {
  std::array<double, kMaxArmDof> stiffness{};  // Nm/rad
  std::array<double, kMaxArmDof> damping{};    // Nm s/rad
};

// The robot's gains for localisation (RobotDescription::stiffness, damping; the Panda's: stiff,
// close to Franka's joint-impedance example) and while grasping (grasp_stiffness, grasp_damping;
// the Panda's: softer, as in the paper).
ImpedanceGains localisation_gains(const RobotDescription& robot);
ImpedanceGains grasp_gains(const RobotDescription& robot);
// The Panda's (RobotDescription's defaults).
ImpedanceGains localisation_gains();
ImpedanceGains grasp_gains();

// Writes the arm actuators' ctrl in `d` from the state in `d` (after mj_forward or mj_step's
// position/velocity stages, so qfrc_bias is current) and the set-points q_d, dq_d (7 each).
void apply_joint_impedance(const mjModel& m, mjData& d, const PandaIndex& ix,
                           const ImpedanceGains& gains, const double* q_d, const double* dq_d);

}  // namespace tbe
