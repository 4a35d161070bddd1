#include "tbe/engine/particle_filter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

#include "tbe/engine/errors.hpp"
#include "tbe/kernels/box_distance.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tbe {
namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

kernels::BoxPoses box_poses(const Belief& b) {
  return {b.x, b.y, b.z, b.qw, b.qx, b.qy, b.qz};
}

// Cumulative normalised weights, (N).
std::vector<double> cumulative_weights(const Belief& b) {
  std::vector<double> c = b.weights();
  std::partial_sum(c.begin(), c.end(), c.begin());
  return c;
}

// The first index whose cumulative weight exceeds u, never an index of zero weight.
std::size_t draw_index(const std::vector<double>& cum, std::size_t last_positive, double u) {
  const auto it = std::upper_bound(cum.begin(), cum.end(), u);
  const auto i = static_cast<std::size_t>(it - cum.begin());
  return std::min(i, last_positive);
}

std::size_t last_positive_index(const std::vector<double>& cum) {
  std::size_t last = 0;
  for (std::size_t i = 1; i < cum.size(); ++i) {
    if (cum[i] > cum[i - 1]) last = i;
  }
  return last;
}

// Gaussian noise in x, y and yaw about world z; always three draws so the stream use is fixed.
Pose perturbed(Pose p, const PoseNoise& n, Rng r) {
  const double ex = r.normal(), ey = r.normal(), eyaw = r.normal();
  p.pos[0] += n.x * ex;
  p.pos[1] += n.y * ey;
  if (n.yaw != 0.0) p.quat = with_yaw(n.yaw * eyaw, p.quat);
  return p;
}

// The weighted standard deviations of x, y and yaw (about the weighted circular mean yaw), for
// normalised weights w.
PoseNoise weighted_spread(const Belief& b, std::span<const double> w) {
  const Pose mean = b.weighted_mean();
  const double mean_yaw = yaw_of(mean.quat);
  double vx = 0, vy = 0, vyaw = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const double dyaw = std::remainder(b.yaw(i) - mean_yaw, 2.0 * std::numbers::pi);
    vx += w[i] * (b.x[i] - mean.pos[0]) * (b.x[i] - mean.pos[0]);
    vy += w[i] * (b.y[i] - mean.pos[1]) * (b.y[i] - mean.pos[1]);
    vyaw += w[i] * dyaw * dyaw;
  }
  return {std::sqrt(vx), std::sqrt(vy), std::sqrt(vyaw)};
}

using detail::ReadingFactor;

// A motion's likelihood factors, as MeasurementConfig::grouping says.
void reading_factors(ReadingGrouping grouping, std::span<const std::uint8_t> z,
                     bool contact_follows, std::vector<ReadingFactor>& out) {
  out.clear();
  for (std::size_t j = 0; j < z.size(); ++j) {
    const bool contact = z[j] != 0;
    if (grouping == ReadingGrouping::each || contact) {
      out.push_back({contact, j, j});
      continue;
    }
    std::size_t last = j;  // the run of no-contact readings j..last
    while (last + 1 < z.size() && z[last + 1] == 0) ++last;
    const bool followed = last + 1 < z.size() || contact_follows;
    if (followed && last == j) {  // only the reading the touch's lag may explain
      continue;
    }
    out.push_back({false, j, followed ? last - 1 : last});
    j = last;
  }
}

// Adds the log-likelihood of the readings z to out (n = out.size() particles); row(j) gives the
// n distances at reading j (a span valid until the next call). Scratch: factors, run_min.
template <class Row>
void accumulate_readings(const MeasurementConfig& cfg, std::span<const std::uint8_t> z,
                         bool contact_follows, Row&& row, std::vector<ReadingFactor>& factors,
                         std::vector<double>& run_min, std::span<double> out) {
  reading_factors(cfg.grouping, z, contact_follows, factors);
  for (const ReadingFactor& f : factors) {
    std::span<const double> d = row(f.first);
    if (f.last > f.first) {
      run_min.assign(d.begin(), d.end());
      for (std::size_t j = f.first + 1; j <= f.last; ++j) {
        d = row(j);
        for (std::size_t i = 0; i < d.size(); ++i) {
          if (std::isnan(d[i]) || d[i] < run_min[i]) run_min[i] = d[i];  // NaN sticks
        }
      }
      d = run_min;
    }
    kernels::accumulate_contact_log_likelihood(cfg.model, cfg.params, f.contact, d, out);
  }
}

bool is_zero(const PoseNoise& n) {
  return n.x == 0.0 && n.y == 0.0 && n.yaw == 0.0;
}

void validate_noise(const PoseNoise& n, const char* what) {
  for (double s : {n.x, n.y, n.yaw}) {
    if (!std::isfinite(s) || s < 0) {
      throw InputError(std::string(what) + ": noise std devs must be finite and >= 0");
    }
  }
}

}  // namespace

// ------------------------------------------------------------------------------------------------

void sequence_log_likelihood(const MeasurementConfig& cfg, std::span<const std::uint8_t> z,
                             std::span<const double> distance, std::span<double> log_lik,
                             bool contact_follows) {
  const std::size_t n = log_lik.size();
  const std::size_t k = z.size();
  if (distance.size() != k * n) {
    throw InputError("sequence_log_likelihood: distance must hold K x N values");
  }
  std::fill(log_lik.begin(), log_lik.end(), 0.0);
  std::vector<ReadingFactor> factors;
  std::vector<double> run_min;
  accumulate_readings(
      cfg, z, contact_follows, [&](std::size_t j) { return distance.subspan(j * n, n); }, factors,
      run_min, log_lik);
  for (double& l : log_lik) {
    if (std::isnan(l)) l = kNegInf;
  }
}

WeightUpdate update_weights(Belief& b, std::span<const double> log_lik) {
  const std::size_t n = b.size();
  if (n == 0) throw InputError("update_weights: the belief is empty");
  if (log_lik.size() != n)
    throw InputError("update_weights: log_lik must hold one value per particle");
  WeightUpdate r;
  b.normalise();
  r.ess_before = b.effective_sample_size();
  std::vector<double> next(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double l = log_lik[i];
    if (!std::isfinite(l)) ++r.dropped;
    // A likelihood is at most 1 in linear space; +inf and NaN are failures, not certainty.
    next[i] = std::isfinite(l) ? b.log_w[i] + l : kNegInf;
  }
  if (kernels::log_sum_exp(next) == kNegInf) {
    r.all_rejected = true;
  } else {
    std::copy(next.begin(), next.end(), b.log_w.begin());
    b.normalise();
  }
  r.ess_after = b.effective_sample_size();
  return r;
}

bool needs_resampling(const Belief& b, double weight_floor_factor) {
  if (b.size() == 0) return false;
  const double floor = weight_floor_factor / static_cast<double>(b.size());
  for (double w : b.weights()) {
    if (w < floor) return true;
  }
  return false;
}

void systematic_resample(Belief& b, const Rng& rng, const PoseNoise& jitter) {
  const std::size_t n = b.size();
  if (n == 0) throw InputError("systematic_resample: the belief is empty");
  validate_noise(jitter, "systematic_resample");
  const std::vector<double> cum = cumulative_weights(b);
  const std::size_t last = last_positive_index(cum);
  const double step = 1.0 / static_cast<double>(n);
  Rng offset = rng.split(RngPurpose::resample);
  const double u0 = offset.uniform() * step;
  const Rng noise = rng.split(RngPurpose::resample_noise);
  const bool jittered = !is_zero(jitter);

  Belief out(n);
  std::size_t a = 0;
  std::size_t prev = n;  // no ancestor yet
  for (std::size_t i = 0; i < n; ++i) {
    const double u = u0 + static_cast<double>(i) * step;
    while (a < last && cum[a] <= u) ++a;
    Pose p = b.pose(a);
    if (jittered && a == prev) p = perturbed(p, jitter, noise.split(i));
    out.set_pose(i, p);
    prev = a;
  }
  // Belief(n) holds uniform log-weights.
  b = std::move(out);
}

ContactResampleReport contact_aware_resample(Belief& b, const ScoreFn& score, std::size_t M,
                                             const PoseNoise& noise, const Rng& rng,
                                             double weight_floor_factor, std::size_t min_replaced) {
  const std::size_t n = b.size();
  if (n == 0) throw InputError("contact_aware_resample: the belief is empty");
  if (M == 0) throw InputError("contact_aware_resample: M must be >= 1");
  if (!score) throw InputError("contact_aware_resample: no score function");
  validate_noise(noise, "contact_aware_resample");
  ContactResampleReport r;
  r.samples = M;

  b.normalise();
  const std::vector<double> cum = cumulative_weights(b);
  const std::size_t last = last_positive_index(cum);
  const Rng ancestors = rng.split(RngPurpose::resample);
  const Rng noises = rng.split(RngPurpose::resample_noise);
  Belief candidates(M);
  for (std::size_t m = 0; m < M; ++m) {
    Rng ra = ancestors.split(m);
    const std::size_t a = draw_index(cum, last, ra.uniform());
    candidates.set_pose(m, perturbed(b.pose(a), noise, noises.split(m)));
  }
  std::vector<double> scores(M, kNegInf);
  score(candidates, scores);
  for (double& s : scores) {
    if (!std::isfinite(s)) s = kNegInf;
  }
  std::vector<std::size_t> best(M);
  std::iota(best.begin(), best.end(), std::size_t{0});
  std::stable_sort(best.begin(), best.end(),
                   [&](std::size_t i, std::size_t j) { return scores[i] > scores[j]; });

  const double floor = weight_floor_factor / static_cast<double>(n);
  const std::vector<double> w = b.weights();
  std::vector<std::size_t> low(n);
  std::iota(low.begin(), low.end(), std::size_t{0});
  std::stable_sort(low.begin(), low.end(),
                   [&](std::size_t i, std::size_t j) { return w[i] < w[j]; });
  const auto below = static_cast<std::size_t>(
      std::count_if(w.begin(), w.end(), [&](double v) { return v < floor; }));
  low.resize(std::min(n, std::max(below, min_replaced)));

  const double uniform = -std::log(static_cast<double>(n));
  r.replaced = std::min(M, low.size());
  for (std::size_t k = 0; k < r.replaced; ++k) {
    b.set_pose(low[k], candidates.pose(best[k]));
    b.log_w[low[k]] = uniform;
  }
  b.normalise();
  return r;
}

// ------------------------------------------------------------------------------------------------

ParticleFilter::ParticleFilter(const PandaScene& scene, RolloutPool& pool, ParticleFilterConfig cfg)
    : cfg_(std::move(cfg)), rollouts_(scene, pool) {
  if (cfg_.measurement.period_steps == 0) {
    throw InputError("ParticleFilter: the measurement period must be >= 1 step");
  }
  try {
    kernels::validate(cfg_.measurement.params);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("ParticleFilter: ") + e.what());
  }
  if (!(cfg_.near_contact_margin > 0) || !std::isfinite(cfg_.near_contact_margin)) {
    throw InputError("ParticleFilter: near_contact_margin must be finite and > 0");
  }
  if (!(cfg_.resample.weight_floor_factor >= 0) ||
      !std::isfinite(cfg_.resample.weight_floor_factor)) {
    throw InputError("ParticleFilter: weight_floor_factor must be finite and >= 0");
  }
  validate_noise(cfg_.resample.contact_noise, "ParticleFilter");
  validate_noise(cfg_.resample.systematic_jitter, "ParticleFilter");
  if (!(cfg_.resample.move_scale >= 0) || !std::isfinite(cfg_.resample.move_scale)) {
    throw InputError("ParticleFilter: move_scale must be finite and >= 0");
  }
  if (cfg_.resample.move_steps > 0 && cfg_.resample.move_history == 0) {
    throw InputError("ParticleFilter: move_history must be >= 1 when move_steps > 0");
  }
  if (!(cfg_.resample.contact_replace_share >= 0 && cfg_.resample.contact_replace_share <= 1)) {
    throw InputError("ParticleFilter: contact_replace_share must be in [0, 1]");
  }
  last_prims_.resize(rollouts_.primitive_count());
}

PredictReport ParticleFilter::predict(Belief& b, const ExecutedMotion& motion,
                                      ArmOnlyHint arm_only) {
  const std::size_t n = b.size();
  const std::size_t period = cfg_.measurement.period_steps;
  const std::size_t steps = motion.commands.steps();
  if (n == 0) throw InputError("ParticleFilter::predict: the belief is empty");
  if (steps == 0) throw InputError("ParticleFilter::predict: no executed commands");
  if (motion.z.size() != steps / period) {
    throw InputError("ParticleFilter::predict: z must hold one measurement per period (" +
                     std::to_string(steps / period) + ")");
  }
  const std::size_t n_samples = sample_count(steps, period);
  PredictReport report;
  PandaRolloutOptions opt;
  opt.sample_every = period;
  opt.steps = steps;
  opt.gains = cfg_.gains;
  opt.stop_force = cfg_.stop_force;
  stopped_early_.assign(n, 0);
  shift_.assign(n, 0.0);

  particles_ = n;
  samples_ = n_samples;
  dist_.assign(n_samples * n, kNaN);
  status_.assign(n, RolloutStatus{});
  specs_.clear();
  spec_particle_.clear();
  spec_sample_.clear();

  // The arm alone: needed by the lazy mode and for the last robot configuration.
  const ArmOnlyBuffers* arm = &arm_;
  std::size_t ai = 0;
  if (arm_only.buffers) {
    const ArmOnlyBuffers& h = *arm_only.buffers;
    if (arm_only.index >= h.batch || h.samples < n_samples ||
        h.primitives != rollouts_.primitive_count()) {
      throw InputError("ParticleFilter::predict: the arm-only hint does not fit the motion");
    }
    if (h.status[arm_only.index].valid()) {
      arm = &h;
      ai = arm_only.index;
    }
  }
  if (arm == &arm_) {
    const ArmOnlySpec arm_spec{&motion.commands, 0, motion.start};
    rollouts_.run_arm_only({&arm_spec, 1}, opt, arm_);
    report.physics_steps = arm_.status[0].end_step;
  }
  const bool arm_valid = arm->status[ai].valid();
  have_arm_end_ = arm_valid;
  if (arm_valid) {
    // The configuration at the end of the motion (a hint's last sample within it otherwise).
    const auto end = arm == &arm_ ? std::span<const kernels::Primitive>(arm_.final_primitive)
                                  : arm->primitives_at(ai, n_samples - 1);
    arm_end_.assign(end.begin(), end.end());
    arm_path_.clear();
    for (std::size_t s = 0; s < n_samples; ++s) {
      const auto p = arm->primitives_at(ai, s);
      arm_path_.insert(arm_path_.end(), p.begin(), p.end());
    }
  }
  bool lazy = cfg_.mode == PredictMode::lazy;
  if (lazy && !arm_valid) {
    report.arm_only_failed = true;
    lazy = false;
  }

  // A particle with a non-finite pose cannot be rolled out: it is invalid from the start.
  auto finite_pose = [&](std::size_t i) {
    return std::isfinite(b.x[i]) && std::isfinite(b.y[i]) && std::isfinite(b.z[i]) &&
           std::isfinite(b.qw[i]) && std::isfinite(b.qx[i]) && std::isfinite(b.qy[i]) &&
           std::isfinite(b.qz[i]);
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite_pose(i)) {
      status_[i] = {RolloutFailure::non_finite_state, 0};
      ++report.invalid;
    }
  }

  if (lazy) {
    const std::array<double, 3> half = rollouts_.index().box_half_size;
    column_.resize(n);
    for (std::size_t s = 0; s < n_samples; ++s) {
      kernels::box_distance(arm->primitives_at(ai, s), half, box_poses(b), column_);
      std::copy(column_.begin(), column_.end(), dist_.begin() + static_cast<long>(s * n));
    }
    sweep_.resize(n_samples - 1);
    PandaRollouts::primitive_sweep(*arm, ai, sweep_);
    const double margin = cfg_.near_contact_margin;
    for (std::size_t i = 0; i < n; ++i) {
      if (!status_[i].valid()) continue;
      const TouchWindow w = touch_window(dist_.data() + i, n, sweep_, margin);
      if (!w.any) continue;  // never near: the box rests, the kernel distances stand
      PandaRolloutSpec spec{&motion.commands, w.first * period, arm->robot_state_at(ai, w.first),
                            b.pose(i)};
      // Past the last interval that may hold a touch, an untouched box stays at rest.
      spec.stop_if_untouched_at = std::min(steps, (w.last + 1) * period);
      specs_.push_back(spec);
      spec_particle_.push_back(i);
      spec_sample_.push_back(w.first);
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      if (!status_[i].valid()) continue;
      specs_.push_back({&motion.commands, 0, motion.start, b.pose(i)});
      spec_particle_.push_back(i);
      spec_sample_.push_back(0);
    }
  }

  rollouts_.run(specs_, opt, full_);
  report.full_physics = specs_.size();
  for (std::size_t q = 0; q < specs_.size(); ++q) {
    const std::size_t i = spec_particle_[q];
    const RolloutStatus& st = full_.status[q];
    status_[i] = st;
    report.physics_steps += st.end_step - specs_[q].start_step;
    if (!st.valid()) {
      ++report.invalid;
      continue;
    }
    // The samples this rollout wrote: from its start to its (possibly early) end.
    // A touched rollout that stopped early hit the early-stop force: it filled every later
    // sample with the state where the robot stopped.
    const bool force_stopped = st.touched && st.end_step < steps;
    if (force_stopped && st.end_step + period < steps) stopped_early_[i] = 1;
    const std::size_t s_end =
        force_stopped ? n_samples - 1
                      : std::min(n_samples - 1, static_cast<std::size_t>(st.end_step) / period);
    for (std::size_t s = spec_sample_[q]; s <= s_end; ++s)
      dist_[s * n + i] = full_.distance_at(q, s);
    if (st.touched) ++report.touched;
    // Lazy mode: an untouched box is at rest at its pose (its ~0.2 mm settling is ignored).
    if (!st.touched && lazy) continue;
    const double* f = full_.final_box_pose.data() + q * kPoseSize;
    const Pose before = b.pose(i);
    const Pose after{{f[0], f[1], f[2]}, {f[3], f[4], f[5], f[6]}};
    if (after.pos != before.pos || after.quat != before.quat) ++report.moved;
    shift_[i] = std::hypot(after.pos[0] - before.pos[0], after.pos[1] - before.pos[1]);
    b.set_pose(i, after);
  }
  // An invalid particle has no distances: its likelihood will be -inf (dropped).
  for (std::size_t i = 0; i < n; ++i) {
    if (status_[i].valid()) continue;
    for (std::size_t s = 0; s < n_samples; ++s) dist_[s * n + i] = kNaN;
  }
  return report;
}

WeightUpdate ParticleFilter::update(Belief& b, const ExecutedMotion& motion) {
  const std::size_t n = b.size();
  if (n == 0 || n != particles_ || samples_ == 0) {
    throw InputError("ParticleFilter::update: call predict() on this belief first");
  }
  const std::size_t k = samples_ - 1;
  if (motion.z.size() != k) throw InputError("ParticleFilter::update: z does not match predict()");
  log_lik_.resize(n);
  sequence_log_likelihood(cfg_.measurement, motion.z,
                          std::span<const double>(dist_).subspan(n, k * n), log_lik_);
  if (cfg_.early_stop_penalty > 0 && stopped_early_.size() == n) {
    const double penalty = std::log(cfg_.early_stop_penalty);
    for (std::size_t i = 0; i < n; ++i) {
      if (stopped_early_[i]) log_lik_[i] += penalty;
    }
  }
  return update_weights(b, log_lik_);
}

ResampleReport ParticleFilter::resample(Belief& b, const ExecutedMotion& motion,
                                        const Rng& iteration_rng) {
  ResampleReport r;
  if (b.size() == 0) throw InputError("ParticleFilter::resample: the belief is empty");
  b.normalise();
  r.ess_before = b.effective_sample_size();
  const ResampleConfig& rc = cfg_.resample;
  const bool contact = !motion.z.empty() && motion.z.back() != 0;
  const auto min_replaced = static_cast<std::size_t>(
      contact ? std::lround(rc.contact_replace_share * static_cast<double>(b.size())) : 0);
  if (min_replaced == 0 && !needs_resampling(b, rc.weight_floor_factor)) {
    r.ess_after = r.ess_before;
    return r;
  }
  bool have_config = false;
  if (contact) {
    if (motion.end) {
      rollouts_.primitives_for_state(*motion.end, last_prims_);
      have_config = true;
    } else if (have_arm_end_) {
      std::copy(arm_end_.begin(), arm_end_.end(), last_prims_.begin());
      have_config = true;
    }
  }
  if (contact && have_config) {
    const std::array<double, 3> half = rollouts_.index().box_half_size;
    const kernels::ContactModelParams params = cfg_.measurement.params;
    MeasurementConfig smooth = cfg_.measurement;  // the score's model, whatever the update's
    smooth.model = kernels::ContactModel::smooth;
    const std::size_t P = rollouts_.primitive_count();
    const bool sequence =
        rc.score_sequence && have_arm_end_ && arm_path_.size() == (motion.z.size() + 1) * P;
    const ScoreFn score = [&](const Belief& c, std::span<double> out) {
      score_dist_.resize(c.size());
      kernels::box_distance(last_prims_, half, box_poses(c), score_dist_);
      kernels::contact_log_likelihood(kernels::ContactModel::smooth, params, true, score_dist_,
                                      out);
      if (!sequence) return;
      // Measurements 1..K-1 along the arm-only path (sample j is measurement j), as
      // log-likelihood ratios against a box far from the robot (log P(z_j | d_j) -
      // log P(z_j | inf): 0 where the hand passed far from the candidate), for the candidates
      // that explain the contact at all (within 5 / gamma of the hand at the end: P(z = 1)
      // above alpha_fp + 0.7 % of alpha_tp - alpha_fp). The others keep their low
      // last-measurement score. The ratio ranks as the full sequence likelihood does.
      near_.clear();
      const double reach = 5.0 / std::max(params.gamma, 1e-9);
      for (std::size_t m = 0; m < c.size(); ++m) {
        if (score_dist_[m] < reach) near_.push_back(m);
      }
      if (near_.empty()) return;
      near_belief_.resize(near_.size());
      for (std::size_t k = 0; k < near_.size(); ++k) near_belief_.set_pose(k, c.pose(near_[k]));
      near_score_.assign(near_.size(), 0.0);
      score_dist_.resize(near_.size());
      // Minus the same readings' log-likelihood with the box far from the hand.
      double far_log_lik = 0;
      const auto add = [&](std::span<const std::uint8_t> z, const kernels::Primitive* path,
                           bool contact_follows) {
        const auto row = [&](std::size_t j) {
          kernels::box_distance({path + j * P, P}, half, box_poses(near_belief_), score_dist_);
          return std::span<const double>(score_dist_);
        };
        accumulate_readings(smooth, z, contact_follows, row, factors_, run_min_, near_score_);
        for (const ReadingFactor& f : factors_) {
          far_log_lik += f.contact ? std::log(params.alpha_fp) : std::log1p(-params.alpha_fp);
        }
      };
      // This motion's readings 1..K-1; reading K, a contact, is the score above.
      add(std::span<const std::uint8_t>(motion.z).first(motion.z.size() - 1), arm_path_.data() + P,
          true);
      // Earlier motions (the last score_history of them), the same way, with each candidate's
      // box where it is now.
      const std::size_t first = history_.size() - std::min(history_.size(), rc.score_history);
      for (std::size_t h = first; h < history_.size(); ++h) {
        add(history_[h].z, history_[h].path.data(), false);
      }
      for (std::size_t k = 0; k < near_.size(); ++k) out[near_[k]] += near_score_[k] - far_log_lik;
    };
    const std::size_t M = rc.contact_samples ? rc.contact_samples : b.size();
    const ContactResampleReport cr = contact_aware_resample(
        b, score, M, rc.contact_noise, iteration_rng, rc.weight_floor_factor, min_replaced);
    r.kind = ResampleKind::contact_aware;
    r.replaced = cr.replaced;
  } else {
    systematic_resample(b, iteration_rng, rc.systematic_jitter);
    r.kind = ResampleKind::systematic;
    r.replaced = b.size();
  }
  r.ess_after = b.effective_sample_size();
  return r;
}

FilterReport ParticleFilter::step(Belief& b, const ExecutedMotion& motion, const Rng& iteration_rng,
                                  ArmOnlyHint arm_only) {
  FilterReport r;
  r.predict = predict(b, motion, arm_only);
  r.update = update(b, motion);
  // Whether this motion pushed the boxes of most of the weight, on the weights after the update:
  // then the earlier motions and the prior no longer describe where the boxes are, and the
  // moves' target starts again from the belief as it is now.
  double pushed = 0;
  for (std::size_t i = 0; i < b.size() && i < shift_.size(); ++i) {
    if (shift_[i] > 0.005) pushed += std::exp(b.log_w[i]);
  }
  if (pushed > 0.5) {
    history_.clear();
    prior_.reset();
    if (cfg_.resample.move_steps > 0) set_anchor(b);
  }
  if (cfg_.resample_enabled) {
    r.resample = resample(b, motion, iteration_rng);
  } else {
    r.resample.ess_before = r.resample.ess_after = b.effective_sample_size();
  }
  record_motion(motion);
  if (cfg_.resample_enabled) {
    const auto [proposed, accepted] = move(b, iteration_rng.split(RngPurpose::move));
    r.resample.moves_proposed = proposed;
    r.resample.moves_accepted = accepted;
  }
  return r;
}

void ParticleFilter::set_prior(const PriorConfig& prior) {
  if (!(prior.sigma_pos > 0) || !(prior.sigma_yaw > 0) || !std::isfinite(prior.sigma_pos) ||
      !std::isfinite(prior.sigma_yaw)) {
    throw InputError("ParticleFilter::set_prior: standard deviations must be finite and > 0");
  }
  prior_ = prior;
  anchor_.resize(0);
}

void ParticleFilter::set_anchor(const Belief& b) {
  anchor_ = b;
  anchor_.normalise();
  anchor_w_ = anchor_.weights();
  // Silverman's rule in d = 3: (4 / (d + 2))^(1 / (d + 4)) n^(-1 / (d + 4)) sigma per coordinate,
  // n the effective sample size; at least the systematic jitter.
  const double n_eff = anchor_.effective_sample_size();
  const double factor = std::pow(0.8, 1.0 / 7.0) * std::pow(n_eff, -1.0 / 7.0);
  const PoseNoise sd = weighted_spread(anchor_, anchor_w_);
  const PoseNoise& floor = cfg_.resample.systematic_jitter;
  anchor_bw_ = {std::max(factor * sd.x, std::max(floor.x, 1e-6)),
                std::max(factor * sd.y, std::max(floor.y, 1e-6)),
                std::max(factor * sd.yaw, std::max(floor.yaw, 1e-6))};
  anchor_yaw_.resize(anchor_.size());
  for (std::size_t i = 0; i < anchor_.size(); ++i) anchor_yaw_[i] = anchor_.yaw(i);
}

double ParticleFilter::anchor_log_density(const Pose& p) const {
  const double yaw = yaw_of(p.quat);
  // log w_i - |p - anchor_i|^2 / 2 in bandwidths, then their log-sum-exp.
  const auto term = [&](std::size_t i) {
    const double dx = (p.pos[0] - anchor_.x[i]) / anchor_bw_.x;
    const double dy = (p.pos[1] - anchor_.y[i]) / anchor_bw_.y;
    const double dyaw =
        std::remainder(yaw - anchor_yaw_[i], 2.0 * std::numbers::pi) / anchor_bw_.yaw;
    return anchor_w_[i] > 0 ? std::log(anchor_w_[i]) - 0.5 * (dx * dx + dy * dy + dyaw * dyaw)
                            : kNegInf;
  };
  double top = kNegInf;
  for (std::size_t i = 0; i < anchor_.size(); ++i) top = std::max(top, term(i));
  if (top == kNegInf) return kNegInf;
  double sum = 0;
  for (std::size_t i = 0; i < anchor_.size(); ++i) sum += std::exp(term(i) - top);
  return top + std::log(sum);
}

void ParticleFilter::move_target(const Belief& c, std::span<double> out) {
  if (out.size() != c.size())
    throw InputError("ParticleFilter::move_target: out has the wrong size");
  std::fill(out.begin(), out.end(), 0.0);
  const std::array<double, 3> half = rollouts_.index().box_half_size;
  const std::size_t P = rollouts_.primitive_count();
  const std::size_t first = history_.size() - std::min(history_.size(), cfg_.resample.move_history);
  score_dist_.resize(c.size());
  MeasurementConfig smooth = cfg_.measurement;
  smooth.model = kernels::ContactModel::smooth;
  for (std::size_t h = first; h < history_.size(); ++h) {
    const PastMotion& past = history_[h];
    const auto row = [&](std::size_t j) {
      kernels::box_distance({past.path.data() + j * P, P}, half, box_poses(c), score_dist_);
      return std::span<const double>(score_dist_);
    };
    accumulate_readings(smooth, past.z, false, row, factors_, run_min_, out);
  }
  if (prior_) {
    for (std::size_t i = 0; i < c.size(); ++i) out[i] += prior_log_density(*prior_, c.pose(i));
  } else if (anchor_.size() > 0) {
    for (std::size_t i = 0; i < c.size(); ++i) out[i] += anchor_log_density(c.pose(i));
  }
}

std::pair<std::size_t, std::size_t> ParticleFilter::move(Belief& b, const Rng& rng) {
  const ResampleConfig& rc = cfg_.resample;
  const std::size_t n = b.size();
  if (rc.move_steps == 0 || n == 0 || (history_.empty() && !prior_ && anchor_.size() == 0)) {
    return {0, 0};
  }
  // The proposal: move_scale x the weighted spread per coordinate, within [jitter, contact noise].
  b.normalise();
  const PoseNoise sd = weighted_spread(b, b.weights());
  const auto scaled = [&](double spread, double lo, double hi) {
    return std::clamp(rc.move_scale * spread, lo, std::max(lo, hi));
  };
  const PoseNoise step{scaled(sd.x, rc.systematic_jitter.x, rc.contact_noise.x),
                       scaled(sd.y, rc.systematic_jitter.y, rc.contact_noise.y),
                       scaled(sd.yaw, rc.systematic_jitter.yaw, rc.contact_noise.yaw)};
  target_now_.resize(n);
  target_new_.resize(n);
  proposal_.resize(n);
  move_target(b, target_now_);
  std::size_t accepted = 0;
  for (std::size_t s = 0; s < rc.move_steps; ++s) {
    const Rng sweep = rng.split(s);
    const Rng noises = sweep.split(RngPurpose::resample_noise);
    const Rng coins = sweep.split(RngPurpose::resample);
    for (std::size_t i = 0; i < n; ++i)
      proposal_.set_pose(i, perturbed(b.pose(i), step, noises.split(i)));
    move_target(proposal_, target_new_);
    for (std::size_t i = 0; i < n; ++i) {
      const double now = target_now_[i], next = target_new_[i];
      if (!(next > kNegInf)) continue;  // -inf or NaN: never move there
      Rng coin = coins.split(i);
      if (now == kNegInf || next - now >= std::log(coin.uniform())) {
        b.set_pose(i, proposal_.pose(i));
        target_now_[i] = next;
        ++accepted;
      }
    }
  }
  return {rc.move_steps * n, accepted};
}

void ParticleFilter::record_motion(const ExecutedMotion& motion) {
  const ResampleConfig& rc = cfg_.resample;
  const std::size_t limit = std::max(rc.score_history, rc.move_steps > 0 ? rc.move_history : 0);
  const std::size_t P = rollouts_.primitive_count();
  const std::size_t K = motion.z.size();
  if (limit == 0 || K == 0 || !have_arm_end_ || arm_path_.size() != (K + 1) * P) return;
  if (history_.size() >= limit) history_.erase(history_.begin());
  PastMotion past;
  past.z = motion.z;
  // Measurements 1..K-1 along the arm-only path, measurement K at the measured end state.
  past.path.assign(arm_path_.begin() + static_cast<std::ptrdiff_t>(P),
                   arm_path_.end() - static_cast<std::ptrdiff_t>(P));
  if (motion.end) {
    rollouts_.primitives_for_state(*motion.end, last_prims_);
    past.path.insert(past.path.end(), last_prims_.begin(), last_prims_.end());
  } else {
    past.path.insert(past.path.end(), arm_end_.begin(), arm_end_.end());
  }
  history_.push_back(std::move(past));
}

}  // namespace tbe
