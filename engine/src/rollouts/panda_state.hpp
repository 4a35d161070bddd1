// Reading and writing the Panda-and-object state of an mjData, for the Panda rollouts. Private.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/joint_state.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace tbe::detail {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline void set_robot_state(const PandaIndex& ix, mjData& d, const JointState& s) {
  for (int j = 0; j < ix.joints; ++j) {
    d.qpos[ix.arm_qpos[j]] = s.q[j];
    d.qvel[ix.arm_dof[j]] = s.dq[j];
  }
  for (int f = 0; f < 2; ++f) {
    d.qpos[ix.finger_qpos[f]] = s.finger_q[f];
    d.qvel[ix.finger_dof[f]] = s.finger_dq[f];
  }
}

inline JointState get_robot_state(const PandaIndex& ix, const mjData& d) {
  JointState s;
  for (int j = 0; j < ix.joints; ++j) {
    s.q[j] = d.qpos[ix.arm_qpos[j]];
    s.dq[j] = d.qvel[ix.arm_dof[j]];
  }
  for (int f = 0; f < 2; ++f) {
    s.finger_q[f] = d.qpos[ix.finger_qpos[f]];
    s.finger_dq[f] = d.qvel[ix.finger_dof[f]];
  }
  return s;
}

// The object's body at rest at `pose`.
inline void set_box(const PandaIndex& ix, mjData& d, const Pose& p) {
  double* q = d.qpos + ix.object.qpos;
  q[0] = p.pos[0];
  q[1] = p.pos[1];
  q[2] = p.pos[2];
  q[3] = p.quat[0];
  q[4] = p.quat[1];
  q[5] = p.quat[2];
  q[6] = p.quat[3];
  std::fill(d.qvel + ix.object.dof, d.qvel + ix.object.dof + 6, 0.0);
}

// Arm-only rollouts park the object far above the table (out of every geom's reach; below a plane
// table it would collide with it), at rest, before every step.
inline const Pose kParkedBox{{0.0, 0.0, 50.0}, {1.0, 0.0, 0.0, 0.0}};

inline kernels::Primitive nan_primitive() {
  kernels::Primitive p;
  p.pos[0] = p.pos[1] = p.pos[2] = kNaN;
  return p;
}

// Sum of the normal forces of the contacts between an object geom (is_object) and a robot geom
// (N); d after mj_step2.
inline double robot_contact_force(const mjModel& m, mjData& d,
                                  const std::vector<std::uint8_t>& is_robot,
                                  const std::vector<std::uint8_t>& is_object) {
  double total = 0;
  for (int c = 0; c < d.ncon; ++c) {
    const mjContact& con = d.contact[c];
    const int g1 = con.geom1, g2 = con.geom2;
    if (!((is_object[g1] && is_robot[g2]) || (is_object[g2] && is_robot[g1]))) continue;
    mjtNum f[6];
    mj_contactForce(&m, &d, c, f);
    total += std::abs(f[0]);
  }
  return total;
}

// Any contact with dist <= 0 between an object geom (is_object) and a robot geom.
inline bool touches_robot(const mjData& d, const std::vector<std::uint8_t>& is_robot,
                          const std::vector<std::uint8_t>& is_object) {
  for (int c = 0; c < d.ncon; ++c) {
    const mjContact& con = d.contact[c];
    if (con.dist > 0) continue;
    const int g1 = con.geom1, g2 = con.geom2;
    if ((is_object[g1] && is_robot[g2]) || (is_object[g2] && is_robot[g1])) return true;
  }
  return false;
}

// Any contact with dist <= 0 that involves a robot geom.
inline bool touches_robot(const mjData& d, const std::vector<std::uint8_t>& is_robot) {
  for (int c = 0; c < d.ncon; ++c) {
    const mjContact& con = d.contact[c];
    if (con.dist > 0) continue;
    if (is_robot[con.geom1] || is_robot[con.geom2]) return true;
  }
  return false;
}

}  // namespace tbe::detail
