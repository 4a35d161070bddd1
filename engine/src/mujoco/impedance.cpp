#include "tbe/engine/mujoco/impedance.hpp"

#include <algorithm>
#include <cmath>

namespace tbe {

ImpedanceGains localisation_gains() {
  return {{600, 600, 600, 600, 250, 150, 50}, {50, 50, 50, 50, 30, 25, 15}};
}

ImpedanceGains grasp_gains() {
  return {{300, 300, 300, 300, 125, 75, 25}, {35, 35, 35, 35, 21, 18, 11}};
}

void apply_joint_impedance(const mjModel& m, mjData& d, const PandaIndex& ix,
                           const ImpedanceGains& g, const double* q_d, const double* dq_d) {
  for (int j = 0; j < kArmDof; ++j) {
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
