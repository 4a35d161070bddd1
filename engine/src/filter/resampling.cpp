#include "tbe/engine/filter/resampling.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "filter/support.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tbe {
namespace {

using detail::kNegInf;
using detail::perturbed;
using detail::validate_noise;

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

}  // namespace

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
  const bool jittered = !detail::is_zero(jitter);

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

}  // namespace tbe
