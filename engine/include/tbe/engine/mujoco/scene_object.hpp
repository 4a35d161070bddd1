// The object a scene holds (issue 34): the body tbe localises, read from the scene as data.
//
// The object is the scene's one body on a free joint (ObjectSelection::body names it when there
// are several). Its collision geoms (box, sphere, capsule, cylinder, ellipsoid, mesh: MuJoCo and
// tbe collide a mesh through its convex hull) form a kernels::ObjectShape in the body frame. Its
// nominal pose is the body's pose in the robot's home keyframe, else qpos0. Its support is the
// plane geom it rests on at the nominal pose (ObjectSelection::support names it otherwise).
// docs/design.md, "The object", has the conventions.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/belief.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace tbe {

// Which body is the object and which geom it rests on; empty: found as above. The YAML config's
// `object: {body: NAME, support: GEOM}` section.
struct ObjectSelection {
  std::string body;     // a body on a free joint; empty: the scene's only one
  std::string support;  // a plane geom; empty: the plane the object rests on
};

// The Panda's reach in the support plane from its base (link0): Franka's figure, 855 mm.
inline constexpr double kArmReach = 0.855;  // m
// How far the object's lowest point may be from its support plane at the nominal pose (a
// resting object sinks into its soft contact: the default box 0.108 mm).
inline constexpr double kRestingTolerance = 1e-3;  // m

struct SceneObject {
  int body = -1;
  int joint = -1;          // its free joint
  int qpos = -1;           // qpos address of the free joint (x y z qw qx qy qz): the body pose
  int dof = -1;            // dof address of the free joint (6 dofs)
  std::vector<int> geoms;  // the body's collision geoms, ascending
  std::vector<std::uint8_t> is_geom;  // (ngeom) 1 for the geoms above
  // The geoms in the body frame, in the order of `geoms` (a mesh: its vertices, mesh_vert).
  std::shared_ptr<const kernels::ObjectShape> shape;
  // object_bound(*shape): the body-frame box that bounds every geom, its centre and half sizes.
  std::array<double, 3> bound_centre{};
  std::array<double, 3> bound_half{};
  Pose nominal;           // body pose in the `home` keyframe, else qpos0 (quaternion normalised)
  int support_geom = -1;  // the plane geom it rests on at the nominal pose
  std::string body_name;  // as in the scene ("" if unnamed)
  std::string support_name;
  std::vector<std::string> geom_names;  // of `geoms` ("" for an unnamed geom)

  // One box geom at the body origin, identity orientation (the default scene's box): the paths
  // that were written for the box (its distance kernel, its candidate sampler) apply unchanged.
  [[nodiscard]] bool is_box() const { return shape && shape->single_centred_box(); }
  // The selection that finds this object again in the same scene.
  [[nodiscard]] ObjectSelection selection() const { return {body_name, support_name}; }
};

// Reads the object of a compiled scene. `base_body` is the robot's base (link0): the object's
// nominal position must lie within kArmReach of it in the support plane. `home_key` is the
// keyframe of the nominal pose (-1: qpos0). Throws SceneError
// ("SCENE: ...", one line) for: no body on a free joint; several without a selection; a selected
// body that is missing or not on a free joint; an object with no collision geom, or with a plane
// or height-field geom; a mesh of fewer than 4 points; a support that is missing, not a plane or
// not horizontal; no plane under the object, or an object whose lowest point is more than
// kRestingTolerance from its support at the nominal pose; a body x axis that is vertical at the
// nominal pose (its yaw would be undefined); an object beyond the arm's reach.
SceneObject read_scene_object(const mjModel& m, const std::string& scene,
                              const ObjectSelection& selection, int base_body, int home_key);

// The body-frame box that bounds every geom of `shape` (a mesh: its vertices): its centre and
// half sizes, m. A single centred box: centre 0 and the box's half sizes, exactly.
struct ObjectBound {
  std::array<double, 3> centre{};
  std::array<double, 3> half{};
};
ObjectBound object_bound(const kernels::ObjectShape& shape);

// Whether body-frame point p lies in the object (the union of its geoms; a mesh: its hull).
bool object_contains(const SceneObject& object, const std::array<double, 3>& p);

}  // namespace tbe
