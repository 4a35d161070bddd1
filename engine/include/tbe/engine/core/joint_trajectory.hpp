// A joint-space reference sampled at a fixed period: the command sequence a rollout and the robot
// both follow.
#pragma once

#include <cstddef>
#include <vector>

#include "tbe/engine/core/joint_state.hpp"

namespace tbe {

// A joint-space reference sampled at a fixed period: the command sequence a rollout and the
// robot both follow.
struct JointTrajectory {
  double dt = 0.001;           // s between samples
  std::vector<double> q;       // (steps x 7) set-point positions, rad
  std::vector<double> dq;      // (steps x 7) set-point velocities, rad/s
  double finger_width = 0.08;  // commanded opening of the hand (m, both fingers together)

  [[nodiscard]] std::size_t steps() const { return q.size() / kMaxArmDof; }
  [[nodiscard]] const double* q_at(std::size_t k) const { return q.data() + kMaxArmDof * k; }
  [[nodiscard]] const double* dq_at(std::size_t k) const { return dq.data() + kMaxArmDof * k; }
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
