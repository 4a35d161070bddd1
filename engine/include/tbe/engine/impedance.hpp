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

#include "tbe/engine/scene.hpp"

namespace tbe {

struct ImpedanceGains {
  std::array<double, kArmDof> stiffness{};  // Nm/rad
  std::array<double, kArmDof> damping{};    // Nm s/rad
};

// Stiff gains for localisation (close to Franka's joint-impedance example).
ImpedanceGains localisation_gains();
// Softer gains used while grasping, as in the paper.
ImpedanceGains grasp_gains();

// Writes the arm actuators' ctrl in `d` from the state in `d` (after mj_forward or mj_step's
// position/velocity stages, so qfrc_bias is current) and the set-points q_d, dq_d (7 each).
void apply_joint_impedance(const mjModel& m, mjData& d, const PandaIndex& ix,
                           const ImpedanceGains& gains, const double* q_d, const double* dq_d);

// A joint-space reference sampled at a fixed period: the command sequence a rollout and the
// robot both follow.
struct JointTrajectory {
  double dt = 0.001;           // s between samples
  std::vector<double> q;       // (steps x 7) set-point positions, rad
  std::vector<double> dq;      // (steps x 7) set-point velocities, rad/s
  double finger_width = 0.08;  // commanded opening of the hand (m, both fingers together)

  [[nodiscard]] std::size_t steps() const { return q.size() / kArmDof; }
  [[nodiscard]] const double* q_at(std::size_t k) const { return q.data() + kArmDof * k; }
  [[nodiscard]] const double* dq_at(std::size_t k) const { return dq.data() + kArmDof * k; }
  [[nodiscard]] double duration() const { return dt * static_cast<double>(steps()); }
  // The first `steps` samples.
  [[nodiscard]] JointTrajectory prefix(std::size_t steps) const;
  // The same into `out` (its storage reused; out must not be *this).
  void prefix(std::size_t steps, JointTrajectory& out) const;
};

// The same motion sampled every `dt` seconds: cubic Hermite interpolation of the samples'
// positions and velocities (sample k is at time (k + 1) * traj.dt, the start q0 with zero
// velocity at time 0), so positions and velocities are continuous and samples that fall on the
// original ones reproduce them. `q0`: (7) the start configuration. Throws InputError for dt <= 0.
JointTrajectory resample(const JointTrajectory& traj, const double* q0, double dt);

}  // namespace tbe
