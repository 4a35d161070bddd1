// Belief-dependent candidate trajectories (paper IV-C, Fig. 3), in one of two families.
//
// Each attempt a = 0, 1, 2, ... draws, from streams keyed by a alone (so the result does not
// depend on thread scheduling or on earlier attempts' outcomes):
//   1. a particle i by multinomial importance sampling on the normalised weights (inverse CDF of
//      one uniform from rng.split(candidate_particle).split(a));
//   2. a target point uniform in the volume of the object at particle i's pose
//      (rng.split(candidate_point).split(a); sample_point_in_object);
// then, by `family`:
//   poke (the default):
//     the target is raised to min_target_z if it lies lower;
//     3. the approach configuration: IK for the tcp `approach_height` above the target, fingers
//        down, free yaw, seeded at q0 (restarts: rng.split(ik_restart).split(a).split(0));
//        then the goal configuration: IK for the tcp at the target with the approach's yaw,
//        seeded at and pulled toward the approach configuration
//        (rng.split(ik_restart).split(a).split(1)), so the last segment is a short, nearly
//        vertical descent onto the object;
//     4. the trajectory: the rest-to-rest VP-STO spline q0 -> q_approach (s = 1/2) -> q_goal
//        (s = 1), timed by `timing` (see spline.hpp), sampled at timing.dt.
//   paper (the paper's words: "uniformly sample a point within the object volume and compute
//   the inverse kinematics solution such that the robot's end-effector reaches the sampled
//   point", then Appendix D's spline ending there):
//     the target is used as drawn, however low;
//     3. the goal configuration: IK for the tcp at the target, fingers down, free yaw, seeded at
//        q0 and pulled toward the same rest posture as poke's approach
//        (rng.split(ik_restart).split(a).split(0));
//     4. the trajectory: the rest-to-rest spline q0 -> q_goal (N_via = 1, s = 1), no imposed
//        approach: the hand comes at the target along whatever path the spline takes, and the
//        table is kept clear by the rejection below alone. q_approach equals q_goal.
// An attempt is rejected, in this order, when an IK fails (ik_failed), when a sample leaves the
// joint range or exceeds the (unscaled) velocity limit (limit_violation), or when the arm touches
// the table along the trajectory (table_collision: a kinematic sweep every `sweep_period` and at
// the last sample, with the object moved out of the world; a contact with dist < 0 between a robot
// geom and the `table` geom, or a robot geom that is not welded to the world reaching below the
// table top, for the paper family within paper_table_margin of it). Attempts stop when `count`
// candidates are accepted or after max_attempts_factor * count attempts; a shortfall is reported,
// never looped on.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string_view>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/kinematics/inverse_kinematics.hpp"
#include "tbe/engine/kinematics/spline.hpp"
#include "tbe/engine/mujoco/impedance.hpp"
#include "tbe/engine/mujoco/scene.hpp"

namespace tbe {

// How a candidate reaches its target (see the top of this file).
enum class CandidateFamily { poke, paper };
std::string_view to_string(CandidateFamily f) noexcept;

struct CandidateConfig {
  CandidateFamily family = CandidateFamily::poke;
  std::size_t count = 20;                // N_cand
  std::size_t max_attempts_factor = 10;  // at most factor * count attempts
  double approach_height = 0.12;         // m, poke: tcp above the target at the approach via-point
  TrajectoryTiming timing{};             // limits, safety scale (default 0.5) and dt (1 ms)
  IkConfig ik{};                         // tolerances and restarts for both IK solves
  double sweep_period = 0.01;            // s between kinematic collision checks
  double finger_width = 0.08;            // m, hand opening during the motion (both fingers)
  // m, world z, poke only: a target point sampled lower than this is raised to it, so that the hand
  // comes at the box from above and the fingertips never press on the table (a table contact
  // would read as a box contact). Default: the top 1.5 cm of the 6 cm box of
  // scenes/panda_box.xml, whose table top is at z = 0.
  double min_target_z = 0.045;
  // The posture the approach IK's (paper: the goal IK's) null-space term pulls toward:
  // ik.rest_posture if set, else this, else the scene's `home` keyframe (if it has one), else q0.
  // Poke's goal IK always pulls toward the approach configuration.
  std::optional<ArmConfig> rest_posture;
  // m, paper only (key paper_table_margin): the table sweep also rejects a robot geom this near
  // the table top. The executed arm does not follow its reference exactly: without a margin, the
  // paper family's motions to low targets touched the table in the truth world
  // (docs/results.md, "False early stops"); poke's raised targets keep its hand higher.
  double paper_table_margin = 0.02;
};

struct Candidate {
  std::size_t particle = 0;  // index of the sampled particle in the belief
  std::size_t attempt = 0;   // the attempt index a that produced it
  std::array<double, 3>
      target{};            // m, world: the sampled point inside the object at that particle's pose
  ArmConfig q_approach{};  // rad, poke: tcp approach_height above target; paper: q_goal
  ArmConfig q_goal{};      // rad, tcp at target (fingers down)
  double yaw = 0;          // rad, tcp yaw at both via-points (inverse_kinematics.hpp)
  double goal_position_error = 0;  // m, IK residual at q_goal
  std::vector<double> via_points;  // (N_via x 7) rad: poke q_approach, q_goal; paper q_goal
  JointTrajectory trajectory;      // (steps x 7), ends exactly at q_goal with zero velocity
};

struct CandidateCounts {
  std::size_t attempted = 0;
  std::size_t ik_failed = 0;
  std::size_t limit_violation = 0;
  std::size_t table_collision = 0;
  std::size_t accepted =
      0;  // attempted == ik_failed + limit_violation + table_collision + accepted
};

struct CandidateSet {
  std::vector<Candidate> candidates;  // in attempt order
  CandidateCounts counts;
  std::size_t requested = 0;
  [[nodiscard]] bool shortfall() const { return candidates.size() < requested; }
};

// Scratch of sample_candidates, reused across calls so that a steady planning iteration does not
// allocate. Its contents are internal.
struct CandidateWorkspace {
  std::vector<double> cdf;            // (N_p)
  Candidate attempt;                  // the attempt being built; swapped with an accepted slot
  Eigen::VectorXd q0, zero_velocity;  // (7) start; rest-to-rest end velocities
  Eigen::MatrixXd via;                // (N_via x 7)
  std::optional<ViaPointSpline> spline;
  std::size_t longest = 0;  // steps every trajectory slot reserves (high-water mark + half)
};

// Samples candidates for `belief` (the object of ix.object) from the arm at rest at
// q0. `scratch` is any mjData of m; its state is overwritten (qpos, kinematics, contacts) and
// must be reset before it is used for dynamics. Throws InputError for an empty belief, a
// non-finite q0 or an invalid config; MujocoError if MuJoCo fails.
CandidateSet sample_candidates(const mjModel& m, const PandaIndex& ix, mjData& scratch,
                               const Belief& belief, const ArmConfig& q0,
                               const CandidateConfig& cfg, const Rng& rng);
// The same into `out`, whose candidates' storage is reused: with a warm workspace and an `out`
// from an earlier call it allocates nothing unless a trajectory is longer than any before or the
// set grows. The result equals the returning overload's.
void sample_candidates(const mjModel& m, const PandaIndex& ix, mjData& scratch,
                       const Belief& belief, const ArmConfig& q0, const CandidateConfig& cfg,
                       const Rng& rng, CandidateWorkspace& ws, CandidateSet& out);
// Same, with a scratch mjData of its own.
CandidateSet sample_candidates(const PandaScene& scene, const Belief& belief, const ArmConfig& q0,
                               const CandidateConfig& cfg, const Rng& rng);

// A point uniform in the box with half sizes `half` (m) at `pose`, from three uniforms of rng.
std::array<double, 3> sample_point_in_box(const Pose& pose, const std::array<double, 3>& half,
                                          Rng& rng);
// A point uniform in the object's volume (the union of its geoms, a mesh's hull) with its body
// at `pose`: for a box object (SceneObject::is_box) sample_point_in_box of its half sizes, the
// same draws; otherwise uniform points of its body-frame bounding box until one lies in the
// object (object_contains), three uniforms each. InputError if a million draws find none.
std::array<double, 3> sample_point_in_object(const Pose& pose, const SceneObject& object, Rng& rng);

// Whether every sample of `traj` is inside the joint range [q_min, q_max] and within the
// unscaled velocity limit of `timing`.
bool within_joint_limits(const PandaIndex& ix, const JointTrajectory& traj,
                         const TrajectoryTiming& timing);

// The first sample index, checking every `stride` samples and the last one, at which a robot
// geom touches the support geom (the table) (dist < 0) or a robot geom not welded to the world is
// below the table top (with `margin` > 0: within `margin` m above it, by the same bound), with the
// object moved out of the world and the fingers at traj.finger_width / 2 each; nullopt if none. The
// below-the-top bound is evaluated from the geoms' shapes at every checked sample; MuJoCo's
// mj_collision runs only where a robot geom is within 1 cm of the top (or always, for a table that
// is not an axis-aligned box or plane), since a geom wholly above an axis-aligned table's top
// cannot touch it. Overwrites `scratch`'s state.
std::optional<std::size_t> first_table_contact(const mjModel& m, const PandaIndex& ix,
                                               mjData& scratch, const JointTrajectory& traj,
                                               std::size_t stride, double margin = 0.0);

// The arm qpos of the scene's `home` keyframe, if it has one.
std::optional<ArmConfig> home_posture(const mjModel& m, const PandaIndex& ix);

}  // namespace tbe
