// The default task on a scene of the Panda and one object ("the box" below and in the names: the
// scene's object, PandaIndex::object): where the object nominally is, where the robot starts,
// and the paper's bimodal prior around it (Appendix E "Initial belief").
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"

namespace tbe {

// The object's body pose in the scene's `home` keyframe (else qpos0): PandaIndex::object.nominal.
Pose nominal_box_pose(const PandaScene& scene);

// The robot at rest in the `home` keyframe (else qpos0, the arm's joints clamped to their
// ranges), fingers as there.
JointState home_state(const PandaScene& scene);

// The two prior modes: the nominal pose shifted by +offset and -offset (m, world x y), so the
// modes are 2 |offset| apart. Default offset (0, 0.1): one mode each side of the nominal box.
struct PriorModes {
  std::array<double, 2> offset{0.0, 0.1};
};

// The paper's prior around `centre`: PriorConfig with modes centre +- offset. InputError for a
// centre that validate(Pose) refuses or a non-finite offset.
PriorConfig bimodal_prior(const Pose& centre, const PriorModes& modes = {}, double sigma_pos = 0.05,
                          double sigma_yaw = 0.4);

// One mode of a scenario's prior, fixed in the world: centre x, y (m), yaw (rad), mixture weight.
struct ScenarioMode {
  double x = 0, y = 0, yaw = 0;
  double weight = 1;
};

// How a simulated episode's true box is drawn.
enum class TruthDraw {
  nominal_uniform,  // the scene's nominal pose +- 3 cm in x and y, +- 0.3 rad, uniformly
  mixture,          // from the prior itself (a calibrated prior)
  mode_centre,      // at the centre of a mode drawn by weight
};
std::string_view to_string(TruthDraw t);

// Where a scenario's prior is.
enum class PriorPlacement {
  fixed,         // in the world: the scenario's modes, or without modes the scene's nominal box
                 // pose -+ EpisodeConfig::prior offset, equal weights (the paper's protocol)
  around_truth,  // one mode on the true box, the other 2 |prior offset| away on a random side
};
std::string_view to_string(PriorPlacement p);

// An experiment's scenario: where the prior's modes are and how the truth is drawn (the YAML
// config's `scenario:` section; its sigma_pos, sigma_yaw, max_iterations and grasp_threshold are
// EpisodeConfig's own fields). The default is the paper's Table I protocol (Appendix E): two equal
// modes fixed 2 |prior offset| apart about the scene's nominal box, the truth drawn from that same
// mixture; tools/scenarios/paper.yaml spells it out for the default scene.
struct ScenarioConfig {
  std::string name = "paper";       // letters, digits, '_' and '-'
  std::vector<ScenarioMode> modes;  // empty: the nominal box -+ the prior offset
  TruthDraw truth = TruthDraw::mixture;
  PriorPlacement prior = PriorPlacement::fixed;
};

// Throws InputError naming the field: a bad name, non-finite or negative numbers, weights all
// zero, or a prior around the truth with modes or with a truth drawn from the prior.
void validate(const ScenarioConfig& s);

// Where the robot of a scene can touch and grasp the object: on the table, within the arm's reach
// (kArmReach, scene_object.hpp) of its base and clear of the base itself: inside kMinBaseDistance
// the default box would stand in link0 (a 0.075 m capsule about the base axis, the box's half
// diagonal 0.056 m) or under the arm's shoulder, where no top-down touch reaches it.
inline constexpr double kMinBaseDistance = 0.20;  // m, in the table plane from the base (link0)
// Throws InputError naming `what` unless an object centred at (x, y) (m, world) lies on the
// scene's table (the object's support plane: within its drawn extents; a plane of size 0 bounds
// nothing) and between kMinBaseDistance and kArmReach from link0's origin in the table plane, all
// at the scene's reference configuration (the home keyframe, else qpos0).
void validate_box_position(const PandaScene& scene, double x, double y, std::string_view what);

// The fixed prior of `s` in `scene` with the given standard deviations: its modes at their
// centres (z and roll/pitch from the scene's nominal box pose), or without modes the nominal pose
// -offset and +offset, weights 0.5 each. InputError for a prior placed around the truth, and for a
// mode centre that validate_box_position refuses (named "scenario.modes[k]", or "prior_offset"
// for the modes about the nominal box): the check at the start of an episode, before any motion.
PriorConfig scenario_prior(const PandaScene& scene, const ScenarioConfig& s,
                           const PriorModes& offset, double sigma_pos, double sigma_yaw);

}  // namespace tbe
