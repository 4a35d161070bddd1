// Executed motions and the paper's prior on scenes/panda_box.xml, shared by the rollout and
// filter benchmarks (paths from tests/support/panda_paths).
#pragma once

#include <cstdint>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"

namespace tbe::bench {

// A path that comes down from above the robot's front to behind the box in 1.25 s and then
// pushes (rising) through the default box, the true box at (0.5, 0), closed fingers:
//  - motion(0), push: the first 2 s, second segment 1.25 s: the hand meets the true box about
//    1.45 s in and pushes it for the last 0.55 s (a worst case: most of one mode is pushed);
//  - motion(1), touch: second segment 1.6 s, cut 50 ms after the first true contact (about 2 s
//    in), as a robot that stops on the contact signal would.
struct Motion {
  JointState start;
  JointTrajectory tr;
};
const Motion& motion(int which);

// The true box of those motions.
inline const Pose kTruth{{0.5, 0.0, 0.03}, {1, 0, 0, 0}};

// The contact signal of the true box at every 10 ms sample after the start: (K).
std::vector<std::uint8_t> truth_contacts(const Motion& mo);

// The paper's prior: two modes 0.15 m apart, sigma_pos 0.05 m, sigma_yaw 0.4 rad (fixed seed).
Belief paper_prior(std::size_t n);

// One full-physics rollout spec per particle of b along the motion.
std::vector<PandaRolloutSpec> particle_specs(const Motion& mo, const Belief& b);

}  // namespace tbe::bench
