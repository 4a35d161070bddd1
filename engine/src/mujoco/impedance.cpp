#include "tbe/engine/mujoco/impedance.hpp"

#include <algorithm>
#include <cmath>

#include "tbe/engine/core/errors.hpp"

namespace tbe {

namespace {

ImpedanceGains gains_of(const std::vector<double>& k, const std::vector<double>& d) {
  if (k.size() != d.size() || k.empty() || k.size() > kMaxArmDof) {
    throw InputError("impedance gains: one stiffness and one damping per arm joint");
  }
  ImpedanceGains g;
  std::copy(k.begin(), k.end(), g.stiffness.begin());
  std::copy(d.begin(), d.end(), g.damping.begin());
  return g;
}

}  // namespace

ImpedanceGains localisation_gains(const RobotDescription& robot) {
  return gains_of(robot.stiffness, robot.damping);
}

ImpedanceGains grasp_gains(const RobotDescription& robot) {
  return gains_of(robot.grasp_stiffness, robot.grasp_damping);
}

ImpedanceGains localisation_gains() {
  return localisation_gains(RobotDescription{});
}

ImpedanceGains grasp_gains() {
  return grasp_gains(RobotDescription{});
}

void apply_joint_impedance(const mjModel& m, mjData& d, const PandaIndex& ix,
                           const ImpedanceGains& g, const double* q_d, const double* dq_d) {
  for (int j = 0; j < ix.joints; ++j) {
    const double q = d.qpos[ix.arm_qpos[j]];
    const double dq = d.qvel[ix.arm_dof[j]];
    double tau =
        g.stiffness[j] * (q_d[j] - q) + g.damping[j] * (dq_d[j] - dq) + d.qfrc_bias[ix.arm_dof[j]];
    const double lim = ix.tau_max[j];
    if (lim > 0) tau = std::clamp(tau, -lim, lim);
    d.ctrl[ix.arm_actuator[j]] = tau;
  }
  (void)m;
}

}  // namespace tbe
