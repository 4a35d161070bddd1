// What the filter's sources share: the readings' factors, pose noise and spread. Private.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "tbe/engine/core/angles.hpp"
#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/filter/measurement.hpp"
#include "tbe/engine/filter/resampling.hpp"
#include "tbe/kernels/box_distance.hpp"
#include "tbe/kernels/likelihood.hpp"

namespace tbe::detail {

inline constexpr double kNegInf = -std::numeric_limits<double>::infinity();
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline kernels::BoxPoses box_poses(const Belief& b) {
  return {b.x, b.y, b.z, b.qw, b.qx, b.qy, b.qz};
}

// Gaussian noise in x, y and yaw about world z; always three draws so the stream use is fixed.
inline Pose perturbed(Pose p, const PoseNoise& n, Rng r) {
  const double ex = r.normal(), ey = r.normal(), eyaw = r.normal();
  p.pos[0] += n.x * ex;
  p.pos[1] += n.y * ey;
  if (n.yaw != 0.0) p.quat = with_yaw(n.yaw * eyaw, p.quat);
  return p;
}

// The weighted standard deviations of x, y and yaw (about the weighted circular mean yaw), for
// normalised weights w.
inline PoseNoise weighted_spread(const Belief& b, std::span<const double> w) {
  const Pose mean = b.weighted_mean();
  const double mean_yaw = yaw_of(mean.quat);
  double vx = 0, vy = 0, vyaw = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const double dyaw = wrap_angle(b.yaw(i) - mean_yaw);
    vx += w[i] * (b.x[i] - mean.pos[0]) * (b.x[i] - mean.pos[0]);
    vy += w[i] * (b.y[i] - mean.pos[1]) * (b.y[i] - mean.pos[1]);
    vyaw += w[i] * dyaw * dyaw;
  }
  return {std::sqrt(vx), std::sqrt(vy), std::sqrt(vyaw)};
}

// A motion's likelihood factors, as MeasurementConfig::grouping says.
void reading_factors(ReadingGrouping grouping, std::span<const std::uint8_t> z,
                     bool contact_follows, std::vector<ReadingFactor>& out);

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

inline bool is_zero(const PoseNoise& n) {
  return n.x == 0.0 && n.y == 0.0 && n.yaw == 0.0;
}

inline void validate_noise(const PoseNoise& n, const char* what) {
  for (double s : {n.x, n.y, n.yaw}) {
    if (!std::isfinite(s) || s < 0) {
      throw InputError(std::string(what) + ": noise std devs must be finite and >= 0");
    }
  }
}

}  // namespace tbe::detail
