// The particle filter over the box pose of the Panda-and-box world (paper, Appendix C): predict
// every particle through the executed commands (lazy or naive rollouts), weight it by the
// smooth (Eq. 21) or binary contact model in log space (measurement.hpp), resample
// contact-aware or systematically (resampling.hpp), and move the particles by
// Metropolis-Hastings steps after resampling.
//
// Resampling rule (the paper's "one or more particles have a low weight"): resample when any
// normalised weight is below weight_floor_factor / N (default 0.1 / N, a particle ten times less
// likely than the average), and (ResampleConfig::contact_replace_share) after every motion that
// ends in a contact. Then, if the last measurement z_K is a contact (the robot stops at a
// contact, so the executed motion ends in it; ResampleConfig::contact_trigger any: if any
// measurement is, scored at the last positive one), the contact-aware strategy, which replaces
// the low-weight particles and at least contact_replace_share of all, scoring its candidates
// against the motion's measurements up to that one (ResampleConfig::score_sequence); otherwise
// systematic resampling. Effective sample size 1 / sum w^2 is reported before and after. A particle
// whose rollout diverged is dropped (weight 0).
//
// Lifetimes and threads: a ParticleFilter keeps pointers to its pool (through its rollouts),
// which must outlive it; step() and predict() use the pool, so one filter serves one caller at a
// time. The scene's model is shared.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/core/world_model.hpp"
#include "tbe/engine/filter/measurement.hpp"
#include "tbe/engine/filter/resampling.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/impedance.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/rollouts/lazy_prediction.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"

namespace tbe {

// ------------------------------------------------------------------------------------------------
// The Panda filter

enum class PredictMode {
  // One arm-only rollout of the executed commands and the distance kernel for every particle at
  // every sample along it. Before the hand touches a box, the box rests and the arm moves as if
  // it were absent, so a particle needs full physics only over the samples where a touch is
  // possible: between samples s and s + 1 a touch is possible if
  //   min(d_s, d_(s+1)) < sweep_s + near_contact_margin
  // (sweep_s: the hand-side primitives' largest point displacement,
  // PandaRollouts::primitive_sweep).
  // Full physics runs from the first such sample, from the arm-only robot state there, and stops
  // after the last such interval if the box was not touched (then the box keeps its pose and the
  // kernel distances stand); a touched box is simulated to the end. Assumes links 1-4 never reach
  // the box (they are not hand-side links; on a tabletop they stay far above it).
  lazy,
  // Full physics for every particle over the whole motion (reference and speed baseline).
  naive,
};

// What the filter shares with the planner and the robot is not here but in the WorldModel it is
// given: the contact model of the update, the early stop its prediction models, the lazy
// rollouts' near-contact margin (tbe::touch_window), the measurement period and the robot's settle
// hold after each motion, both in whole steps of the scene's timestep.
struct ParticleFilterConfig {
  ReadingGrouping grouping = ReadingGrouping::runs;  // how a motion's readings combine
  ResampleConfig resample{};
  bool resample_enabled = true;
  PredictMode mode = PredictMode::lazy;
  // Lazy mode, m: 0 starts a windowed particle's full physics at its touch window's first
  // measurement (LazyStart::window_sample); > 0 at the first physics step at which the recorded
  // arm-only motion comes within this margin of the resting box, as the planner does
  // (LazyStart::near_step; a particle never that near gets none). Off by default: it changes the
  // episodes' predictions (design.md, "Lazy rollouts").
  double touch_step_margin = 0.0;
  // Unset: the scene's robot's localisation gains (the gains the robot localises with).
  std::optional<ImpedanceGains> gains;
  // The robot's early stop (WorldModel::stop_force) is modelled in the prediction: a particle on
  // which the robot would have stopped more than one measurement period before the executed
  // motion ended contradicts that motion; its likelihood is multiplied by this, in (0, 1] (1: no
  // penalty, the paper). 0 is refused: it would drop such a particle as if its rollout had
  // diverged, and a push near the stop force is decided by the model's force estimate, not by
  // a certainty.
  double early_stop_likelihood = 1e-3;
  // The settle hold (WorldModel::time.settle_time): a particle whose box the motion touched is
  // simulated on through it (PandaRolloutOptions::settle_steps), so that a box left tipping or
  // sliding comes to rest as the real one does, and the next plan starts from boxes at rest.
};

// What the robot did in one iteration.
struct ExecutedMotion {
  JointState start;             // measured robot state when the motion began
  JointTrajectory commands;     // the set-points it executed, one per physics step: dt must be
                                // the filter model's timestep (resample them for a coarser model)
  std::vector<std::uint8_t> z;  // (K) contact signal at t_j = j * period, j = 1..K,
                                //     K = commands.steps() / period_steps
  // Measured robot state at the end, where the contact-aware candidates are scored; if absent, the
  // simulated arm-only final state.
  std::optional<JointState> end;
};

enum class ResampleKind : std::uint8_t { none, systematic, contact_aware };
// "none", "systematic", "contact_aware".
std::string_view to_string(ResampleKind k) noexcept;

struct ResampleReport {
  ResampleKind kind = ResampleKind::none;
  double ess_before = 0;
  double ess_after = 0;
  std::size_t replaced = 0;        // contact-aware: particles replaced; systematic: N
  std::size_t moves_proposed = 0;  // step() only: Metropolis-Hastings moves (move_steps x N)
  std::size_t moves_accepted = 0;
};

struct PredictReport {
  std::size_t invalid = 0;        // particles whose rollout diverged (dropped in the update)
  std::size_t full_physics = 0;   // particles rolled out with full physics (over some samples)
  std::size_t touched = 0;        // particles whose box the robot touched
  std::size_t physics_steps = 0;  // physics steps simulated, arm-only rollout included
  std::size_t moved = 0;          // particles whose pose changed (pushed; naive: also settled)
  bool arm_only_failed = false;   // lazy mode fell back to naive because the arm-only rollout
                                  // itself diverged
};

struct FilterReport {
  PredictReport predict;
  WeightUpdate update;
  ResampleReport resample;
};

// An arm-only rollout made already, e.g. by the planner for the candidate that was executed:
// rollout `index` of `buffers`, which must start at motion.start, follow a trajectory whose first
// commands.steps() set-points are motion.commands, and be sampled every period_steps (the caller
// vouches for this; sizes are checked). Saves the filter its own arm-only rollout.
struct ArmOnlyHint {
  const ArmOnlyBuffers* buffers = nullptr;
  std::size_t index = 0;
};

class ParticleFilter {
 public:
  // Throws InputError / SceneError as PandaRollouts does, InputError for an invalid config or a
  // world whose measurement period is no whole number of the scene's timesteps.
  ParticleFilter(const PandaScene& scene, RolloutPool& pool, ParticleFilterConfig cfg = {},
                 const WorldModel& world = {});

  [[nodiscard]] const ParticleFilterConfig& config() const { return cfg_; }
  [[nodiscard]] const WorldModel& world() const { return world_; }
  // The update's model: the world's contact model, cfg.grouping, the period in steps.
  [[nodiscard]] const MeasurementConfig& measurement() const { return measurement_; }

  // predict, update, then (if enabled and triggered) resample with `iteration_rng`.
  FilterReport step(Belief& b, const ExecutedMotion& motion, const Rng& iteration_rng,
                    ArmOnlyHint arm_only = {});

  // Rolls every particle through motion.commands from motion.start with the box at the particle's
  // pose, and replaces the pose of every valid particle by its rolled-out final box pose
  // (invalid ones keep theirs). Stores each particle's distances at the measurement times for
  // update(). Uses `arm_only` instead of its own arm-only rollout when given and valid. Throws
  // InputError if motion.z has the wrong length, the commands are empty or the hint's sizes do not
  // fit, MujocoError if MuJoCo fails.
  PredictReport predict(Belief& b, const ExecutedMotion& motion, ArmOnlyHint arm_only = {});
  // Weights the particles by the measurements, with the distances of the last predict(). Throws
  // InputError unless the last predict() left this belief: same size and poses
  // (pose_fingerprint; the weights may differ).
  WeightUpdate update(Belief& b, const ExecutedMotion& motion);
  // Resamples if needs_resampling(b, floor): contact-aware if motion.z ends in a contact (scored
  // with the smooth model, whatever the update's model, against z_K = 1 at the last robot
  // configuration: motion.end, else the last predict's arm-only final state), else systematic
  // (also when a contact has no configuration to score against: no end state and a failed
  // arm-only rollout). With contact_replace_share > 0 a motion ending in a contact resamples
  // whatever the weights. contact_trigger any: a motion with any positive reading z_j counts as
  // a contact, scored against z_j = 1 at the last predict's arm-only configuration at the last
  // such j (motion.end if j = K) and, with score_sequence, readings 1..j-1.
  ResampleReport resample(Belief& b, const ExecutedMotion& motion, const Rng& iteration_rng);
  // Forgets the earlier motions step() recorded for the moves (e.g. when the belief is
  // replaced). step() records each motion after resampling.
  void clear_history() { history_.clear(); }
  [[nodiscard]] std::size_t history_size() const { return history_.size(); }
  // The prior the belief was drawn from: the moves' target includes it until a push clears the
  // history (a pushed box is no longer distributed as the prior says). Throws InputError for a
  // prior that validate(PriorConfig) refuses (no modes, a non-finite mode, bad weights) or without
  // positive standard deviations.
  void set_prior(const PriorConfig& prior);
  [[nodiscard]] bool prior_active() const { return prior_.has_value(); }
  // After a push (move_steps > 0): the belief as the push left it, which replaces the prior in
  // the moves' target as a kernel density: weights as held, Gaussian kernels with bandwidth
  // move_anchor_bandwidth() per coordinate (Silverman's rule on the weighted spread and the
  // effective sample size, at least systematic_jitter). Empty before the first push.
  [[nodiscard]] const Belief& move_anchor() const { return anchor_; }
  [[nodiscard]] PoseNoise move_anchor_bandwidth() const { return anchor_bw_; }
  // The moves' target log-density (ResampleConfig::move_steps) at every particle of `c`, up to a
  // constant, into out (c.size()): the recorded motions' log-likelihood plus the active prior's
  // log-density, or after a push the anchor's.
  void move_target(const Belief& c, std::span<double> out);
  // Metropolis-Hastings moves of every particle (ResampleConfig::move_steps sweeps) with
  // randomness from `rng`; weights are kept. Returns {proposed, accepted}. No-op without a
  // recorded motion and without an active prior (the target would be flat).
  std::pair<std::size_t, std::size_t> move(Belief& b, const Rng& rng);

  // The last predict's distances: (S x N) sample-major, S = K + 1, row j = time t_j (row 0 the
  // start), m; NaN for invalid particles.
  [[nodiscard]] std::span<const double> predicted_distances() const { return dist_; }
  [[nodiscard]] std::size_t predicted_samples() const { return samples_; }
  // Per-particle validity of the last predict: (N).
  [[nodiscard]] std::span<const RolloutStatus> predicted_status() const { return status_; }

 private:
  ParticleFilterConfig cfg_;
  WorldModel world_;
  MeasurementConfig measurement_;
  std::size_t settle_steps_ = 0;  // world_.time.settle_time in steps
  PandaRollouts rollouts_;
  // Reused buffers.
  ArmOnlyBuffers arm_;
  std::vector<double> dist_;                 // (S x N)
  std::vector<std::uint8_t> stopped_early_;  // (N) the prediction hit the early stop before
                                             //     the executed motion ended
  LazyPipeline lazy_;  // the full-physics batch (lazy or naive), as touch_step_margin says
  DataPtr near_data_;  // touch_step_margin > 0: first_near_steps' scratch
  std::vector<std::uint8_t> eligible_;          // (N) finite poses
  std::vector<double> log_lik_;                 // (N)
  std::vector<RolloutStatus> status_;           // (N)
  std::vector<kernels::Primitive> last_prims_;  // (P) scratch for the scoring configuration
  std::vector<kernels::Primitive> arm_end_;     // (P) arm-only primitives at the motion's end
  std::vector<kernels::Primitive> arm_path_;    // (S x P) arm-only primitives at every sample
  std::vector<double> score_dist_;              // (M) scratch of the contact-aware score
  std::vector<std::size_t> near_;               // candidates near the hand at the end
  Belief near_belief_;                          // their poses
  std::vector<double> near_score_;              // their sequence log-likelihood
  std::vector<double> run_min_;                 // scratch of ReadingGrouping::runs
  std::vector<detail::ReadingFactor> factors_;  // scratch: a motion's likelihood factors
  std::vector<double> shift_;                   // (N) planar box displacement of the last
                                                //     predict, m
  // Earlier motions for the moves' target (ResampleConfig::move_history), oldest first.
  struct PastMotion {
    std::vector<kernels::Primitive> path;  // (K x P) at measurements 1..K; the last at the end
    std::vector<std::uint8_t> z;           // (K)
  };
  std::vector<PastMotion> history_;
  std::optional<PriorConfig> prior_;
  // After a push: the belief as the push left it, as a kernel density (weights, bandwidth per
  // coordinate), in place of the prior in the moves' target.
  Belief anchor_;
  std::vector<double> anchor_w_;
  std::vector<double> anchor_yaw_;
  PoseNoise anchor_bw_{};
  void set_anchor(const Belief& b);
  [[nodiscard]] double anchor_log_density(const Pose& p) const;
  Belief proposal_;                 // (N) the moves' proposals
  std::vector<double> target_now_;  // (N) the moves' target at the current poses
  std::vector<double> target_new_;  // (N) and at the proposals
  void record_motion(const ExecutedMotion& motion);
  // predict()'s parts: the arm-only rollout (own or the hint's; sets the end configuration and
  // path), the lazy mode's full-physics batch (LazyPipeline), and the full rollouts' results
  // taken into the belief and the distances.
  std::pair<const ArmOnlyBuffers*, std::size_t> arm_only_rollout(const ExecutedMotion& motion,
                                                                 ArmOnlyHint hint,
                                                                 const PandaRolloutOptions& opt,
                                                                 std::size_t n_samples,
                                                                 PredictReport& report);
  void lazy_specs(const Belief& b, const ExecutedMotion& motion, const ArmOnlyBuffers& arm,
                  std::size_t ai, std::size_t n_samples);
  void take_full_physics(Belief& b, bool lazy, std::size_t steps, PredictReport& report);
  // The contact-aware candidates' score (resample()): log P(z_j = 1) at the scoring
  // configuration (last_prims_), and with `sequence` the log-likelihood ratios of readings
  // 1..j-1 against a box far from the hand. j: the contact reading, 1-based. out: (c).
  void contact_score(const Belief& c, const ExecutedMotion& motion, std::size_t j, bool sequence,
                     std::span<double> out);
  bool have_arm_end_ = false;
  std::size_t samples_ = 0;
  std::size_t particles_ = 0;
  std::uint64_t predicted_poses_ = 0;  // pose_fingerprint of the belief the last predict() left
};

}  // namespace tbe
