// The particle belief over the box pose, stored structure-of-arrays.
//
// Each particle is a full 6-D pose (position, unit quaternion w x y z, world frame) and a
// log-weight. Columns are 64-byte aligned so kernels can load them with aligned SIMD loads.
// Entropy terms do not use the full pose but a coordinate view (default x, y, yaw * yaw_scale),
// see `entropy_coordinates`.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include <xsimd/xsimd.hpp>

#include "tbe/engine/core/rng.hpp"

namespace tbe {

using AlignedVector = std::vector<double, xsimd::aligned_allocator<double, 64>>;

struct Pose {
  std::array<double, 3> pos{0, 0, 0};      // m, world frame
  std::array<double, 4> quat{1, 0, 0, 0};  // w x y z, unit
};

// Yaw (rad, in (-pi, pi]) of a quaternion: rotation about world z of its x axis.
double yaw_of(const std::array<double, 4>& quat);
// The quaternion of a rotation by `yaw` about world z applied after `base`.
std::array<double, 4> with_yaw(double yaw, const std::array<double, 4>& base = {1, 0, 0, 0});

// The checks at the engine's entry points, one per input kind. Each throws InputError whose message
// starts with `what` (the function and the argument, e.g. "grasp_estimate: belief") and names the
// first value at fault. Nothing computed from such an input is ever returned.

// How far a quaternion's norm may be from 1 (Pose::quat and a belief's columns are unit).
inline constexpr double kUnitQuatTolerance = 1e-6;
// A finite position and a finite unit quaternion (norm within kUnitQuatTolerance of 1).
void validate(const Pose& p, std::string_view what);
// `q` scaled to unit norm; a quaternion of any finite, non-zero norm (1e300 or 1e-300 too: it is
// scaled by its largest component first where the plain sum of squares would overflow or
// underflow; otherwise the plain q / |q|). InputError for a non-finite or zero one.
std::array<double, 4> normalised_quat(const std::array<double, 4>& q, std::string_view what);
// Box half sizes (m): finite and > 0.
void validate_half_size(const std::array<double, 3>& half, std::string_view what);

class Belief {
 public:
  Belief() = default;
  explicit Belief(std::size_t n);

  [[nodiscard]] std::size_t size() const { return x.size(); }
  void resize(std::size_t n);

  [[nodiscard]] Pose pose(std::size_t i) const;
  void set_pose(std::size_t i, const Pose& p);
  [[nodiscard]] double yaw(std::size_t i) const { return yaw_of({qw[i], qx[i], qy[i], qz[i]}); }

  // Shifts log-weights so that they sum to one in linear space (log-sum-exp = 0). Non-finite
  // log-weights other than -inf are treated as -inf; if every weight is zero the weights are
  // reset to uniform (a belief never holds an all-zero weight vector). Returns true if it had
  // to reset.
  bool normalise();
  // Linear weights (normalised copy), shape (n).
  [[nodiscard]] std::vector<double> weights() const;
  // The same into `out` (resized to n; no allocation once its capacity suffices).
  void weights(std::vector<double>& out) const;
  // Effective sample size 1 / sum w^2 of the normalised weights, in [1, n].
  [[nodiscard]] double effective_sample_size() const;
  // The weighted mean position and circular-mean yaw.
  [[nodiscard]] Pose weighted_mean() const;
  // Whether particle i's position and quaternion are all finite.
  [[nodiscard]] bool pose_is_finite(std::size_t i) const;

  AlignedVector x, y, z;         // (n) position, m
  AlignedVector qw, qx, qy, qz;  // (n) orientation quaternion
  AlignedVector log_w;           // (n) log-weights
};

// Every particle's pose as validate(Pose) checks it, and every log-weight finite or -inf (weight
// 0; NaN and +inf are refused). An empty belief passes (the callers that need particles say so).
void validate(const Belief& b, std::string_view what);

// A fingerprint of the particles' poses (the bits of x, y, z, qw, qx, qy, qz and their number; the
// log-weights are not part of it): two beliefs with the same poses have the same fingerprint, and
// any changed pose changes it but for a 2^-64 chance. ParticleFilter pairs update() with the
// predict() of the same belief by it.
std::uint64_t pose_fingerprint(const Belief& b);

// Writes the entropy coordinates (x, y, yaw * yaw_scale) of every particle into the three
// columns (each of length belief.size()). Yaw is unwrapped onto the branch within pi of the
// belief's weighted circular mean, so a belief straddling +-pi is not split in two.
void entropy_coordinates(const Belief& b, double yaw_scale, double* xs, double* ys, double* yaws);

// The paper's prior: a Gaussian mixture in (x, y, yaw) around mode poses (the paper's has two,
// with equal weights), z and roll/pitch from the mode pose, uniform particle weights.
struct PriorConfig {
  std::vector<Pose> modes = std::vector<Pose>(2);
  double sigma_pos = 0.05;  // m, per horizontal axis
  double sigma_yaw = 0.4;   // rad
  // The modes' mixture weights (>= 0, not all 0; normalised when used); empty: equal weights.
  std::vector<double> weights;
};

// Throws InputError for no mode, a mode pose that validate(Pose) refuses (named "prior.modes[k]"),
// weights that do not match the modes or are negative, non-finite or all zero, or standard
// deviations that are negative or not finite.
void validate(const PriorConfig& cfg);

// Draws n particles; particle i uses stream rng.split(i), so the set is independent of order:
// its first uniform picks the mode (by the cumulative weights), then x, y and yaw are normal
// around it. Throws InputError as validate(PriorConfig).
Belief sample_prior(const PriorConfig& cfg, std::size_t n, const Rng& rng);

// The prior's log-density at `p` in (x, y, yaw), up to a constant: log of the modes' weighted
// mixture, the yaw error to each mode wrapped into (-pi, pi]. Throws InputError as sample_prior,
// and for a pose that validate(Pose) refuses.
double prior_log_density(const PriorConfig& cfg, const Pose& p);

}  // namespace tbe
