// The paper's particle-filter ablation (Appendix C, Table II, Fig. 7) in the planar world
// (scenes/planar_box.xml): a 1 cm sphere probe sweeps across a box on a plane, and three filters
// track the box pose (x, y, yaw) from the probe's binary contact signal:
//   binary            the binary model of Hebert et al., no resampling;
//   smooth            the smooth model (Eq. 21), no resampling;
//   smooth_resampled  the smooth model with the paper's resampling.
//
// One run r (all randomness from Rng(seed).split(RngPurpose::experiment).split(r), split again by
// purpose, so a run's outcome depends only on (seed, r), never on the thread count or on which
// other runs are made):
//  1. Truth (RngPurpose::true_pose). Box offset from the scene's default pose (the origin):
//     x, y ~ N(0, truth_sigma_pos), yaw ~ N(0, truth_sigma_yaw). The robot's estimate of it:
//     mu = truth + (N(0, belief_sigma_pos) in x and y, N(0, belief_sigma_yaw) in yaw).
//  2. Probe sweep (RngPurpose::candidate_point), planned on the estimate: direction
//     phi ~ U[0, 2 pi), u = (cos phi, sin phi), v = u rotated by +90 degrees, lateral offset
//     o ~ U(-sweep_offset, sweep_offset); the servo target moves from mu - sweep_before u + o v to
//     mu + sweep_after u + o v with the smoothstep profile 3 s^2 - 2 s^3, s = t / duration; the
//     probe starts at rest at the first point. Guarded motion (guarded_stop, default on): from
//     the first reading z_k = 1 on, the servo target holds its value at t_k for the rest of the
//     sweep, so the probe pushes the box no further than the sensor needs to notice it. The
//     executed targets are a function of (t, stop step) that the truth and the filters share.
//  3. Initial belief (RngPurpose::prior): N particles ~ N(mu, belief_sigma_pos^2 I,
//     belief_sigma_yaw^2), uniform weights (tbe::sample_prior with both modes at mu). The truth is
//     then a draw from the same Gaussian as the particles (mu - truth has the belief's spread).
//  4. Ground truth simulated in the scene at truth_timestep (default the scene's 1 ms): the probe
//     pushes the box quasi-statically (support friction by frictionloss, no gravity). The contact
//     signal comes from this simulation's physics, never from either filter's measurement model:
//     after each truth physics step the contact force F is the sum of the normal forces of the
//     probe-box contacts (mj_contactForce, the forces of the step just taken), and a first-order
//     low-pass with time constant force_lag (the sensor's lag; 0 = none) gives the sensed force
//     f_j = f_(j-1) + (1 - exp(-dt / force_lag)) (F_j - f_(j-1)), f_0 = 0. Measurements at
//     t_k = k * period, k = 1..K, K = duration / period: z_k = [f(t_k) + e_k > force_threshold],
//     e_k ~ N(0, force_noise^2) (RngPurpose::sensor_noise, split by k). The true contact
//     c_k = [signed probe-box distance <= 0] (tbe::kernels::box_distance) is recorded beside it
//     but not used by the sensor; lag and threshold make z_k differ from c_k when a touch begins
//     late in a period, presses lightly, or (after a guarded stop) relaxes as the box creeps under
//     MuJoCo's soft friction, and the noise makes rare false positives. So neither
//     filter's model is the sensor: the binary model claims P(z = 1 | contact) = alpha_tp and
//     P(z = 1 | no contact) = alpha_fp, the sensor is a thresholded, lagged force.
//     Defaults, for this scene (box frictionloss 1 N per axis, servo kp 500 N/m, force limit
//     10 N): force_threshold 0.5 N, half the force that starts the box sliding, so a push is
//     reported before the box has gone far, and a servo error of 1 mm; force_noise 0.15 N, so a
//     reading in free space crosses the threshold (3.3 standard deviations) with probability
//     4e-4; force_lag 20 ms, the order of a force or torque observer's time constant and shorter
//     than the 50 ms period, so a touch that begins early in a period is seen at its end and one
//     that begins late may be seen one reading later.
//  5. Filters, one step per measurement period, all three on the same truth, trajectory and
//     initial belief. Predict: every particle rolled through the executed servo targets of the
//     period in the filter's model (the scene at filter_timestep, pooled mjData, tbe::step_checked)
//     from the robot's measured probe state at t_(k-1) (qpos, qvel of the truth's probe) with the
//     box at the particle's pose and velocity; the box may be pushed, and the particle takes the
//     rolled-out box pose and velocity. (Each particle carries its box velocity beside the
//     tbe::Belief, so that a box being pushed is not restarted at rest, and hit again, every
//     period; a box slower than 0.1 mm/s counts as at rest. After resampling, a particle takes the
//     velocity of the nearest particle before it, in the MSE coordinates below: its ancestor for
//     every unjittered copy.) The filters' model keeps small constraint buffers (njmax 32,
//     nconmax 8; the planar world needs at most 9 rows and 1 contact), which changes no result
//     but makes each mjData reset cheap. Update: w_i *= P(z_k | d_ik), d_ik the signed probe-box
//     distance of particle i's rollout at t_k, in log space (tbe::sequence_log_likelihood,
//     tbe::update_weights; a diverged rollout gets weight 0). Resample (smooth_resampled only): if
//     needs_resampling (any normalised weight < weight_floor_factor / N), contact-aware resampling
//     when z_k = 1, else systematic resampling (tbe::contact_aware_resample,
//     tbe::systematic_resample). The contact-aware candidates are scored with the smooth model
//     (Eq. 21, as the filters score readings: a candidate penetrating the probe counts as in
//     contact) against z = 1 at the measured probe position at t_k. The binary and smooth filters
//     do not resample, so their particles follow the same rollouts (made once) and differ only in
//     their weights.
//  6. After step K, per filter (normalised weights w; state coordinates x, y in m, yaw in rad):
//     MSE = sum_i w_i ||(x_i - x, y_i - y, s wrap(yaw_i - yaw))||^2, m^2, against the true final
//       pose (x, y, yaw), s = yaw_scale m/rad (default half the box's longest side,
//       docs/design.md's entropy coordinates), wrap to (-pi, pi]; the prior's MSE is the same
//       formula for the initial belief against the true initial pose;
//     AP = #{i : w_i >= ap_threshold_factor / N} / N: the share of active particles, at its own
//       threshold (default 0.1 / N, a weight not close to zero);
//     AP floor = #{i : w_i >= weight_floor_factor / N} / N: the same at the resampling trigger's
//       floor, where smooth_resampled is active by construction after each resampling step (up to
//       the renormalisation of the particles a contact-aware step kept);
//     AP uniform = #{i : w_i >= 1 / N} / N (to within 1e-9 relative, so that equal weights all
//       count): the share at least as heavy as a uniform weight, a stricter sign of diversity;
//     ESS / N, ESS = 1 / sum_i w_i^2, in [1 / N, 1].
//     The truth's displacement: the xy distance (m) and |wrap(yaw change)| (rad) of the true box
//     between t_0 and t_K.
//  Over the valid runs (summarise): mean and sample standard deviation of each; the ratio
//  mse_over_prior = mean MSE / mean prior MSE over the same runs (below 1: the filter ends
//  nearer the final truth than the initial belief was to the initial truth); the truth's
//  displacement as mean, median and 95th percentile (linear interpolation between order
//  statistics).
//
// Lazy prediction (PredictMode::lazy, default). Each period the probe is first rolled out alone
// (the box parked 50 m away) from the measured state; a particle whose box moves gets full
// physics; a box at rest can be touched between
// physics steps j and j + 1 only if min(d_j, d_(j+1)) < |p_(j+1) - p_j| + near_contact_margin
// (d the probe-only distance to the particle's box, p the probe-only probe centre). A particle
// with no such step keeps its pose and gets d at t_k from the probe-only rollout (the probe moves
// exactly as it would with a box it does not touch); the others get full physics. Naive mode rolls
// every particle out with full physics (the reference).
//
// Errors: InputError for an invalid configuration, SceneError if the scene's box or probe is not
// posed as scenes/planar_box.xml poses them (box geom at its body's origin, identity body and geom
// orientations, probe and box slides along world x and y), MujocoError if MuJoCo raises an error.
// A ground truth rollout that hits a MuJoCo warning makes its run invalid (reported, left out of
// the statistics); never prints, never exits.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string_view>
#include <vector>

#include "tbe/engine/filter/particle_filter.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/kernels/likelihood.hpp"

namespace tbe {

enum class AblationVariant : std::uint8_t { binary = 0, smooth = 1, smooth_resampled = 2 };
inline constexpr std::size_t kAblationVariants = 3;
inline constexpr std::array<AblationVariant, kAblationVariants> kAllAblationVariants = {
    AblationVariant::binary, AblationVariant::smooth, AblationVariant::smooth_resampled};

// "binary", "smooth", "smooth_resampled".
std::string_view to_string(AblationVariant v) noexcept;

struct FilterAblationConfig {
  std::size_t runs = 10000;
  std::size_t particles = 15;  // N
  std::uint64_t seed = 1;

  // Timing, s. period must be a whole number of both physics steps; K = duration / period
  // (rounded down) >= 1.
  double duration = 1.5;           // length of the sweep
  double period = 0.05;            // measurement period
  double filter_timestep = 0.005;  // physics step of the filters' model, in (0, 0.02]
  double truth_timestep = 0.0;     // physics step of the ground truth, in (0, 0.02]; 0 = scene's

  // The run distribution (see the header comment), m and rad.
  double truth_sigma_pos = 0.02;
  double truth_sigma_yaw = 0.3;
  double belief_sigma_pos = 0.03;
  double belief_sigma_yaw = 0.3;
  double sweep_before = 0.15;
  double sweep_after = 0.05;
  double sweep_offset = 0.03;

  // The truth's contact sensor (header comment, step 4), N and s.
  double force_threshold = 0.5;  // z_k = [sensed force + noise > force_threshold], > 0
  double force_noise = 0.15;     // standard deviation of the additive noise, >= 0
  double force_lag = 0.02;       // time constant of the low-pass, >= 0 (0 = no lag)
  bool guarded_stop = true;      // hold the servo target from the first z_k = 1 on

  kernels::ContactModelParams contact{};  // the filters' models: alpha_tp 0.5, alpha_fp 0.1,
                                          // gamma 1000 /m

  // Resampling of smooth_resampled, triggered by a weight below weight_floor_factor / N (the
  // paper's floor, kPaperWeightFloorFactor); contact_samples 0 = N.
  ResampleConfig resample{kPaperWeightFloorFactor, 0, {0.01, 0.01, 0.1}, {0.002, 0.002, 0.02}};
  // A particle is active (the paper's "weights that are not close to zero") when its normalised
  // weight is at least ap_threshold_factor / N; in (0, 1]. Its own threshold, not the resampling
  // trigger's, so that the resampled filter's AP is measured, not implied.
  double ap_threshold_factor = 0.1;
  double yaw_scale = 0.0;  // m/rad in the MSE; 0 = half the box's longest side

  PredictMode mode = PredictMode::lazy;
  double near_contact_margin = 0.002;  // m, lazy mode

  // Runs 0 .. record_runs - 1 also keep a trace (FilterAblationResult::traces) for figures.
  std::size_t record_runs = 0;
  // Runs per batch between progress reports (the pool parallelises within a batch).
  std::size_t batch_runs = 200;
};

// One filter's state after the last step of one run.
struct AblationOutcome {
  double mse = 0.0;         // m^2, weighted MSE (header comment)
  double ap = 0.0;          // in [0, 1], share with w_i >= ap_threshold_factor / N (active)
  double ap_floor = 0.0;    // in [0, 1], share with w_i >= weight_floor_factor / N (the trigger's)
  double ap_uniform = 0.0;  // in [0, 1], share with w_i >= 1 / N
  double ess_over_n = 0.0;  // in [1 / N, 1]
  std::uint32_t resample_systematic = 0;  // smooth_resampled: systematic resampling steps
  std::uint32_t resample_contact = 0;     // smooth_resampled: contact-aware resampling steps
  std::uint32_t dropped = 0;              // particle rollouts that diverged (weight set to 0)
};

struct AblationRun {
  bool valid = false;               // the ground truth rolled out without a MuJoCo warning
  std::uint32_t contact_steps = 0;  // measurement times with a true contact (c_k = 1)
  std::uint32_t positives = 0;      // measurements z_k = 1
  std::uint32_t stop_step = 0;      // k of the guarded stop (the first z_k = 1); 0 = none
  double truth_shift_xy = 0.0;      // m, xy distance of the true box between t_0 and t_K
  double truth_shift_yaw = 0.0;     // rad, |wrap(yaw(t_K) - yaw(t_0))| of the true box
  std::uint64_t physics_steps = 0;  // physics steps simulated in this run (truth included)
  double initial_mse = 0.0;  // m^2, the initial belief against the initial truth (same formula)
  std::array<AblationOutcome, kAblationVariants> outcome{};  // by AblationVariant
};

// The details of one run, for figures. Poses are (x, y, yaw) in m, m, rad, world frame.
struct AblationTrace {
  std::array<double, 3> truth_start{};
  std::array<double, 3> truth_end{};
  std::array<double, 3> estimate{};
  std::array<double, 2> sweep_start{};  // servo target at t = 0, m
  std::array<double, 2> sweep_end{};    // at t = duration
  std::vector<double> probe;            // (K + 1 x 2) measured probe centre at t_0 .. t_K
  std::vector<std::uint8_t> contact;    // (K) c_k
  std::vector<std::uint8_t> z;          // (K) z_k
  // The truth's sensor, by truth physics step j = 0 .. K S - 1 (S truth steps per period; step j
  // runs from j dt to (j + 1) dt): the probe-box normal force F of that step, N, and the servo
  // target applied in it (x, y), m. sensed is the low-passed force at t_k, before the noise, N.
  std::vector<double> force;    // (K S)
  std::vector<double> target;   // (K S x 2)
  std::vector<double> sensed;   // (K)
  std::vector<double> initial;  // (N x 4) x, y, yaw, weight of the initial belief
  std::array<std::vector<double>, kAblationVariants> final;  // (N x 4) each, after step K
};

// Mean and sample standard deviation (n - 1) over the valid runs.
struct AblationStats {
  std::size_t count = 0;
  double mse_mean = 0.0;  // m^2
  double mse_std = 0.0;
  double prior_mse_mean = 0.0;  // m^2, AblationRun::initial_mse over the same runs
  double mse_over_prior = 0.0;  // mse_mean / prior_mse_mean (NaN when that is 0)
  double ap_mean = 0.0;
  double ap_std = 0.0;
  double ap_floor_mean = 0.0;
  double ap_floor_std = 0.0;
  double ap_uniform_mean = 0.0;
  double ap_uniform_std = 0.0;
  double ess_over_n_mean = 0.0;
  double ess_over_n_std = 0.0;
};

// How far the true box moved between t_0 and t_K over the valid runs.
struct AblationDisplacement {
  double xy_mean = 0.0;  // m
  double xy_median = 0.0;
  double xy_p95 = 0.0;
  double yaw_mean = 0.0;  // rad
  double yaw_median = 0.0;
  double yaw_p95 = 0.0;
};

struct FilterAblationResult {
  FilterAblationConfig config;    // as run: truth_timestep, yaw_scale and the derived values filled
  std::size_t steps = 0;          // K
  std::size_t threads = 0;        // pool slots used
  double active_threshold = 0.0;  // ap_threshold_factor / N
  double trigger_threshold = 0.0;     // weight_floor_factor / N
  std::vector<AblationRun> runs;      // (runs) by run index
  std::vector<AblationTrace> traces;  // (min(record_runs, runs)) by run index
  std::array<AblationStats, kAblationVariants> stats{};
  std::size_t valid_runs = 0;
  std::size_t contact_runs = 0;   // valid runs with at least one true contact
  std::size_t stopped_runs = 0;   // valid runs in which the guarded stop held the target
  double initial_mse_mean = 0.0;  // m^2, mean of AblationRun::initial_mse over the valid runs
  AblationDisplacement displacement;
  std::uint64_t physics_steps = 0;
};

// Called on the calling thread after each batch: runs done so far, total.
using AblationProgress = std::function<void(std::size_t done, std::size_t total)>;

// Runs the experiment on `threads` workers (0 = all cores; a tbe::RolloutPool over the filter's
// model). Throws as described in the header comment.
FilterAblationResult run_filter_ablation(const PlanarScene& scene, const FilterAblationConfig& cfg,
                                         int threads = 0, const AblationProgress& progress = {});

// Statistics of one variant over the valid runs (only those with a true contact if contact_only).
AblationStats summarise(const std::vector<AblationRun>& runs, AblationVariant v,
                        bool contact_only = false);

// The truth's displacement over the valid runs.
AblationDisplacement summarise_displacement(const std::vector<AblationRun>& runs);

}  // namespace tbe
