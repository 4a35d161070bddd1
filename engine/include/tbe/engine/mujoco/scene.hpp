// Loading and validating MJCF scenes, and the index lookups the engine needs.
//
// A loaded model is immutable and shared (`ModelPtr`); every worker makes its own mjData from it.
// All loaders throw tbe::SceneError with a one-line message naming the file and the reason.
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/joint_state.hpp"
#include "tbe/engine/mujoco/robot_description.hpp"
#include "tbe/engine/mujoco/scene_object.hpp"

namespace tbe {

using ModelPtr = std::shared_ptr<const mjModel>;

// Takes ownership of a model MuJoCo allocated (mj_loadXML, mj_copyModel): mj_deleteModel frees it
// with the last ModelPtr.
ModelPtr adopt_model(mjModel* m);

// Compiles an MJCF file. Rejects a file that is missing, unreadable, a directory, not MJCF, that
// MuJoCo's compiler reports an error or a warning for, or whose model holds a NaN or inf.
ModelPtr load_model(const std::filesystem::path& path);
// Same, from an MJCF string (for tests and tiny worlds); `name` is used in messages.
ModelPtr load_model_from_string(const std::string& xml, const std::string& name = "<string>");

// Throws SceneError if any real-valued array of the model holds a NaN or inf.
void validate_finite(const mjModel& m, const std::string& name);

// Indices into a model of the robot and one object: the robot by the names of its description
// (robot_description.hpp; default the Panda, docs/design.md, "Scene conventions" and "The
// robot"), the object as in "The object".
struct PandaIndex {
  // The arm's joint count (6 or 7, the description's); the arrays below hold it in their first
  // `joints` slots, the rest are padding (ids -1, ranges [0, 0], no torque).
  int joints = kMaxArmDof;
  std::array<int, kMaxArmDof> arm_joint{};     // joint ids of the arm joints, base to tip
  std::array<int, kMaxArmDof> arm_qpos{};      // their qpos addresses
  std::array<int, kMaxArmDof> arm_dof{};       // their dof addresses
  std::array<int, kMaxArmDof> arm_actuator{};  // the torque motors driving them
  std::array<double, kMaxArmDof> q_min{};      // joint lower limits (rad)
  std::array<double, kMaxArmDof> q_max{};      // joint upper limits (rad)
  std::array<double, kMaxArmDof> tau_max{};    // actuator torque limits (Nm)
  std::array<int, 2> finger_joint{};           // the two finger slides
  std::array<int, 2> finger_qpos{};
  std::array<int, 2> finger_dof{};
  std::vector<int> finger_actuator;  // the position servos driving them
  // The robot's bodies: the base (the parent of the first arm joint's body) first, then every
  // body below it, in body order (the Panda: link0..link7, hand, fingers).
  std::vector<int> robot_bodies;
  std::vector<int> robot_geoms;      // every collision geom on the robot
  std::vector<int> hand_side_geoms;  // collision geoms of the contact bodies, ascending
  int flange_site = -1;              // a site named "flange", -1 if none (the Panda's)
  int tcp_site = -1;
  int hand_body = -1;      // the body of the tcp site
  SceneObject object;      // the object tbe localises and its support (scene_object.hpp)
  int home_key = -1;       // the home keyframe, -1 if none
  RobotDescription robot;  // the description the robot was read by (its limits and gains)
};

// Builds the index; throws InputError for a description validate() refuses, SceneError naming
// the first name of `robot` that is missing or of the wrong kind (a joint that is not a hinge or a
// slide, an actuator that is not a torque motor or a position servo on its joint, a site or a
// contact body off the robot), or what read_scene_object finds wrong with the object.
PandaIndex index_panda_scene(const mjModel& m, const std::string& name,
                             const ObjectSelection& object = {},
                             const RobotDescription& robot = {});

// A validated scene of the robot and one object.
struct PandaScene {
  ModelPtr model;
  PandaIndex index;
  std::filesystem::path path;

  static PandaScene load(const std::filesystem::path& path, const ObjectSelection& object = {},
                         const RobotDescription& robot = {});
};

// A copy of `scene` whose model steps at `timestep` seconds (same names and indices), e.g. the
// coarser model the planner and the filter predict with. Throws InputError unless
// 0 < timestep <= 0.02.
PandaScene with_timestep(const PandaScene& scene, double timestep);

// Indices into the planar ablation world (scenes/planar_box.xml).
struct PlanarIndex {
  std::array<int, 2> probe_qpos{};  // probe slide x, y
  std::array<int, 2> probe_dof{};
  std::array<int, 2> probe_actuator{};
  std::array<int, 3> box_qpos{};  // box_x, box_y, box_yaw
  std::array<int, 3> box_dof{};
  int probe_geom = -1;
  int box_geom = -1;
  std::array<double, 3> box_half_size{};
};

PlanarIndex index_planar_scene(const mjModel& m, const std::string& name);

struct PlanarScene {
  ModelPtr model;
  PlanarIndex index;
  std::filesystem::path path;

  static PlanarScene load(const std::filesystem::path& path);
};

// A hex string identifying a model's structure and geometry (counts, names, body and geom poses,
// geom types, sizes and colours): two loads of the same scene give the same fingerprint, a
// different scene (another box, another robot) a different one.
std::string scene_fingerprint(const mjModel& m);

// The directory holding the shipped scenes: $TBE_SCENE_DIR if set, else the source tree's
// scenes/ recorded at build time if it still exists, else the installed copy
// (<prefix>/share/tbe/scenes, `cmake --install`).
std::filesystem::path default_scene_dir();

}  // namespace tbe
