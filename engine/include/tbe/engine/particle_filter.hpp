// The particle filter over the box pose (paper, Appendix C): predict through contact dynamics,
// weight by the smooth (Eq. 21) or binary contact model in log space, contact-aware resampling.
//
// Two layers:
//  - MuJoCo-free pieces over a tbe::Belief, usable by any world (the planar Table II experiment
//    too): `sequence_log_likelihood`, `update_weights`, `needs_resampling`,
//    `systematic_resample`, `contact_aware_resample`.
//  - `ParticleFilter`, the Panda filter: predict every particle through the executed commands
//    with PandaRollouts (lazy or naive), update and resample with the pieces above.
//
// Measurements. The robot's binary contact signal is sampled every `period_steps` physics steps
// (default 10 steps = 10 ms at the 1 kHz control rate): z_j is the signal at t_j = j * period,
// j = 1..K, K = executed steps / period_steps. Particle i's signed distance d_ij between the box
// and the hand-side links at t_j (tbe::kernels::box_distance; <= 0 touching) enters
//   log L_i = sum over the motion's factors of log P(z | d)
// with P from tbe::kernels (smooth: alpha_fp + (alpha_tp - alpha_fp) exp(-gamma max(d, 0));
// binary: alpha_tp if d <= 0 else alpha_fp). By default (ReadingGrouping::runs) a factor is a
// contact reading at its d_ij, or a run of no-contact readings at its smallest d_ij;
// ReadingGrouping::each makes every reading a factor, sum_j log P(z_j | d_ij).
//
// Dropped particles. A particle whose rollout diverged (invalid, NaN distances) or whose
// log-likelihood is otherwise NaN or +inf gets log-weight -inf (weight 0): it is dropped, never
// scored as if it were real, and is the first to be replaced by resampling (its weight is below
// any floor). If every particle is dropped the update carries no usable information and leaves
// the weights as they were (reported as `all_rejected`).
//
// Resampling rule (the paper's "one or more particles have a low weight"): resample when any
// normalised weight is below weight_floor_factor / N (default 0.1 / N, a particle ten times less
// likely than the average), and (ResampleConfig::contact_replace_share) after every motion that
// ends in a contact. Then, if the last measurement z_K is a contact (the robot stops at a
// contact, so the executed motion ends in it), the contact-aware strategy, which replaces the
// low-weight particles and at least contact_replace_share of all, scoring its candidates against
// the whole motion's measurements (ResampleConfig::score_sequence); otherwise systematic
// resampling. Effective sample size 1 / sum w^2 is reported before and after.
//
// Randomness only through tbe::Rng: the caller passes the stream of one filter iteration (e.g.
// Rng(seed).split(iteration)); the pieces split it by purpose (RngPurpose::resample for ancestor
// draws, RngPurpose::resample_noise for noise) and by sample index, so results do not depend on
// the thread count.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "tbe/engine/belief.hpp"
#include "tbe/engine/impedance.hpp"
#include "tbe/engine/rng.hpp"
#include "tbe/engine/rollout_pool.hpp"
#include "tbe/engine/scene.hpp"
#include "tbe/kernels/likelihood.hpp"

namespace tbe {

// ------------------------------------------------------------------------------------------------
// MuJoCo-free pieces

// How the readings of one motion combine into its likelihood. The paper's Eq. 21 scores one
// reading; it leaves open how a motion's readings, taken every period, combine.
enum class ReadingGrouping : std::uint8_t {
  // Every reading is an independent factor P(z_j | d_j) (the Table II experiment's filter,
  // which scores one reading at a time, is the same either way).
  each,
  // Each maximal run of no-contact readings is one factor P(z = 0 | min_j d_j), at the run's
  // closest approach, and each contact reading a factor P(z = 1 | d_j). A no-contact reading
  // directly followed by a contact reading is left out. Why: the signal is a force threshold
  // on filtered torques, not a distance. A touch that grazes or rests moves no torque for as
  // long as it lasts, and the model's distance error is the same over a run, so a run's
  // readings are not independent: scored one by one, a hand that passes 0.5 mm from the true
  // box for ten readings multiplies its likelihood by 0.8^10 against a box the hand missed by
  // a centimetre. And the signal lags the touch (the observer's time constant, the force
  // build-up): the reading in which a touch begins often still reads 0. Deep or long contacts
  // the robot did not feel are still penalised: by the early stop the prediction models
  // (ParticleFilterConfig::stop_force) and by the run's one factor.
  // On 100 simulated episodes (tbe_sim experiment grasp, seed 1, the defaults otherwise) runs
  // took the successes from 69 to 95 (28 won, 2 lost) and the uninformed baseline's from 60 to
  // 92. Before, the true pose lost 0.5-3 nats against the belief's best particle on most motions
  // that touched or passed within a millimetre of it.
  runs,
};

namespace detail {
// One factor of a motion's likelihood: readings first..last (inclusive), scored as one reading
// at their closest approach.
struct ReadingFactor {
  bool contact;
  std::size_t first, last;
};
}  // namespace detail

struct MeasurementConfig {
  kernels::ContactModel model = kernels::ContactModel::smooth;
  kernels::ContactModelParams params{};  // alpha_tp 0.5, alpha_fp 0.1, gamma 1000 /m
  std::size_t period_steps = 10;         // physics steps between measurements (10 ms at 1 kHz)
  ReadingGrouping grouping = ReadingGrouping::runs;
};

// log_lik[i] = the log-likelihood of the readings z for particle i of n = log_lik.size(), with
// distance[j * n + i] its distance at reading j; for ReadingGrouping::each
// sum_j log P(z[j] | distance[j * n + i]). z: (K) measurements (0 or nonzero = contact);
// distance: (K x n) measurement-major, m; log_lik: (n). `contact_follows`: a contact reading
// comes right after z (ReadingGrouping::runs then leaves out a trailing no-contact reading).
// A NaN distance gives -inf for that particle. Throws InputError if distance.size() != K * n,
// std::invalid_argument (from the kernel) for invalid params.
void sequence_log_likelihood(const MeasurementConfig& cfg, std::span<const std::uint8_t> z,
                             std::span<const double> distance, std::span<double> log_lik,
                             bool contact_follows = false);

struct WeightUpdate {
  std::size_t dropped = 0;    // particles given weight 0 by this update (NaN / +-inf likelihood)
  bool all_rejected = false;  // every particle was dropped: weights left unchanged
  double ess_before = 0;      // effective sample size before the update, in [1, N]
  double ess_after = 0;       // after, in [1, N]
};

// log_w += log_lik, then normalise (log-sum-exp). log_lik: (N), N = b.size(). Entries that are NaN
// or +inf are treated as -inf (dropped). Afterwards the weights are finite, in [0, 1], sum to 1.
// Throws InputError on a size mismatch or an empty belief.
WeightUpdate update_weights(Belief& b, std::span<const double> log_lik);

// Std devs of the resampling noise, added to x, y (m) and yaw (rad, about world z); z, roll and
// pitch of a particle are kept.
struct PoseNoise {
  double x = 0.0;
  double y = 0.0;
  double yaw = 0.0;
};

// True if any normalised weight is below weight_floor_factor / N (a dropped particle always is).
[[nodiscard]] bool needs_resampling(const Belief& b, double weight_floor_factor);

// Systematic resampling: N ancestors from one uniform offset u ~ U[0, 1/N) (stream
// rng.split(RngPurpose::resample)) over the cumulative weights; the new set holds the copies in
// ancestor order with uniform weights. If `jitter` is non-zero, every copy but the first of an
// ancestor gets Gaussian noise (copy i: stream rng.split(RngPurpose::resample_noise).split(i)),
// so that repeated resampling under deterministic dynamics does not collapse the set onto a few
// poses; zero jitter is the textbook algorithm. Throws InputError on an empty belief.
void systematic_resample(Belief& b, const Rng& rng, const PoseNoise& jitter = {});

// Scores M candidate poses: writes log P(z_last | pose) (or any log-score) for each. The Belief
// passed in holds the M candidates (its weights are meaningless); scores: (M).
using ScoreFn = std::function<void(const Belief& candidates, std::span<double> scores)>;

struct ContactResampleReport {
  std::size_t samples = 0;   // M drawn
  std::size_t replaced = 0;  // particles replaced
};

// The paper's contact-aware resampling. Draws M candidates by importance sampling from b's
// weights (candidate m: ancestor from rng.split(RngPurpose::resample).split(m)) plus Gaussian
// `noise` in x, y, yaw (rng.split(RngPurpose::resample_noise).split(m)), scores them with `score`,
// and replaces the low-weight particles (normalised weight < weight_floor_factor / N), lowest
// weight first, by the best-scoring candidates, best first (ties: lower candidate index). Each
// replacement gets weight 1/N before the weights are normalised again; the other particles keep
// theirs. min(M, max(number of low-weight particles, min_replaced)) are replaced, lowest weight
// first (min_replaced > 0 replaces that many even when no weight is below the floor). Throws
// InputError on an empty belief or M == 0; rethrows what `score` throws. A non-finite score ranks
// last.
ContactResampleReport contact_aware_resample(Belief& b, const ScoreFn& score, std::size_t M,
                                             const PoseNoise& noise, const Rng& rng,
                                             double weight_floor_factor,
                                             std::size_t min_replaced = 0);

// Defaults are the Panda filter's (tuned on simulated episodes, tbe_sim experiment grasp); the
// Table II experiment sets its own (filter_ablation.hpp).
struct ResampleConfig {
  double weight_floor_factor = 0.1;          // trigger: any weight < factor / N
  std::size_t contact_samples = 2000;        // M of the contact-aware strategy; 0 = N
  PoseNoise contact_noise{0.03, 0.03, 0.3};  // noise of the contact-aware candidates (m, m, rad)
  PoseNoise systematic_jitter{0.002, 0.002, 0.02};  // jitter of duplicate copies (m, m, rad)
  // ParticleFilter only (the pieces above take their arguments explicitly):
  // Share of the particles the contact-aware strategy replaces at least (lowest weight first)
  // after a motion that ends in a contact, whether or not a weight is below the floor; such a
  // contact then always triggers resampling. 0: the paper's floor rule alone. A contact carries
  // only alpha_tp / alpha_fp = 5 times more likelihood near the hand than far from it, so on a
  // particle set with none near the contact no weight falls below the floor, and the set would
  // never move onto the contact (particle starvation, Appendix C).
  double contact_replace_share = 0.5;
  // Score the contact-aware candidates against every measurement of the motion (distances along
  // the arm-only rollout, where the box rests: exact up to the first touch; the last measurement
  // at the robot's final configuration), not only the last: a candidate the hand would have
  // touched earlier, while the robot measured no contact, scores low. false: the paper's score,
  // the last measurement alone.
  bool score_sequence = true;
  // ParticleFilter::step only: also score them against the measurements of up to this many
  // earlier motions (each along its own arm-only path, its last measurement at its measured end
  // configuration), as log-likelihood ratios against a box far from the robot, with the
  // candidate's box where it is now. Without it every contact replaces at least
  // contact_replace_share of the particles by candidates that fit this motion alone, and what
  // earlier contacts established is lost with the particles they replace. The history is
  // cleared after a motion that moved the boxes of more than half the weight by over 5 mm (a
  // push: earlier measurements then describe boxes that are no longer where they were).
  // 0 (the default): this motion alone. On 30 simulated episodes (tbe_sim experiment grasp, the
  // defaults otherwise) 8 cut the mean iterations from 13.0 to 11.2 but not the failures (success
  // 0.60 against 0.63): the belief concentrates sooner, more often on a wrong hypothesis.
  std::size_t score_history = 0;
  // ParticleFilter::step only: Metropolis-Hastings moves after resampling (resample-move, Gilks
  // and Berzuini 2001), against particle depletion. Systematic resampling leaves copies 2 mm
  // apart, and a run of no-contact motions then removes every particle near the box while
  // nothing refills the gap between the survivors. Each of move_steps sweeps proposes, for
  // every particle, a Gaussian step in x, y and yaw whose standard deviations are move_scale
  // times the belief's weighted spread in that coordinate, kept between systematic_jitter and
  // contact_noise, and accepts it with probability min(1, pi(x') / pi(x)). pi is the smooth
  // model's likelihood of the motions recorded since a push last cleared the history (their
  // readings combined as MeasurementConfig::grouping says; at most move_history motions, each
  // box resting where it is now), times the prior of set_prior() until the first push, and
  // after a push times a kernel density of the belief that push left
  // (ParticleFilter::move_anchor). The moves keep the belief a sample of that posterior while
  // they spread copies apart. 0: no moves (the paper). On 100 simulated
  // episodes (tbe_sim experiment grasp) 2 sweeps took the successes from 73 to 76 and the grasps
  // made confident (P(grasp) >= 0.75) in a wrong pose from 21 to 3, at about three more
  // iterations; 5 sweeps (30 episodes) kept the belief so wide that P(grasp) seldom reached its
  // threshold.
  std::size_t move_steps = 2;
  double move_scale = 0.5;
  std::size_t move_history = 32;
};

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

struct ParticleFilterConfig {
  MeasurementConfig measurement{};
  ResampleConfig resample{};
  bool resample_enabled = true;
  PredictMode mode = PredictMode::lazy;
  // Lazy mode, m: clearance added to the sweep between samples (tbe::touch_window; the reasoning
  // of PlannerConfig::near_contact_margin).
  double near_contact_margin = 0.003;
  ImpedanceGains gains = localisation_gains();
  // N: the robot's early stop, modelled in the prediction (PandaRolloutOptions::stop_force). A
  // particle on which the robot would have stopped more than one measurement period before the
  // executed motion ended contradicts that motion; its likelihood is multiplied by
  // `early_stop_penalty`. 0 = not modelled.
  double stop_force = 10.0;
  double early_stop_penalty = 1e-3;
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
  // Throws InputError / SceneError as PandaRollouts does, InputError for an invalid config.
  ParticleFilter(const PandaScene& scene, RolloutPool& pool, ParticleFilterConfig cfg = {});

  [[nodiscard]] const ParticleFilterConfig& config() const { return cfg_; }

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
  // InputError if no predict() for this belief size came first.
  WeightUpdate update(Belief& b, const ExecutedMotion& motion);
  // Resamples if needs_resampling(b, floor): contact-aware if motion.z ends in a contact (scored
  // with the smooth model, whatever the update's model, against z_K = 1 at the last robot
  // configuration: motion.end, else the last predict's arm-only final state), else systematic
  // (also when a contact has no configuration to score against: no end state and a failed
  // arm-only rollout). With contact_replace_share > 0 a motion ending in a contact resamples
  // whatever the weights.
  ResampleReport resample(Belief& b, const ExecutedMotion& motion, const Rng& iteration_rng);
  // Forgets the earlier motions step() recorded for the contact-aware score and the moves (e.g.
  // when the belief is replaced). step() records each motion after resampling.
  void clear_history() { history_.clear(); }
  [[nodiscard]] std::size_t history_size() const { return history_.size(); }
  // The prior the belief was drawn from: the moves' target includes it until a push clears the
  // history (a pushed box is no longer distributed as the prior says). Throws InputError for a
  // prior without positive standard deviations.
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
  PandaRollouts rollouts_;
  // Reused buffers.
  ArmOnlyBuffers arm_;
  PandaRolloutBuffers full_;
  std::vector<PandaRolloutSpec> specs_;
  std::vector<std::size_t> spec_particle_;      // (n_specs) particle of each full-physics spec
  std::vector<std::size_t> spec_sample_;        // (n_specs) first sample it wrote
  std::vector<double> dist_;                    // (S x N)
  std::vector<std::uint8_t> stopped_early_;     // (N) the prediction hit the early stop before
                                                //     the executed motion ended
  std::vector<double> column_;                  // (N) scratch
  std::vector<double> sweep_;                   // (S - 1) arm-only primitive sweep per interval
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
  // Earlier motions for the contact-aware score (ResampleConfig::score_history), oldest first.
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
  bool have_arm_end_ = false;
  std::size_t samples_ = 0;
  std::size_t particles_ = 0;
};

}  // namespace tbe
