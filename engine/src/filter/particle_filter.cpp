#include "tbe/engine/filter/particle_filter.hpp"

#include <algorithm>
#include <cmath>

#include "filter/support.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace tbe {

using detail::box_poses;
using detail::kNaN;
using detail::ReadingFactor;
using detail::validate_noise;

std::string_view to_string(ResampleKind k) noexcept {
  switch (k) {
    case ResampleKind::systematic:
      return "systematic";
    case ResampleKind::contact_aware:
      return "contact_aware";
    case ResampleKind::none:
      break;
  }
  return "none";
}

namespace {

// The update's measurement configuration: the world's contact model and period, in steps of dt.
MeasurementConfig measurement_of(const WorldModel& w, ReadingGrouping grouping, double dt) {
  try {
    validate(w);
  } catch (const InputError& e) {
    throw InputError(std::string("ParticleFilter: ") + e.what());
  }
  const double steps = w.time.measurement_period / dt;
  if (!(std::abs(steps - std::round(steps)) <= 1e-6) || std::round(steps) < 1) {
    throw InputError(
        "ParticleFilter: measurement_period must be a whole number of the scene's timesteps");
  }
  return {w.contact.model, w.contact.params, w.time.measurement_steps(dt), grouping};
}

}  // namespace

ParticleFilter::ParticleFilter(const PandaScene& scene, RolloutPool& pool, ParticleFilterConfig cfg,
                               const WorldModel& world)
    : cfg_(std::move(cfg)),
      world_(world),
      measurement_(measurement_of(world_, cfg_.grouping, scene.model->opt.timestep)),
      settle_steps_(world_.time.settle_steps(scene.model->opt.timestep)),
      rollouts_(scene, pool),
      lazy_(rollouts_,
            {world_.near_contact_margin,
             cfg_.touch_step_margin > 0 ? LazyStart::near_step : LazyStart::window_sample,
             cfg_.touch_step_margin}) {
  if (!(world_.near_contact_margin > 0)) {
    throw InputError("ParticleFilter: near_contact_margin must be > 0");
  }
  if (!(cfg_.touch_step_margin >= 0) || !std::isfinite(cfg_.touch_step_margin)) {
    throw InputError("ParticleFilter: touch_step_margin must be finite and >= 0");
  }
  if (cfg_.touch_step_margin > 0) near_data_ = make_data(*scene.model, "ParticleFilter");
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
  if (!(cfg_.early_stop_likelihood > 0 && cfg_.early_stop_likelihood <= 1)) {
    throw InputError("ParticleFilter: early_stop_likelihood must be in (0, 1]");
  }
  last_prims_.resize(rollouts_.primitive_count());
}

PredictReport ParticleFilter::predict(Belief& b, const ExecutedMotion& motion,
                                      ArmOnlyHint arm_only) {
  const std::size_t n = b.size();
  const std::size_t period = measurement_.period_steps;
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
  opt.stop_force = modelled_stop_force(world_);
  opt.settle_steps = settle_steps_;
  // The step-exact start searches the arm-only motion step by step.
  opt.record_steps = near_data_ != nullptr;
  stopped_early_.assign(n, 0);
  shift_.assign(n, 0.0);
  particles_ = n;
  samples_ = n_samples;
  predicted_poses_ = 0;  // until this predict() completes
  dist_.assign(n_samples * n, kNaN);
  status_.assign(n, RolloutStatus{});
  lazy_.clear();

  // The arm alone: needed by the lazy mode and for the last robot configuration.
  const auto [arm, ai] = arm_only_rollout(motion, arm_only, opt, n_samples, report);
  bool lazy = cfg_.mode == PredictMode::lazy;
  if (lazy && !have_arm_end_) {
    report.arm_only_failed = true;
    lazy = false;
  }
  // A particle with a non-finite pose cannot be rolled out: it is invalid from the start.
  for (std::size_t i = 0; i < n; ++i) {
    if (!b.pose_is_finite(i)) {
      status_[i] = {RolloutFailure::non_finite_state, 0};
      ++report.invalid;
    }
  }
  if (lazy) {
    lazy_specs(b, motion, *arm, ai, n_samples);
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      if (!status_[i].valid()) continue;
      PandaRolloutSpec spec{&motion.commands, 0, motion.start, b.pose(i)};
      spec.end_at = steps;
      lazy_.add(0, i, spec);
    }
  }
  lazy_.run(opt);
  report.full_physics = lazy_.size();
  take_full_physics(b, lazy, steps, report);
  // An invalid particle has no distances: its likelihood will be -inf (dropped).
  for (std::size_t i = 0; i < n; ++i) {
    if (status_[i].valid()) continue;
    for (std::size_t s = 0; s < n_samples; ++s) dist_[s * n + i] = kNaN;
  }
  predicted_poses_ = pose_fingerprint(b);
  return report;
}

std::pair<const ArmOnlyBuffers*, std::size_t> ParticleFilter::arm_only_rollout(
    const ExecutedMotion& motion, ArmOnlyHint hint, const PandaRolloutOptions& opt,
    std::size_t n_samples, PredictReport& report) {
  const ArmOnlyBuffers* arm = &arm_;
  std::size_t ai = 0;
  if (hint.buffers) {
    const ArmOnlyBuffers& h = *hint.buffers;
    if (hint.index >= h.batch || h.samples < n_samples ||
        h.primitives != rollouts_.primitive_count()) {
      throw InputError("ParticleFilter::predict: the arm-only hint does not fit the motion");
    }
    // A hint without recorded steps cannot serve the step-exact start: the filter rolls its own.
    if (h.status[hint.index].valid() && (!opt.record_steps || h.steps > opt.steps)) {
      arm = &h;
      ai = hint.index;
    }
  }
  if (arm == &arm_) {
    const ArmOnlySpec arm_spec{&motion.commands, 0, motion.start};
    rollouts_.run_arm_only({&arm_spec, 1}, opt, arm_);
    report.physics_steps = arm_.status[0].end_step;
  }
  have_arm_end_ = arm->status[ai].valid();
  if (have_arm_end_) {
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
  return {arm, ai};
}

void ParticleFilter::lazy_specs(const Belief& b, const ExecutedMotion& motion,
                                const ArmOnlyBuffers& arm, std::size_t ai, std::size_t n_samples) {
  const std::size_t n = b.size();
  eligible_.resize(n);
  for (std::size_t i = 0; i < n; ++i) eligible_[i] = status_[i].valid() ? 1 : 0;
  const std::size_t steps = motion.commands.steps();
  // One motion, searched on this thread (near_data_: the step-exact start's kinematics).
  lazy_.reserve(1, 1, n);
  lazy_.find(0, 0, arm, ai, n_samples, measurement_.period_steps, steps, box_poses(b), dist_,
             eligible_, near_data_.get());
  // Past the last interval that may hold a touch, an untouched box stays at rest.
  lazy_.add_found(0, motion.commands, steps, b);
}

void ParticleFilter::take_full_physics(Belief& b, bool lazy, std::size_t steps,
                                       PredictReport& report) {
  const std::size_t n = b.size();
  const std::size_t period = measurement_.period_steps;
  const PandaRolloutBuffers& full = lazy_.full();
  for (std::size_t q = 0; q < lazy_.size(); ++q) {
    const LazyTake t = lazy_.take(q);
    const std::size_t i = t.particle;
    const RolloutStatus& st = t.status;
    status_[i] = st;
    report.physics_steps += t.physics_steps + st.settled_steps;
    if (!st.valid()) {
      ++report.invalid;
      continue;
    }
    // A touched rollout that stopped early hit the early-stop force: the executed motion went
    // on, so the prediction contradicts it (early_stop_likelihood).
    const bool force_stopped = st.touched && st.end_step < steps;
    if (force_stopped && st.end_step + period < steps) stopped_early_[i] = 1;
    // The samples this rollout wrote; the others keep the resting box's distances.
    for (std::size_t s = t.first_sample; s <= t.last_sample; ++s) {
      dist_[s * n + i] = full.distance_at(q, s);
    }
    if (st.touched) ++report.touched;
    // Lazy mode: an untouched box is at rest at its pose (its ~0.2 mm settling is ignored).
    if (!st.touched && lazy) continue;
    const double* f = full.final_box_pose.data() + q * kPoseSize;
    const Pose before = b.pose(i);
    const Pose after{{f[0], f[1], f[2]}, {f[3], f[4], f[5], f[6]}};
    if (after.pos != before.pos || after.quat != before.quat) ++report.moved;
    shift_[i] = std::hypot(after.pos[0] - before.pos[0], after.pos[1] - before.pos[1]);
    b.set_pose(i, after);
  }
}

WeightUpdate ParticleFilter::update(Belief& b, const ExecutedMotion& motion) {
  const std::size_t n = b.size();
  if (n == 0 || n != particles_ || samples_ == 0) {
    throw InputError("ParticleFilter::update: call predict() on this belief first");
  }
  // The distances are those of the belief predict() left: another belief of the same size, or
  // this one with poses changed since, would be weighted by them silently.
  if (pose_fingerprint(b) != predicted_poses_) {
    throw InputError(
        "ParticleFilter::update: belief is not the one the last predict() rolled out (its poses "
        "differ); call predict() on it first");
  }
  const std::size_t k = samples_ - 1;
  if (motion.z.size() != k) throw InputError("ParticleFilter::update: z does not match predict()");
  log_lik_.resize(n);
  sequence_log_likelihood(measurement_, motion.z, std::span<const double>(dist_).subspan(n, k * n),
                          log_lik_);
  if (cfg_.early_stop_likelihood < 1 && stopped_early_.size() == n) {
    const double penalty = std::log(cfg_.early_stop_likelihood);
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
  // The contact reading j (1-based; 0: none): the last positive reading, which under trigger
  // `last` counts only when it is z_K.
  const std::size_t K = motion.z.size();
  const auto positive =
      std::find_if(motion.z.rbegin(), motion.z.rend(), [](std::uint8_t z) { return z != 0; });
  const auto last_positive = static_cast<std::size_t>(motion.z.rend() - positive);
  const std::size_t j =
      rc.contact_trigger == ContactTrigger::any || last_positive == K ? last_positive : 0;
  const bool contact = j > 0;
  const std::size_t P = rollouts_.primitive_count();
  const auto min_replaced = static_cast<std::size_t>(
      contact ? std::lround(rc.contact_replace_share * static_cast<double>(b.size())) : 0);
  if (min_replaced == 0 && !needs_resampling(b, rc.weight_floor_factor)) {
    r.ess_after = r.ess_before;
    return r;
  }
  const bool have_path = have_arm_end_ && arm_path_.size() == (K + 1) * P;
  bool have_config = false;
  if (j == K && contact) {
    if (motion.end) {
      rollouts_.primitives_for_state(*motion.end, last_prims_);
      have_config = true;
    } else if (have_arm_end_) {
      std::copy(arm_end_.begin(), arm_end_.end(), last_prims_.begin());
      have_config = true;
    }
  } else if (contact && have_path) {
    // Mid-motion: the arm-only configuration at reading j (sample j), exact up to the first touch.
    const auto at = arm_path_.begin() + static_cast<std::ptrdiff_t>(j * P);
    std::copy(at, at + static_cast<std::ptrdiff_t>(P), last_prims_.begin());
    have_config = true;
  }
  if (contact && have_config) {
    const bool sequence = rc.score_sequence && have_path;
    const ScoreFn score = [&](const Belief& c, std::span<double> out) {
      contact_score(c, motion, j, sequence, out);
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

void ParticleFilter::contact_score(const Belief& c, const ExecutedMotion& motion, std::size_t j,
                                   bool sequence, std::span<double> out) {
  const kernels::ObjectShape& shape = *rollouts_.index().object.shape;
  const kernels::ContactModelParams params = measurement_.params;
  MeasurementConfig smooth = measurement_;  // the score's model, whatever the update's
  smooth.model = kernels::ContactModel::smooth;
  const std::size_t P = rollouts_.primitive_count();
  score_dist_.resize(c.size());
  kernels::object_distance(last_prims_, shape, box_poses(c), score_dist_);
  kernels::contact_log_likelihood(kernels::ContactModel::smooth, params, true, score_dist_, out);
  if (!sequence) return;
  // Measurements 1..j-1 along the arm-only path (sample j is measurement j), as
  // log-likelihood ratios against a box far from the robot (log P(z_j | d_j) -
  // log P(z_j | inf): 0 where the hand passed far from the candidate), for the candidates
  // that explain the contact at all (within 5 / gamma of the hand at reading j: P(z = 1)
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
  // This motion's readings 1..j-1; reading j, a contact, is the score above.
  const kernels::Primitive* path = arm_path_.data() + P;
  const auto row = [&](std::size_t r) {
    kernels::object_distance({path + r * P, P}, shape, box_poses(near_belief_), score_dist_);
    return std::span<const double>(score_dist_);
  };
  detail::accumulate_readings(smooth, std::span<const std::uint8_t>(motion.z).first(j - 1), true,
                              row, factors_, run_min_, near_score_);
  // Minus the same readings' log-likelihood with the box far from the hand.
  double far_log_lik = 0;
  for (const ReadingFactor& f : factors_) {
    far_log_lik += f.contact ? std::log(params.alpha_fp) : std::log1p(-params.alpha_fp);
  }
  for (std::size_t k = 0; k < near_.size(); ++k) out[near_[k]] += near_score_[k] - far_log_lik;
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

}  // namespace tbe
