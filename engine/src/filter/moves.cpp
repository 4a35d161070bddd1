// The filter's Metropolis-Hastings moves (ResampleConfig::move_steps) and the history of motions
// their target and the contact-aware score read.
#include <algorithm>
#include <cmath>
#include <string>

#include "filter/support.hpp"
#include "tbe/engine/filter/particle_filter.hpp"

namespace tbe {

using detail::box_poses;
using detail::kNegInf;
using detail::perturbed;
using detail::weighted_spread;

void ParticleFilter::set_prior(const PriorConfig& prior) {
  try {
    validate(prior);
  } catch (const InputError& e) {
    throw InputError(std::string("ParticleFilter::set_prior: ") + e.what());
  }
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
    const double dyaw = wrap_angle(yaw - anchor_yaw_[i]) / anchor_bw_.yaw;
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
  const kernels::ObjectShape& shape = *rollouts_.index().object.shape;
  const std::size_t P = rollouts_.primitive_count();
  const std::size_t first = history_.size() - std::min(history_.size(), cfg_.resample.move_history);
  score_dist_.resize(c.size());
  MeasurementConfig smooth = measurement_;
  smooth.model = kernels::ContactModel::smooth;
  for (std::size_t h = first; h < history_.size(); ++h) {
    const PastMotion& past = history_[h];
    const auto row = [&](std::size_t j) {
      kernels::object_distance({past.path.data() + j * P, P}, shape, box_poses(c), score_dist_);
      return std::span<const double>(score_dist_);
    };
    detail::accumulate_readings(smooth, past.z, false, row, factors_, run_min_, out);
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
  const std::size_t limit = rc.move_steps > 0 ? rc.move_history : 0;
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
