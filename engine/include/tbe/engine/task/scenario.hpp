// The default task on a Panda-and-box scene: where the box nominally is, where the robot starts,
// and the paper's bimodal prior around the box (Appendix E "Initial belief").
#pragma once

#include <array>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"

namespace tbe {

// The box pose of the scene's `home` keyframe (else of qpos0).
Pose nominal_box_pose(const PandaScene& scene);

// The robot at rest in the `home` keyframe (else qpos0), fingers as there.
JointState home_state(const PandaScene& scene);

// The two prior modes: the nominal pose shifted by +offset and -offset (m, world x y), so the
// modes are 2 |offset| apart. Default offset (0, 0.1): one mode each side of the nominal box.
struct PriorModes {
  std::array<double, 2> offset{0.0, 0.1};
};

// The paper's prior around `centre`: PriorConfig with modes centre +- offset.
PriorConfig bimodal_prior(const Pose& centre, const PriorModes& modes = {}, double sigma_pos = 0.05,
                          double sigma_yaw = 0.4);

}  // namespace tbe
