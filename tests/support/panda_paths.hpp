// Fixtures on scenes/panda_box.xml shared by the rollout and filter tests and the benchmarks
// (no test framework: failures throw).
#pragma once

#include <array>
#include <vector>

#include "tbe/engine/mujoco/impedance.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/robot/robot_interface.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"

namespace tbe::test {

// Quintic point-to-point joint trajectory from a to b (rest to rest) at 1 ms, (steps x 7).
JointTrajectory quintic(const JointVector& a, const JointVector& b, double duration,
                        double finger_width = 0.08);

// The default scene, loaded once.
const PandaScene& panda_scene();

// A fingers-down Cartesian path through `points` (tcp positions, m), one IK solution per 5 mm
// seeded by the previous one, joint-linear between them, timed with a smoothstep profile over
// seconds[s] for segment s (points.size() - 1 entries). Returns the trajectory and writes the
// start configuration. Throws std::runtime_error if an IK solve fails or the sizes disagree.
JointTrajectory cartesian_path(const std::vector<std::array<double, 3>>& points,
                               const std::vector<double>& seconds, double finger_width,
                               JointState& start);
// The same with every segment taking `seconds`.
JointTrajectory cartesian_path(const std::vector<std::array<double, 3>>& points, double seconds,
                               double finger_width, JointState& start);

// Closed fingers pushed from tcp (0.38, 0, 0.03) to (0.53, 0, 0.05) in 1 s, through the default
// box (x from 0.45 to 0.55). The path rises: with friction 1 on both the finger and the table, a
// level push self-locks (the sagging finger drags the box into the table).
const JointTrajectory& push_trajectory(JointState& start);

}  // namespace tbe::test
