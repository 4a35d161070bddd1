#include "tbe/engine/task/grasp.hpp"

#include <algorithm>
#include <cmath>
#include <span>
#include <string>

#include "tbe/engine/core/angles.hpp"
#include "tbe/engine/core/errors.hpp"

namespace tbe {
namespace {

double yaw_error_mod_pi(double a, double b) {
  return wrap_half_turn(a - b);
}

// grasp_succeeds_on on inputs already checked.
bool succeeds_on(const Pose& est, const Pose& p, const std::array<double, 3>& half,
                 const GraspConfig& g);

// The weighted mean pose of the particles within 3 cm and 0.3 rad (yaw modulo pi) of particle c.
Pose local_mean(const Belief& b, std::span<const double> w, std::size_t c) {
  const double yaw0 = b.yaw(c);
  double sw = 0, mx = 0, my = 0, mz = 0, dyaw = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const double dx = b.x[i] - b.x[c], dy = b.y[i] - b.y[c];
    const double e = yaw_error_mod_pi(b.yaw(i), yaw0);
    if (dx * dx + dy * dy > 0.03 * 0.03 || std::abs(e) > 0.3) continue;
    sw += w[i];
    mx += w[i] * b.x[i];
    my += w[i] * b.y[i];
    mz += w[i] * b.z[i];
    dyaw += w[i] * e;
  }
  if (!(sw > 0)) return b.pose(c);  // a zero-weight neighbourhood: the particle itself
  return {{mx / sw, my / sw, mz / sw}, with_yaw(yaw0 + dyaw / sw)};
}

double success_share(const Belief& b, std::span<const double> w, const Pose& est,
                     const std::array<double, 3>& half, const GraspConfig& g) {
  double p = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (succeeds_on(est, b.pose(i), half, g)) p += w[i];
  }
  return std::clamp(p, 0.0, 1.0);
}

// grasp_estimate, its inputs checked as `fn`'s.
GraspEstimate estimate(const Belief& b, const std::array<double, 3>& half, const GraspConfig& g,
                       const std::string& fn) {
  if (b.size() == 0) throw InputError(fn + ": the belief is empty");
  validate(b, fn + ": belief");
  validate_half_size(half, fn + ": half_size");
  const auto w = b.weights();
  // At most kMaxCentres centres, evenly spread over the particle indices.
  constexpr std::size_t kMaxCentres = 200;
  const std::size_t stride = (b.size() + kMaxCentres - 1) / kMaxCentres;
  GraspEstimate best{local_mean(b, w, 0), -1.0};
  for (std::size_t c = 0; c < b.size(); c += stride) {
    const Pose est = local_mean(b, w, c);
    const double p = success_share(b, w, est, half, g);
    if (p > best.probability) best = {est, p};  // ties: the lower index
  }
  return best;
}

bool succeeds_on(const Pose& est, const Pose& p, const std::array<double, 3>& half,
                 const GraspConfig& g) {
  const double ye = yaw_of(est.quat);
  const double d = yaw_error_mod_pi(yaw_of(p.quat), ye);
  if (std::abs(d) > g.yaw_tolerance) return false;
  // The grasp frame: x along the estimate's long side, y the closing direction, origin at the
  // grasp point. Into the frame of the particle's box (rotated by d about its centre, which
  // lies at (u, v) in the grasp frame):
  const double dx = est.pos[0] - p.pos[0], dy = est.pos[1] - p.pos[1];
  const double pb = yaw_of(p.quat);
  const double cb = std::cos(pb), sb = std::sin(pb);
  const std::array<double, 2> centre{cb * dx + sb * dy, -sb * dx + cb * dy};
  const double cd = std::cos(d), sd = std::sin(d);
  const std::array<double, 2> across{sd, cd};  // the closing direction, in the box's frame
  const double L = half[0], W = half[1];
  // The fingers' axes sit finger_radius outside the open pads, either side of the grasp point.
  const double reach = 0.5 * g.open_width + g.finger_radius;
  for (const double side : {-1.0, 1.0}) {
    const double fx = centre[0] + side * reach * across[0];
    const double fy = centre[1] + side * reach * across[1];
    const double ox = std::max(std::abs(fx) - L, 0.0), oy = std::max(std::abs(fy) - W, 0.0);
    // Inside the outline the finger lands on the box; outside, its distance to the outline.
    if ((ox == 0 && oy == 0) || std::hypot(ox, oy) < g.finger_radius + g.lateral_margin) {
      return false;
    }
  }
  // Where the closing line crosses the long sides y = +-W (parallel to them: never): between
  // the fingers (the box lies between them, not beside both), end_margin inside the ends.
  if (std::abs(across[1]) < 1e-9) return false;
  for (const double side : {-W, W}) {
    const double t = (side - centre[1]) / across[1];  // m from the grasp point
    if (std::abs(t) >= reach || std::abs(centre[0] + t * across[0]) > L - g.end_margin) {
      return false;
    }
  }
  return true;
}

}  // namespace

GraspEstimate grasp_estimate(const Belief& b, const std::array<double, 3>& half,
                             const GraspConfig& g) {
  return estimate(b, half, g, "grasp_estimate");
}

bool grasp_succeeds_on(const Pose& est, const Pose& p, const std::array<double, 3>& half,
                       const GraspConfig& g) {
  validate(est, "grasp_succeeds_on: estimate");
  validate(p, "grasp_succeeds_on: particle");
  validate_half_size(half, "grasp_succeeds_on: half_size");
  return succeeds_on(est, p, half, g);
}

double grasp_success_probability(const Belief& b, const std::array<double, 3>& half,
                                 const GraspConfig& g) {
  return estimate(b, half, g, "grasp_success_probability").probability;
}

std::string to_string(const GraspOutcome& g, char separator) {
  if (g.ik_failed) return "ik_failed";
  std::string s;
  for (std::size_t i = 0; i < g.motions.size(); ++i) {
    if (i > 0) s += separator;
    s += to_string(g.motions[i]);
  }
  return s;
}

}  // namespace tbe
