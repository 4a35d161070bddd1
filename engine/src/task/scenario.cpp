#include "tbe/engine/task/scenario.hpp"

namespace tbe {
namespace {

const double* reference_qpos(const PandaScene& s) {
  const mjModel& m = *s.model;
  return s.index.home_key >= 0 ? m.key_qpos + static_cast<long>(s.index.home_key) * m.nq : m.qpos0;
}

}  // namespace

Pose nominal_box_pose(const PandaScene& s) {
  const double* q = reference_qpos(s) + s.index.box_qpos;
  return {{q[0], q[1], q[2]}, {q[3], q[4], q[5], q[6]}};
}

JointState home_state(const PandaScene& s) {
  const double* q = reference_qpos(s);
  JointState r;
  for (int j = 0; j < kArmDof; ++j) r.q[j] = q[s.index.arm_qpos[j]];
  for (int f = 0; f < 2; ++f) r.finger_q[f] = q[s.index.finger_qpos[f]];
  return r;
}

PriorConfig bimodal_prior(const Pose& centre, const PriorModes& modes, double sigma_pos,
                          double sigma_yaw) {
  PriorConfig cfg;
  cfg.modes = {centre, centre};
  for (int k = 0; k < 2; ++k) {
    cfg.modes[0].pos[k] += modes.offset[k];
    cfg.modes[1].pos[k] -= modes.offset[k];
  }
  cfg.sigma_pos = sigma_pos;
  cfg.sigma_yaw = sigma_yaw;
  return cfg;
}

}  // namespace tbe
