// The lazy prediction: full physics only where the hand may reach a resting box.
//
// Before the hand touches a box, the box rests and the impedance-controlled arm moves as if it
// were absent. So one arm-only rollout per motion, the distance kernel for every particle at
// every sample along it, and full physics for a particle only over the part of the motion where
// a touch is possible, give the prediction of full physics for every particle at a fraction of
// the cost. This header is the one place that decides where that part is, for every caller: the
// planner (every candidate x particle), the particle filter (the executed motion x particle) and
// the planar world of the Table II experiment (touch_window over its probe's samples).
//
//  1. touch_window: the samples between which a touch is possible, from the distances at the
//     samples and the hand's sweep between them.
//  2. The start of full physics (LazyStart): the window's first sample (the filter's choice),
//     or the first physics step within the window at which the arm-only hand comes within
//     touch_step_margin of the box (first_near_steps, the planner's: MuJoCo detects contacts at
//     steps only, so before that step the full rollout's robot is exactly the arm-only one).
//  3. Where an untouched rollout stops: after the window's last interval.
//  4. The pipeline around them (LazyPipeline): each motion's pairs found, their full-physics
//     specs gathered into one batch, the batch run, and each rollout's samples handed back to
//     be taken into the caller's prediction; the planner (one motion per candidate) and the
//     filter (the executed motion) both run it.
//
// Assumes links 1-4 never reach the box (they are not hand-side links; on a tabletop they stay
// far above it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/joint_state.hpp"
#include "tbe/engine/core/joint_trajectory.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace tbe {

// The samples of an arm-only rollout between which the hand may touch a resting box: the
// interval [s, s + 1] may hold a touch unless min(d_s, d_(s+1)) >= sweep_s + margin (d: the
// box's kernel distance at each sample, sweep: PandaRollouts::primitive_sweep, margin: clearance
// for the curvature of the motion between samples, the resting box's settling and soft contacts;
// a NaN distance or sweep counts as a possible touch). A lazy rollout gives a particle full
// physics from within `first` and stops it untouched after `last + 1`.
struct TouchWindow {
  bool any = false;       // some interval may hold a touch
  std::size_t first = 0;  // first such interval's start sample
  std::size_t last = 0;   // last such interval's start sample
};
// dist[s * stride] is the distance at sample s, for s in [0, sweep.size()] (sweep.size() + 1
// samples). With no interval (one sample) a touch counts as possible if d_0 < margin.
TouchWindow touch_window(const double* dist, std::size_t stride, std::span<const double> sweep,
                         double margin);

// One particle's search of first_near_steps: its box's index in the poses and the trajectory
// steps [first_step, last_step] to search.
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

// The step-exact start. For each query, the first trajectory step k in [first_step, last_step]
// at which the hand-side primitives of arm-only rollout b (its steps recorded:
// PandaRolloutOptions::record_steps) are within `margin` of the query's box resting at
// boxes[particle] (tbe::kernels::object_distance); kNoStop where there is none. A resting box that
// the arm-only motion never brings within `margin` (the box's settling, ~0.1 mm in
// panda_box.xml) at a step is not touched in full physics either. The steps are searched in
// order, the primitives posed once per step for all open queries (kinematics on `d`, a pool
// slot's mjData: call inside a RolloutPool body). out: (queries). Throws InputError if the steps
// were not recorded or a query's steps are past them, MujocoError.
void first_near_steps(const PandaRollouts& rollouts, const ArmOnlyBuffers& arm, std::size_t b,
                      const kernels::BoxPoses& boxes, std::span<const NearQuery> queries,
                      double margin, mjData& d, NearSearchWorkspace& ws,
                      std::span<std::size_t> out);

// Where a lazy rollout's full physics starts within a particle's touch window.
enum class LazyStart : std::uint8_t {
  // At the window's first sample, from the arm-only state there. The particle filter's: it
  // needs no recorded steps.
  window_sample,
  // At the first physics step within the window at which the hand comes within
  // LazyConfig::touch_step_margin of the box (first_near_steps; the arm-only rollout must have
  // recorded its steps); a particle with no such step needs no full physics at all. The
  // planner's.
  near_step,
};

struct LazyConfig {
  // m: clearance added to the sweep between samples (touch_window).
  double near_contact_margin = 0.003;
  LazyStart start = LazyStart::near_step;
  // m, near_step only: how near the hand must come at a step (above the box's settling).
  double touch_step_margin = 0.001;
};

// One particle that needs full physics.
struct LazyRollout {
  std::size_t particle = 0;
  TouchWindow window;
  std::size_t start_step = 0;            // trajectory step its full physics starts at
  JointState start;                      // the arm-only robot state at start_step
  std::size_t stop_if_untouched_at = 0;  // (window.last + 1) * period, within the motion
};

// Reused buffers of LazyPredictor::find, one per concurrent caller (per pool slot).
struct LazyWorkspace {
  std::vector<double> sweep;       // (S - 1)
  std::vector<NearQuery> queries;  // (at most N)
  std::vector<std::size_t> steps;  // (at most N)
  NearSearchWorkspace near;
  // Room for n particles of `primitives` hand-side primitives (with headroom) and `intervals`
  // sample intervals, so that a search of at most that size never allocates, whichever worker
  // ran the earlier ones.
  void reserve(std::size_t n, std::size_t primitives, std::size_t intervals = 0);
};

// The lazy prediction's decisions for one arm-only rollout. Stateless apart from its
// configuration: find() may run concurrently on different workspaces.
class LazyPredictor {
 public:
  // `rollouts` must outlive the predictor. Throws InputError for a negative or non-finite margin.
  LazyPredictor(const PandaRollouts& rollouts, LazyConfig cfg);

  [[nodiscard]] const LazyConfig& config() const { return cfg_; }

  // For arm-only rollout b of `arm`, sampled every `period` physics steps, over its samples
  // 0..S-1 (S = samples, at most arm.samples) of a motion that ends at trajectory step end_step
  // (at most (S - 1) * period): writes every particle's kernel distance to its resting box at
  // every sample into dist (S x N, sample-major: dist[s * N + i]) and fills `out` (cleared
  // first) with the particles that need full physics, in particle order. `eligible` (N, or empty
  // for all): particles to consider. `d`: a pool slot's mjData for LazyStart::near_step (null
  // otherwise). Throws InputError on a size mismatch, MujocoError.
  void find(const ArmOnlyBuffers& arm, std::size_t b, std::size_t samples, std::size_t period,
            std::size_t end_step, const kernels::BoxPoses& boxes, std::span<double> dist,
            std::span<const std::uint8_t> eligible, mjData* d, LazyWorkspace& ws,
            std::vector<LazyRollout>& out) const;

 private:
  const PandaRollouts* rollouts_;
  LazyConfig cfg_;
};

// One full-physics rollout of a LazyPipeline batch, as LazyPipeline::take hands it back.
struct LazyTake {
  std::size_t motion = 0;         // the motion it belongs to (add_found's or add's m)
  std::size_t particle = 0;       // the particle whose box it rolled
  RolloutStatus status;           // its status (full().status)
  std::size_t physics_steps = 0;  // end_step - start_step (without a settle)
  // A valid rollout's samples, first_sample..last_sample: from the first at or after its start
  // step to its motion's end, or to its stop if it stopped early untouched. The samples before
  // and, after an untouched stop, after them are the arm-only motion's (the box at rest).
  std::size_t first_sample = 0;
  std::size_t last_sample = 0;
};

// The lazy prediction's full physics for a batch of motions, each along its own arm-only
// rollout: the planner's (a motion per candidate) and the particle filter's (the executed
// motion). Stages:
//   1. reserve(), then find() per motion: the particles that need full physics
//      (LazyPredictor::find), concurrently for different motions and workspaces (e.g. in a
//      RolloutPool body, slot = the pool slot);
//   2. clear(), then add_found() per motion: their specs in one batch, motion by motion in the
//      order added, particles in order; add() puts in a rollout of the caller's own (a naive
//      one, from the motion's start);
//   3. run(): full physics for the batch;
//   4. take(q), q < size(): where rollout q came from and which samples of full() it wrote.
// Buffers are reused: a caller whose batches stop growing allocates nothing. One batch at a
// time, on the PandaRollouts it was made with (which must outlive it).
class LazyPipeline {
 public:
  // Throws InputError as LazyPredictor does.
  LazyPipeline(PandaRollouts& rollouts, LazyConfig cfg);

  [[nodiscard]] const LazyConfig& config() const { return predictor_.config(); }

  // Room for `motions` motions and `slots` concurrent finds of `n` particles over `intervals`
  // sample intervals (with headroom; never shrinks).
  void reserve(std::size_t motions, std::size_t slots, std::size_t n, std::size_t intervals = 0);
  // Stage 1 for motion m (< reserve's motions) with workspace `slot` (< its slots):
  // LazyPredictor::find on arm-only rollout b of `arm`, the other arguments as there.
  void find(std::size_t m, std::size_t slot, const ArmOnlyBuffers& arm, std::size_t b,
            std::size_t samples, std::size_t period, std::size_t end_step,
            const kernels::BoxPoses& boxes, std::span<double> dist,
            std::span<const std::uint8_t> eligible, mjData* d);

  // Stage 2: an empty batch; then motion m's pairs from its last find(), along `trajectory` to
  // end_step (find's), each from its start step and arm-only state with its box resting at its
  // particle's pose in `b`, stopped untouched after its touch window.
  void clear();
  void add_found(std::size_t m, const JointTrajectory& trajectory, std::size_t end_step,
                 const Belief& b);
  // A rollout of particle `particle` of motion m as the caller specifies it; spec.end_at must be
  // its motion's end step (not kNoStop). Throws InputError.
  void add(std::size_t m, std::size_t particle, const PandaRolloutSpec& spec);

  // Stage 3: PandaRollouts::run over the batch. Throws as that does.
  void run(const PandaRolloutOptions& opt);

  // Stage 4 (after run()).
  [[nodiscard]] std::size_t size() const { return specs_.size(); }
  [[nodiscard]] std::span<const PandaRolloutSpec> specs() const { return specs_; }
  [[nodiscard]] const PandaRolloutBuffers& full() const { return full_; }
  [[nodiscard]] LazyTake take(std::size_t q) const;

 private:
  PandaRollouts* rollouts_;
  LazyPredictor predictor_;
  std::vector<LazyWorkspace> ws_;                // (slots)
  std::vector<std::vector<LazyRollout>> pairs_;  // (motions) each motion's last find()
  std::vector<PandaRolloutSpec> specs_;          // the batch
  std::vector<std::size_t> motion_, particle_;   // (batch)
  PandaRolloutBuffers full_;
  std::size_t period_ = 1;  // the last run's sample_every
};

}  // namespace tbe
