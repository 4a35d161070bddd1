#include "tbe/engine/core/belief.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>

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

namespace {

// A value as a message shows it: "nan", "inf", "-inf", or %g.
std::string shown(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string prefix(std::string_view what) {
  return std::string(what) + ": ";
}

// The largest |component| of q, if every component is finite; else NaN.
double finite_max_abs(const std::array<double, 4>& q) {
  double m = 0;
  for (const double v : q) {
    if (!std::isfinite(v)) return std::numeric_limits<double>::quiet_NaN();
    m = std::max(m, std::abs(v));
  }
  return m;
}

// |q| without overflow or underflow (q finite): the plain square root of the sum of squares where
// that is exact enough, else scaled by the largest component m.
double robust_norm(const std::array<double, 4>& q, double m) {
  if (m > 1e-150 && m < 1e150) {
    return std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  }
  double s = 0;
  for (const double v : q) s += (v / m) * (v / m);
  return m * std::sqrt(s);
}

// Position p and quaternion q of one pose; `who` is what the message calls it.
void check_pose(const double* p, const std::array<double, 4>& q, std::string_view what,
                const std::string& who) {
  static constexpr const char* kAxis[] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(p[k])) {
      throw InputError(prefix(what) + who + "position " + kAxis[k] + " is " + shown(p[k]) +
                       " (must be finite)");
    }
  }
  const double m = finite_max_abs(q);
  if (std::isnan(m)) {
    throw InputError(prefix(what) + who + "quaternion (" + shown(q[0]) + ", " + shown(q[1]) + ", " +
                     shown(q[2]) + ", " + shown(q[3]) + ") is not finite");
  }
  const double norm = m > 0 ? robust_norm(q, m) : 0.0;
  if (!(std::abs(norm - 1.0) <= kUnitQuatTolerance)) {
    throw InputError(prefix(what) + who + "quaternion has norm " + shown(norm) +
                     " (must be a unit quaternion, w x y z)");
  }
}

}  // namespace

void validate(const Pose& p, std::string_view what) {
  check_pose(p.pos.data(), p.quat, what, "");
}

std::array<double, 4> normalised_quat(const std::array<double, 4>& q, std::string_view what) {
  const double m = finite_max_abs(q);
  if (std::isnan(m)) throw InputError(prefix(what) + "the quaternion must be finite");
  if (m == 0) throw InputError(prefix(what) + "the quaternion is zero (not a rotation)");
  const double norm = robust_norm(q, m);
  if (m > 1e-150 && m < 1e150) return {q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm};
  // Scaled first, so that neither the norm nor the quotients leave the range of doubles.
  const double ns = norm / m;
  return {q[0] / m / ns, q[1] / m / ns, q[2] / m / ns, q[3] / m / ns};
}

void validate_half_size(const std::array<double, 3>& half, std::string_view what) {
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(half[k]) || !(half[k] > 0)) {
      throw InputError(prefix(what) + "half size " + std::to_string(k) + " is " + shown(half[k]) +
                       " (must be finite and > 0, m)");
    }
  }
}

void validate(const Belief& b, std::string_view what) {
  const std::size_t n = b.size();
  for (const AlignedVector* c : {&b.y, &b.z, &b.qw, &b.qx, &b.qy, &b.qz, &b.log_w}) {
    if (c->size() != n) throw InputError(prefix(what) + "the columns differ in length");
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double p[3] = {b.x[i], b.y[i], b.z[i]};
    check_pose(p, {b.qw[i], b.qx[i], b.qy[i], b.qz[i]}, what,
               "particle " + std::to_string(i) + ": ");
    const double l = b.log_w[i];
    if (std::isnan(l) || l == std::numeric_limits<double>::infinity()) {
      throw InputError(prefix(what) + "particle " + std::to_string(i) + ": log-weight is " +
                       shown(l) + " (must be finite, or -inf for weight 0)");
    }
  }
}

std::uint64_t pose_fingerprint(const Belief& b) {
  // FNV-1a over 64-bit words, then a final avalanche (splitmix64's).
  std::uint64_t h = 0xcbf29ce484222325ULL ^ b.size();
  for (const AlignedVector* c : {&b.x, &b.y, &b.z, &b.qw, &b.qx, &b.qy, &b.qz}) {
    for (const double v : *c) {
      h ^= std::bit_cast<std::uint64_t>(v);
      h *= 0x100000001b3ULL;
      h ^= h >> 29;
    }
  }
  h ^= h >> 30;
  h *= 0xbf58476d1ce4e5b9ULL;
  h ^= h >> 27;
  h *= 0x94d049bb133111ebULL;
  return h ^ (h >> 31);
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

void validate(const PriorConfig& cfg) {
  if (!(cfg.sigma_pos >= 0) || !(cfg.sigma_yaw >= 0) || !std::isfinite(cfg.sigma_pos) ||
      !std::isfinite(cfg.sigma_yaw)) {
    throw InputError("prior standard deviations must be finite and non-negative");
  }
  if (cfg.modes.empty()) throw InputError("the prior needs at least one mode");
  for (std::size_t k = 0; k < cfg.modes.size(); ++k) {
    validate(cfg.modes[k], "prior.modes[" + std::to_string(k) + "]");
  }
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

namespace {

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
  validate(cfg);
  validate(p, "prior_log_density: pose");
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
  validate(cfg);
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
