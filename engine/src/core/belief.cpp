#include "tbe/engine/core/belief.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "tbe/engine/core/angles.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tbe {

double yaw_of(const std::array<double, 4>& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

std::array<double, 4> with_yaw(double yaw, const std::array<double, 4>& b) {
  const double c = std::cos(0.5 * yaw), s = std::sin(0.5 * yaw);
  // (c, 0, 0, s) * b
  return {c * b[0] - s * b[3], c * b[1] - s * b[2], c * b[2] + s * b[1], c * b[3] + s * b[0]};
}

Belief::Belief(std::size_t n) {
  resize(n);
}

void Belief::resize(std::size_t n) {
  for (AlignedVector* c : {&x, &y, &z, &qx, &qy, &qz}) c->assign(n, 0.0);
  qw.assign(n, 1.0);
  log_w.assign(n, n ? -std::log(static_cast<double>(n)) : 0.0);
}

Pose Belief::pose(std::size_t i) const {
  return {{x[i], y[i], z[i]}, {qw[i], qx[i], qy[i], qz[i]}};
}

void Belief::set_pose(std::size_t i, const Pose& p) {
  x[i] = p.pos[0];
  y[i] = p.pos[1];
  z[i] = p.pos[2];
  qw[i] = p.quat[0];
  qx[i] = p.quat[1];
  qy[i] = p.quat[2];
  qz[i] = p.quat[3];
}

bool Belief::normalise() {
  const double neg_inf = -std::numeric_limits<double>::infinity();
  for (double& l : log_w) {
    if (!std::isfinite(l)) l = neg_inf;
  }
  const double lse = kernels::log_sum_exp(log_w);
  if (lse == neg_inf) {
    std::fill(log_w.begin(), log_w.end(), -std::log(static_cast<double>(size())));
    return true;
  }
  for (double& l : log_w) l -= lse;
  return false;
}

std::vector<double> Belief::weights() const {
  std::vector<double> w;
  weights(w);
  return w;
}

void Belief::weights(std::vector<double>& w) const {
  // Non-finite log-weights count as zero weight, as in normalise().
  w.assign(log_w.begin(), log_w.end());
  for (double& l : w) {
    if (!std::isfinite(l)) l = -std::numeric_limits<double>::infinity();
  }
  const double lse = kernels::log_sum_exp(w);
  const double n = static_cast<double>(w.size());
  for (double& l : w) l = std::isfinite(lse) ? std::exp(l - lse) : 1.0 / n;
}

double Belief::effective_sample_size() const {
  double s2 = 0.0;
  for (double w : weights()) s2 += w * w;
  return s2 > 0 ? std::clamp(1.0 / s2, 1.0, static_cast<double>(size())) : 1.0;
}

Pose Belief::weighted_mean() const {
  const auto w = weights();
  double mx = 0, my = 0, mz = 0, c = 0, s = 0;
  for (std::size_t i = 0; i < w.size(); ++i) {
    mx += w[i] * x[i];
    my += w[i] * y[i];
    mz += w[i] * z[i];
    const double yw = yaw(i);
    c += w[i] * std::cos(yw);
    s += w[i] * std::sin(yw);
  }
  return {{mx, my, mz}, with_yaw(std::atan2(s, c))};
}

bool Belief::pose_is_finite(std::size_t i) const {
  return std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]) &&
         std::isfinite(qw[i]) && std::isfinite(qx[i]) && std::isfinite(qy[i]) &&
         std::isfinite(qz[i]);
}

void entropy_coordinates(const Belief& b, double yaw_scale, double* xs, double* ys, double* yaws) {
  // The weighted circular mean of the yaws; the weights' common factor does not change atan2,
  // so they are taken relative to the largest (weights(), without its copy).
  double top = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (std::isfinite(b.log_w[i])) top = std::max(top, b.log_w[i]);
  }
  double c = 0, s = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const double l = b.log_w[i];
    const double w = !std::isfinite(top) ? 1.0 : std::isfinite(l) ? std::exp(l - top) : 0.0;
    c += w * std::cos(b.yaw(i));
    s += w * std::sin(b.yaw(i));
  }
  const double ref = (c == 0 && s == 0) ? 0.0 : std::atan2(s, c);
  for (std::size_t i = 0; i < b.size(); ++i) {
    xs[i] = b.x[i];
    ys[i] = b.y[i];
    double d = wrap_angle(b.yaw(i) - ref);
    yaws[i] = (ref + d) * yaw_scale;
  }
}

namespace {

void validate_prior(const PriorConfig& cfg) {
  if (!(cfg.sigma_pos >= 0) || !(cfg.sigma_yaw >= 0) || !std::isfinite(cfg.sigma_pos) ||
      !std::isfinite(cfg.sigma_yaw)) {
    throw InputError("prior standard deviations must be finite and non-negative");
  }
  if (cfg.modes.empty()) throw InputError("the prior needs at least one mode");
  if (!cfg.weights.empty()) {
    if (cfg.weights.size() != cfg.modes.size()) {
      throw InputError("the prior needs one weight per mode (or none: equal weights)");
    }
    double sum = 0;
    for (const double w : cfg.weights) {
      if (!std::isfinite(w) || w < 0) throw InputError("prior weights must be finite and >= 0");
      sum += w;
    }
    if (!(sum > 0)) throw InputError("prior weights must not all be zero");
  }
}

// The modes' normalised mixture weights.
std::vector<double> mode_weights(const PriorConfig& cfg) {
  const std::size_t m = cfg.modes.size();
  if (cfg.weights.empty()) return std::vector<double>(m, 1.0 / static_cast<double>(m));
  double sum = 0;
  for (const double w : cfg.weights) sum += w;
  std::vector<double> w(m);
  for (std::size_t k = 0; k < m; ++k) w[k] = cfg.weights[k] / sum;
  return w;
}

}  // namespace

double prior_log_density(const PriorConfig& cfg, const Pose& p) {
  validate_prior(cfg);
  if (!(cfg.sigma_pos > 0) || !(cfg.sigma_yaw > 0)) {
    throw InputError("prior_log_density: the prior's standard deviations must be positive");
  }
  const double yaw = yaw_of(p.quat);
  const std::vector<double> w = mode_weights(cfg);
  std::vector<double> e(cfg.modes.size());
  double top = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < cfg.modes.size(); ++k) {
    const Pose& m = cfg.modes[k];
    const double dx = (p.pos[0] - m.pos[0]) / cfg.sigma_pos;
    const double dy = (p.pos[1] - m.pos[1]) / cfg.sigma_pos;
    const double dyaw = wrap_angle(yaw - yaw_of(m.quat)) / cfg.sigma_yaw;
    e[k] = -0.5 * (dx * dx + dy * dy + dyaw * dyaw);
    if (w[k] > 0) top = std::max(top, e[k]);
  }
  double sum = 0;
  for (std::size_t k = 0; k < e.size(); ++k) {
    if (w[k] > 0) sum += w[k] * std::exp(e[k] - top);
  }
  return top + std::log(sum);
}

Belief sample_prior(const PriorConfig& cfg, std::size_t n, const Rng& rng) {
  if (n == 0) throw InputError("the prior needs at least one particle");
  validate_prior(cfg);
  const std::vector<double> w = mode_weights(cfg);
  Belief b(n);
  for (std::size_t i = 0; i < n; ++i) {
    Rng r = rng.split(i);
    const double u = r.uniform();
    std::size_t k = 0;
    double cum = w[0];
    while (k + 1 < w.size() && !(u < cum)) cum += w[++k];
    const Pose& mode = cfg.modes[k];
    Pose p = mode;
    p.pos[0] = r.normal(mode.pos[0], cfg.sigma_pos);
    p.pos[1] = r.normal(mode.pos[1], cfg.sigma_pos);
    p.quat = with_yaw(r.normal(0.0, cfg.sigma_yaw), mode.quat);
    b.set_pose(i, p);
  }
  return b;
}

}  // namespace tbe
