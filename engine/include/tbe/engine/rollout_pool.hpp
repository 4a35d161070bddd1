// Batched MuJoCo rollouts over a pool of preallocated mjData, and the Panda rollouts built on it.
//
// `RolloutPool` holds one immutable model and one mjData per worker slot (slots = the arena's
// maximum concurrency), allocated once. A batch runs B rollouts as oneTBB tasks inside the pool's
// task arena; each task takes the mjData of the slot it runs on
// (tbb::this_task_arena::current_thread_index()), fully resets it, and runs the caller's body.
// Results are written by index, so they do not depend on the thread count or on which slot ran
// which rollout. The pool touches no global TBB or MuJoCo state (no global_control, no mjcb_*).
//
// `PandaRollouts` steps the Panda-and-box world under joint impedance control along a
// JointTrajectory and samples box pose, contact, box-to-hand distance and robot state into
// preallocated structure-of-arrays buffers (layouts below). It also runs "arm-only" rollouts
// (the box moved out of reach) that record the hand-side collision primitives, so a planner can
// evaluate the distance kernel for every particle along the arm's motion, and rollouts that
// resume at an arbitrary trajectory step from a given robot state (the lazy mode of DESIGN.md
// "Making it fast").
//
// Failure as data: a rollout whose step raises a MuJoCo warning (bad qpos / qvel / qacc / ctrl,
// contact or constraint buffer full, singular inertia) or leaves a non-finite state is stopped
// and marked invalid with its reason and step; its later samples are NaN. A MuJoCo error
// (mju_error) is caught inside the task, and the first one by rollout index is rethrown on the
// calling thread as tbe::MujocoError after the batch; the pool stays usable.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <span>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <mujoco/mujoco.h>
#include <oneapi/tbb/task_arena.h>

#include "tbe/engine/belief.hpp"
#include "tbe/engine/impedance.hpp"
#include "tbe/engine/mujoco_guard.hpp"
#include "tbe/engine/scene.hpp"
#include "tbe/kernels/box_distance.hpp"

namespace tbe {

// ------------------------------------------------------------------------------------------------
// Step checking

// Why a rollout was stopped. `none` = valid.
enum class RolloutFailure : std::uint8_t {
  none = 0,
  bad_qpos,          // d->warning[mjWARN_BADQPOS]: NaN or |qpos| > 1e10 (MuJoCo reset the data)
  bad_qvel,          // d->warning[mjWARN_BADQVEL]
  bad_qacc,          // d->warning[mjWARN_BADQACC]: the solver diverged (MuJoCo reset the data)
  bad_ctrl,          // d->warning[mjWARN_BADCTRL]: a non-finite control (MuJoCo zeroed ctrl)
  contact_full,      // d->warning[mjWARN_CONTACTFULL]: contacts were dropped
  constraint_full,   // d->warning[mjWARN_CNSTRFULL]: constraints were dropped
  singular_inertia,  // d->warning[mjWARN_INERTIA]
  non_finite_state,  // qpos, qvel or qacc holds a NaN or inf that no warning caught
};

// "none", "bad_qpos", ... as spelled above.
std::string_view failure_name(RolloutFailure f) noexcept;

// The failure `d` shows now: the first raised warning counter in the order of the enum (every
// counter must have been zeroed at the start of the rollout, as RolloutPool does), then a
// finiteness check of qpos, qvel and qacc.
RolloutFailure check_step(const mjModel& m, const mjData& d) noexcept;

// One guarded mj_step, then check_step. Throws MujocoError if MuJoCo raises an error.
RolloutFailure step_checked(const mjModel& m, mjData& d);

// One step split around a controller: mj_step1 (positions and velocities, so qfrc_bias and the
// kinematics match the current state), control(d) (writes d.ctrl), mj_step2 (equal to mj_step for
// the Euler and implicit integrators; RK4 is not supported by mj_step2), all inside one
// tbe::guarded, then check_step. `control` runs inside the guard: it must not create objects with
// destructors (an error leaves by longjmp). Throws MujocoError.
template <class Control>
RolloutFailure step_checked(const mjModel& m, mjData& d, Control&& control) {
  guarded([&] {
    mj_step1(&m, &d);
    control(d);
    mj_step2(&m, &d);
  });
  return check_step(m, d);
}

// Resets every piece of state a rollout could inherit from the slot's previous one: mj_resetData
// (in MuJoCo 2.2.2 it sets qpos = qpos0 and clears qvel, act, ctrl, qacc, qacc_warmstart,
// qfrc_applied, xfrc_applied, time, the warning counters and the stack; checked against the
// library) plus explicit zeroing of qacc_warmstart, qacc, ctrl, act, qfrc_applied, xfrc_applied,
// time, the warning counters and userdata, so the guarantee does not rest on one MuJoCo version's
// mj_resetData. Throws MujocoError.
void reset_rollout_data(const mjModel& m, mjData& d);

// ------------------------------------------------------------------------------------------------
// The pool

class RolloutPool {
 public:
  // Owns a tbb::task_arena of `threads` threads (0 = oneTBB's default, all cores); the calling
  // thread is one of them. oneTBB caps its workers at its default (the core count) and prints a
  // one-time warning when an arena asks for more: extra slots then only hold idle mjData.
  // Throws InputError if threads < 0 or model is null, MujocoError if mj_makeData fails.
  explicit RolloutPool(ModelPtr model, int threads = 0);
  // Runs batches in the host's arena (not owned; it must outlive the pool and its concurrency
  // must not change). Slots = arena.max_concurrency().
  RolloutPool(ModelPtr model, tbb::task_arena& arena);
  ~RolloutPool();
  RolloutPool(const RolloutPool&) = delete;
  RolloutPool& operator=(const RolloutPool&) = delete;

  [[nodiscard]] const mjModel& model() const { return *model_; }
  [[nodiscard]] const ModelPtr& model_ptr() const { return model_; }
  // Number of worker slots (one mjData each) = the arena's maximum concurrency.
  [[nodiscard]] std::size_t slots() const { return data_.size(); }

  // Runs body(index, slot, d) for every index in [0, count) as oneTBB tasks (parallel_for over a
  // blocked_range with grain 1: one task per index). Before each call d (the slot's mjData)
  // is reset by reset_rollout_data. The body must write its results by index, call MuJoCo only
  // through tbe::guarded / step_checked, and must not start a nested parallel algorithm (it would
  // let another task take the same slot). Exceptions thrown by a body are caught in the task; the
  // slot's data is reset, the other rollouts go on, and after the batch the exception of the
  // lowest failing index is rethrown here. One batch at a time per pool: a call while a batch
  // runs (from another thread or from inside a body) throws InputError.
  template <class Body>
  void for_each(std::size_t count, Body&& body) {
    using B = std::remove_reference_t<Body>;
    run_erased(
        count,
        [](void* ctx, std::size_t index, std::size_t slot, mjData& d) {
          (*static_cast<B*>(ctx))(index, slot, d);
        },
        const_cast<void*>(static_cast<const void*>(std::addressof(body))));
  }

 private:
  using ErasedBody = void (*)(void* ctx, std::size_t index, std::size_t slot, mjData& d);
  void run_erased(std::size_t count, ErasedBody fn, void* ctx);
  void make_data();

  ModelPtr model_;
  std::unique_ptr<tbb::task_arena> own_arena_;
  tbb::task_arena* arena_ = nullptr;
  std::vector<mjData*> data_;               // (slots) one mjData per worker slot
  std::vector<std::exception_ptr> errors_;  // (count of the last batch) by rollout index
  std::atomic<bool> busy_{false};
};

// ------------------------------------------------------------------------------------------------
// Panda rollouts

// The robot's joint state: what a start state or a recorded sample holds.
struct JointState {
  std::array<double, kArmDof> q{};    // rad, joint1..joint7
  std::array<double, kArmDof> dq{};   // rad/s
  std::array<double, 2> finger_q{};   // m, finger_joint1, finger_joint2 (opening of each finger)
  std::array<double, 2> finger_dq{};  // m/s
};
// Doubles in a flattened JointState (q, dq, finger_q, finger_dq): 7 + 7 + 2 + 2.
inline constexpr std::size_t kRobotStateSize = 18;
void flatten(const JointState& s, double* out);  // out: (18)
JointState unflatten(const double* in);          // in: (18)

// Poses are stored as (x y z qw qx qy qz): position in m, unit quaternion, world frame.
inline constexpr std::size_t kPoseSize = 7;

// Status of one rollout.
struct RolloutStatus {
  RolloutFailure failure = RolloutFailure::none;
  std::uint32_t failed_step = 0;  // trajectory step whose physics step failed (if any)
  std::uint32_t end_step = 0;     // trajectory step at which the rollout ended (its end_at or
                                  // the batch's steps, a force stop, or the early stop of an
                                  // untouched rollout)
  bool touched = false;           // full physics: a robot-box contact (dist <= 0) occurred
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
  // so that a planner can search the steps between two samples (PandaRollouts::first_near_steps).
  bool record_steps = false;
  // Arm-only: skip MuJoCo's collision detection at steps where the robot is clear of the table
  // (see run_arm_only); false detects at every step. The two give bit-identical rollouts.
  bool skip_clear_collisions = true;
  ImpedanceGains gains = localisation_gains();
  // Full physics, N: the robot's early stop. When the normal force between the robot and the box
  // exceeds this after a step, the robot is taken to stop and hold there, as the real one does
  // above its contact-force threshold: the rollout ends and its remaining samples (up to its
  // end_at) repeat the state at the stop. 0 = never stop.
  double stop_force = 0.0;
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
  std::vector<double> box_pose;        // (B x S x 7) box body pose, x y z qw qx qy qz (qpos)
  std::vector<std::uint8_t> contact;   // (B x S) 1 if any MuJoCo contact with dist <= 0 joins the
                                       //         box geom and a robot geom
  std::vector<double> distance;        // (B x S) signed min distance between the box and the
                                       //         hand-side primitives (tbe::kernels::box_distance,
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

// One particle's search of PandaRollouts::first_near_steps: its box's index in the poses and
// the trajectory steps [first_step, last_step] to search.
struct NearQuery {
  std::size_t particle = 0;
  std::size_t first_step = 0;
  std::size_t last_step = 0;
};

// Scratch of first_near_steps, reused so that a steady planning iteration allocates nothing.
struct NearSearchWorkspace {
  std::vector<std::size_t> order;               // (queries) by first step
  std::vector<std::size_t> active;              // (queries) open searches at the current step
  std::vector<double> x, y, z, qw, qx, qy, qz;  // (queries) gathered box poses
  std::vector<double> dist;                     // (queries)
  std::vector<kernels::Primitive> prims;        // (P)
  // Room for `queries` searches of `primitives` primitives (with headroom), so that a search
  // of at most that many never allocates, whichever worker ran the earlier ones.
  void reserve(std::size_t queries, std::size_t primitives);
};

// Rollouts of the Panda-and-box world (scenes/panda_box.xml or any scene with the names of
// DESIGN.md "Scene conventions"). Control at every step k: joint impedance with gravity
// compensation (tbe::apply_joint_impedance) towards the trajectory's set-point k, each finger
// servo's target = trajectory.finger_width / 2.
class PandaRollouts {
 public:
  // `pool` must hold scene.model (the same model object). Throws InputError otherwise, SceneError
  // if a hand-side geom is not a sphere, capsule or box, if the box geom is not at the box body's
  // origin (the distance is computed from the body pose), or if the integrator is RK4.
  PandaRollouts(const PandaScene& scene, RolloutPool& pool);

  [[nodiscard]] const PandaIndex& index() const { return ix_; }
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
  // touch (no other colliding geom, no explicit pairs, no robot self-collision), a step whose
  // robot geoms are all 1 cm or more above the table's top skips MuJoCo's collision detection,
  // which would find nothing there (a quarter of an arm-only step's instructions). Same errors as
  // run().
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

  // The lazy mode's step-exact start. For each query, the first trajectory step k in
  // [first_step, last_step] at which the hand-side primitives of arm-only rollout b (its steps
  // recorded: PandaRolloutOptions::record_steps) are within `margin` of the query's box resting
  // at boxes[particle] (tbe::kernels::box_distance); kNoStop where there is none. MuJoCo detects
  // contacts at physics steps only, so a resting box that the arm-only motion never brings within
  // `margin` (the box's settling, ~0.1 mm in panda_box.xml) at a step is not touched in full
  // physics either, and before step k the full rollout's robot is the arm-only one. The steps
  // are searched in order, the primitives posed once per step for all open queries (kinematics
  // on `d`, a pool slot's mjData: call inside a RolloutPool body). out: (queries). Throws
  // InputError if the steps were not recorded or a query's steps are past them, MujocoError.
  void first_near_steps(const ArmOnlyBuffers& arm, std::size_t b, const kernels::BoxPoses& boxes,
                        std::span<const NearQuery> queries, double margin, mjData& d,
                        NearSearchWorkspace& ws, std::span<std::size_t> out) const;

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

// The samples of an arm-only rollout between which the hand may touch a resting box: the
// interval [s, s + 1] may hold a touch unless min(d_s, d_(s+1)) >= sweep_s + margin (d: the
// box's kernel distance at each sample, sweep: PandaRollouts::primitive_sweep, margin: clearance
// for the curvature of the motion between samples, the resting box's settling and soft contacts;
// a NaN distance or sweep counts as a possible touch). The lazy rollouts of the planner and the
// filter give a particle full physics from `first` and stop it untouched after `last + 1`.
struct TouchWindow {
  bool any = false;       // some interval may hold a touch
  std::size_t first = 0;  // first such interval's start sample
  std::size_t last = 0;   // last such interval's start sample
};
// dist[s * stride] is the distance at sample s, for s in [0, sweep.size()] (sweep.size() + 1
// samples). With no interval (one sample) a touch counts as possible if d_0 < margin.
TouchWindow touch_window(const double* dist, std::size_t stride, std::span<const double> sweep,
                         double margin);

}  // namespace tbe
