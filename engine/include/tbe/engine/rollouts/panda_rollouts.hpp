// Rollouts of the Panda-and-box world on a RolloutPool. "The box" in this file's names and notes
// is the scene's object (PandaIndex::object, any shape): its body pose, its geoms' contacts, its
// distance (kernels::object_distance) to the hand.
//
// `PandaRollouts` steps the Panda-and-box world under joint impedance control along a
// JointTrajectory and samples box pose, contact, box-to-hand distance and robot state into
// preallocated structure-of-arrays buffers (layouts below). It also runs "arm-only" rollouts
// (the box moved out of reach) that record the hand-side collision primitives, so that a caller
// can evaluate the distance kernel for every particle along the arm's motion, and rollouts that
// resume at an arbitrary trajectory step from a given robot state (the lazy prediction,
// lazy_prediction.hpp). A failed rollout's later samples are NaN.
//
// Lifetimes and threads: a PandaRollouts keeps a pointer to its pool, which must outlive it;
// run() and run_arm_only() use the pool (one batch at a time) and the object's per-slot
// scratch, so one PandaRollouts serves one caller at a time.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/joint_state.hpp"
#include "tbe/engine/core/joint_trajectory.hpp"
#include "tbe/engine/mujoco/impedance.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace tbe {

// Poses are stored as (x y z qw qx qy qz): position in m, unit quaternion, world frame.
inline constexpr std::size_t kPoseSize = 7;

// Status of one rollout.
struct RolloutStatus {
  RolloutFailure failure = RolloutFailure::none;
  std::uint32_t failed_step = 0;    // trajectory step whose physics step failed (if any)
  std::uint32_t end_step = 0;       // trajectory step at which the rollout ended (its end_at or
                                    // the batch's steps, a force stop, or the early stop of an
                                    // untouched rollout)
  bool touched = false;             // full physics: a robot-box contact (dist <= 0) occurred
  std::uint32_t touch_step = 0;     // touched: the trajectory step whose state first held it
  std::uint32_t settled_steps = 0;  // physics steps of the settle after the end (settle_steps)
  [[nodiscard]] bool valid() const { return failure == RolloutFailure::none; }
};

inline constexpr std::size_t kNoStop = static_cast<std::size_t>(-1);

// One full-physics rollout: the robot starts in `start` at trajectory step `start_step` (which
// may be > 0: a resumed rollout) with the box at `box`, and follows `trajectory` from there.
struct PandaRolloutSpec {
  const JointTrajectory* trajectory = nullptr;  // not owned; many specs may share one
  std::size_t start_step = 0;                   // first trajectory step executed
  JointState start;                             // robot state at start_step
  Pose box;                                     // box body pose at start_step (at rest)
  // If no robot geom has touched the box (contact with dist <= 0, checked every step) when the
  // rollout reaches this trajectory step, it stops there: the lazy mode's "the arm has passed
  // the box without touching it, the rest is the arm-only motion". Samples after the stop are
  // left as they were; final_* hold the state at the stop. kNoStop = run to the end.
  std::size_t stop_if_untouched_at = kNoStop;
  // The rollout ends at this trajectory step (at most the batch's steps): a batch of motions of
  // different lengths need not run each one to the longest. Samples after it are left as they
  // were; final_* hold the state there. kNoStop = the batch's steps.
  std::size_t end_at = kNoStop;
};

// One arm-only rollout (no box within reach).
struct ArmOnlySpec {
  const JointTrajectory* trajectory = nullptr;
  std::size_t start_step = 0;
  JointState start;
  std::size_t end_at = kNoStop;  // as PandaRolloutSpec::end_at
};

// A stop shared by the rollouts of one batch (a planning budget): each physics step first takes
// one step of `steps_left` and checks `deadline`; a rollout that finds the allowance spent or the
// deadline passed ends there, failed with RolloutFailure::cut. Steps taken never exceed the
// allowance, so a batch cut by steps ran exactly the allowance, whatever the threads did; a
// batch that needed no more than the allowance is not cut at all. Reusable: set() before a batch.
struct RolloutCut {
  using clock = std::chrono::steady_clock;
  std::atomic<std::int64_t> steps_left{0};
  clock::time_point deadline = clock::time_point::max();
  void set(std::int64_t steps, clock::time_point until) {
    steps_left.store(steps, std::memory_order_relaxed);
    deadline = until;
  }
  // Takes one step; false if none is left or the deadline has passed.
  bool take_step() noexcept {
    if (steps_left.fetch_sub(1, std::memory_order_relaxed) <= 0) {
      steps_left.fetch_add(1, std::memory_order_relaxed);  // not taken
      return false;
    }
    if (deadline != clock::time_point::max() && clock::now() >= deadline) {
      steps_left.store(0, std::memory_order_relaxed);  // every other rollout stops at its next
      return false;
    }
    return true;
  }
};

struct PandaRolloutOptions {
  // Physics steps between samples; sample s is the state at trajectory step s * sample_every,
  // i.e. after s * sample_every * dt seconds (s = 0 is the trajectory's start).
  std::size_t sample_every = 10;
  // Total trajectory steps of the batch (the state after the last one is `final_*`); 0 = the
  // longest trajectory in the batch. Beyond its own end a rollout holds its trajectory's last
  // set-point with zero velocity set-point.
  std::size_t steps = 0;
  bool record_robot_q = false;  // fill PandaRolloutBuffers::robot_q
  // Arm-only: also record the robot state at every physics step (ArmOnlyBuffers::step_state),
  // so that a planner can search the steps between two samples (tbe::first_near_steps).
  bool record_steps = false;
  // Arm-only: skip MuJoCo's collision detection at steps where the robot is clear of the table
  // (see run_arm_only); false detects at every step. The two give bit-identical rollouts.
  bool skip_clear_collisions = true;
  // Unset: the scene's robot's localisation gains (localisation_gains(index.robot)).
  std::optional<ImpedanceGains> gains;
  // Full physics, N: the robot's early stop. When the normal force between the robot and the box
  // exceeds this after a step, the robot is taken to stop and hold there, as the real one does
  // above its contact-force threshold: the rollout ends and its remaining samples (up to its
  // end_at) repeat the state at the stop. 0 = never stop.
  double stop_force = 0.0;
  // Full physics: after a rollout that touched the box ends (at its end_at or the batch's
  // steps, or at the early stop), this many more physics steps with the robot holding where the
  // real one does (the last set-point, or its position at the early stop) and zero velocity
  // set-point; no samples are written, final_* hold the state after them. A box left tipping or
  // sliding at the end of a motion comes to rest as the real one does while the robot holds
  // before the next plan. An untouched box rests already: its rollout ends as before.
  std::size_t settle_steps = 0;
  // Not owned: the batch's shared stop (null: none). A cut rollout fails with
  // RolloutFailure::cut at the step it could not take (settle steps are not counted).
  RolloutCut* cut = nullptr;
};

// Samples per rollout for `steps` trajectory steps sampled every `sample_every`: steps / every + 1.
[[nodiscard]] inline std::size_t sample_count(std::size_t steps, std::size_t sample_every) {
  return steps / sample_every + 1;
}

// Outputs of PandaRollouts::run, B rollouts x S samples. A rollout that starts at step k0 writes
// only the samples s with s * sample_every >= k0 and leaves the earlier ones as they were (a
// planner merges them with its arm-only samples); one that stops early untouched at step k1
// writes only those with s * sample_every <= k1 and leaves the later ones. After a failure the
// remaining samples hold NaN poses and distances and contact 0. Buffers are reused across calls (no
// reallocation once large enough).
struct PandaRolloutBuffers {
  std::size_t batch = 0;               // B
  std::size_t samples = 0;             // S
  std::vector<double> box_pose;        // (B x S x 7) object body pose, x y z qw qx qy qz (qpos)
  std::vector<std::uint8_t> contact;   // (B x S) 1 if any MuJoCo contact with dist <= 0 joins an
                                       //         object geom and a robot geom
  std::vector<double> distance;        // (B x S) signed min distance between the object and the
                                       //         hand-side primitives (kernels::object_distance,
                                       //         m; <= 0 touching or penetrating)
  std::vector<double> robot_q;         // (B x S x 7) arm joint positions (empty unless asked)
  std::vector<double> final_box_pose;  // (B x 7) box pose after the last step
  std::vector<double> final_robot;     // (B x 18) robot state after the last step (flatten())
  std::vector<RolloutStatus> status;   // (B)

  [[nodiscard]] const double* box_pose_at(std::size_t b, std::size_t s) const {
    return box_pose.data() + (b * samples + s) * kPoseSize;
  }
  [[nodiscard]] double distance_at(std::size_t b, std::size_t s) const {
    return distance[b * samples + s];
  }
  [[nodiscard]] bool contact_at(std::size_t b, std::size_t s) const {
    return contact[b * samples + s] != 0;
  }
  // Sizes the buffers for B x S (and robot_q if with_q); keeps capacity.
  void resize(std::size_t b, std::size_t s, bool with_q);
};

// Outputs of PandaRollouts::run_arm_only, B rollouts x S samples x P hand-side primitives, and
// with PandaRolloutOptions::record_steps the robot state at each of the T + 1 trajectory steps
// 0..T of the batch (T = its steps). Unwritten samples and steps (before the start step, after
// the rollout's end_at) are left as they were; after a failure the remaining samples and steps
// hold NaN states and primitives with NaN positions.
struct ArmOnlyBuffers {
  std::size_t batch = 0;                      // B
  std::size_t samples = 0;                    // S
  std::size_t primitives = 0;                 // P (PandaRollouts::primitive_count())
  std::size_t steps = 0;                      // T + 1 if steps were recorded, else 0
  std::vector<kernels::Primitive> primitive;  // (B x S x P) hand-side primitives posed at sample s
  std::vector<double> robot_state;            // (B x S x 18) robot state at sample s (flatten())
  std::vector<std::uint8_t> contact;          // (B x S) 1 if the robot touches anything (table)
  std::vector<double> final_robot;            // (B x 18) robot state after the last step
  std::vector<kernels::Primitive> final_primitive;  // (B x P) primitives after the last step
  std::vector<RolloutStatus> status;                // (B)
  std::vector<double> step_state;  // (B x (T + 1) x 18) robot state at trajectory step k (the
                                   // state the k-th physics step starts from; flatten())

  [[nodiscard]] std::span<const kernels::Primitive> primitives_at(std::size_t b,
                                                                  std::size_t s) const {
    return {primitive.data() + (b * samples + s) * primitives, primitives};
  }
  [[nodiscard]] JointState robot_state_at(std::size_t b, std::size_t s) const {
    return unflatten(robot_state.data() + (b * samples + s) * kRobotStateSize);
  }
  // The state at trajectory step k (k < steps; needs record_steps).
  [[nodiscard]] const double* step_state_at(std::size_t b, std::size_t k) const {
    return step_state.data() + (b * steps + k) * kRobotStateSize;
  }
  // Sizes the buffers for B x S x P and, if t > 0, t recorded steps; keeps capacity.
  void resize(std::size_t b, std::size_t s, std::size_t p, std::size_t t = 0);
};

// Rollouts of the Panda-and-box world (scenes/panda_box.xml or any scene with the names of
// docs/design.md "Scene conventions" and an object as in "The object"). Control at every step k:
// joint impedance with gravity compensation (tbe::apply_joint_impedance) towards the trajectory's
// set-point k, each finger servo's target = trajectory.finger_width / 2.
class PandaRollouts {
 public:
  // `pool` must hold scene.model (the same model object). Throws InputError otherwise, SceneError
  // if a hand-side geom is not a sphere, capsule or box, or if the integrator is RK4.
  PandaRollouts(const PandaScene& scene, RolloutPool& pool);

  [[nodiscard]] const PandaIndex& index() const { return ix_; }
  // Whether run_arm_only skips collision detection at steps clear of the table (the scene
  // allows it: see run_arm_only) when PandaRolloutOptions::skip_clear_collisions is set.
  [[nodiscard]] bool skips_clear_collisions() const { return no_contact_model_ != nullptr; }
  [[nodiscard]] RolloutPool& pool() const { return *pool_; }
  // P, the number of hand-side collision primitives.
  [[nodiscard]] std::size_t primitive_count() const { return prim_type_.size(); }

  // Full physics for every spec, in parallel. Trajectories must be sampled at the model's
  // timestep (set-point k is applied at physics step k). Throws InputError on a null trajectory,
  // a trajectory whose dt is not the model's timestep, a start step
  // beyond the batch's steps, an empty batch horizon, sample_every == 0, or a non-finite gain;
  // MujocoError (lowest index) if MuJoCo raised an error. Non-finite start states, poses or
  // set-points are not errors: they surface as failed rollouts.
  void run(std::span<const PandaRolloutSpec> specs, const PandaRolloutOptions& opt,
           PandaRolloutBuffers& out);

  // The arm alone: the box is parked 50 m above the table and held there, so only the robot
  // (and its contacts with the table) is simulated. Where the table is the only thing left to
  // touch (every geom pair MuJoCo may test is the table with a robot geom or involves the box:
  // skips_clear_collisions()), a step whose robot geoms are all 1 cm or more above the table's
  // top skips MuJoCo's collision detection, which would find nothing there (a quarter of an
  // arm-only step's instructions). Same errors as run().
  void run_arm_only(std::span<const ArmOnlySpec> specs, const PandaRolloutOptions& opt,
                    ArmOnlyBuffers& out);

  // The largest displacement of any point of any hand-side primitive between consecutive samples
  // of arm-only rollout b (sphere centres, capsule end points, box vertices; for a rigid motion
  // the extreme displacement of a segment or box is at one of these). sweep: (at most S - 1; the
  // first sweep.size() intervals are computed), entry s for samples s -> s + 1, m; NaN where a
  // sample is missing (failed rollout). Throws InputError if sweep is longer than S - 1. A resting
  // box at distance d_s and d_(s+1) from the hand at samples s and s+1 cannot have been touched in
  // between if min(d_s, d_(s+1)) > sweep[s] (up to the curvature of the motion between samples).
  static void primitive_sweep(const ArmOnlyBuffers& arm, std::size_t b, std::span<double> sweep);

  // Writes the hand-side primitives for the kinematics currently in d (geom_xpos / geom_xmat
  // after mj_kinematics or mj_step1). out: (P).
  void hand_side_primitives(const mjData& d, std::span<kernels::Primitive> out) const;

  // Poses the robot in `state` (kinematics only, on a pool slot) and writes its hand-side
  // primitives. out: (P). Throws MujocoError.
  void primitives_for_state(const JointState& state, std::span<kernels::Primitive> out);
  // The same on `d` (a pool slot's mjData, inside a RolloutPool body), the state flattened
  // (18, flatten()). Throws MujocoError.
  void pose_primitives(mjData& d, const double* state, std::span<kernels::Primitive> out) const;

 private:
  template <bool kArmOnly, class Spec, class Out>
  void run_impl(std::span<const Spec> specs, const PandaRolloutOptions& opt, Out& out);

  ModelPtr model_;
  // model_ without collision detection, for arm-only steps clear of the table; null where
  // the scene has something else the robot could touch (see the constructor).
  ModelPtr no_contact_model_;
  RolloutPool* pool_;
  PandaIndex ix_;
  std::vector<kernels::PrimitiveType> prim_type_;  // (P)
  std::vector<std::uint8_t> is_robot_geom_;        // (ngeom)
  std::vector<kernels::Primitive> slot_prims_;     // (slots x P) per-slot scratch
};

}  // namespace tbe
