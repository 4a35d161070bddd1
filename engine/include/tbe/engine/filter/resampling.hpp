// Weighting and resampling a particle belief (paper, Appendix C). MuJoCo-free: the Panda filter
// and the planar Table II world use the same pieces.
//
// Dropped particles. A particle whose likelihood is NaN or +inf gets log-weight -inf (weight
// 0): it is dropped, never scored as if it were real, and is the first to be replaced by
// resampling (its weight is below any floor). If every particle is dropped the update carries
// no usable information and leaves the weights as they were (reported as `all_rejected`).
//
// Randomness only through tbe::Rng: the caller passes the stream of one filter iteration (e.g.
// Rng(seed).split(iteration)); the pieces split it by purpose (RngPurpose::resample for ancestor
// draws, RngPurpose::resample_noise for noise) and by sample index, so results do not depend on
// the thread count.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/rng.hpp"

namespace tbe {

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

// The low-weight floor of "the paper's filter" wherever tbe runs it
// (tools/configs/paper_filter.yaml for Table I, the Table II ablation's default): the paper states
// no value; a particle a thousand times less likely than the average is "low" (tbe's own filter
// uses 0.1, ResampleConfig).
inline constexpr double kPaperWeightFloorFactor = 1e-3;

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

// ParticleFilter only: which positive readings of a motion count as its contact for resampling.
enum class ContactTrigger : std::uint8_t {
  // The motion's last reading z_K alone (the robot stops at a contact, so a motion that touched
  // the box mostly ends in one); scored at the robot's configuration at the end of the motion.
  last,
  // Any reading: a positive reading mid-motion (a graze the early stop did not end) triggers too,
  // scored at the arm-only configuration of the last positive reading, with the readings before
  // it for the sequence score (the later ones are left out: the box may have moved).
  any,
};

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
  // contact then always triggers resampling. 0: the paper's floor rule alone. At the paper's
  // rates a contact carries only alpha_tp / alpha_fp = 5 times more likelihood near the hand than
  // far from it, so on a particle set with none near the contact no weight falls below the floor,
  // and the set would never move onto the contact (particle starvation, Appendix C).
  double contact_replace_share = 0.5;
  // Score the contact-aware candidates against every measurement of the motion (distances along
  // the arm-only rollout, where the box rests: exact up to the first touch; the last measurement
  // at the robot's final configuration), not only the last: a candidate the hand would have
  // touched earlier, while the robot measured no contact, scores low. false: the paper's score,
  // the last measurement alone.
  bool score_sequence = true;
  // Which readings make a motion a contact for the two rules above (ContactTrigger).
  ContactTrigger contact_trigger = ContactTrigger::last;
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
  // they spread copies apart. 0: no moves (the paper). Measured effects of the sweep count
  // are in docs/results.md; many sweeps keep the belief as wide as the weak sensor leaves it.
  std::size_t move_steps = 2;
  double move_scale = 0.5;
  std::size_t move_history = 32;
};

}  // namespace tbe
