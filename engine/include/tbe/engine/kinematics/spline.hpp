// The VP-STO trajectory representation (paper Appendix D, after Jankowski et al., ICRA 2023): a
// C2 cubic spline in phase s in [0, 1] through N_via via-points, clamped at both ends,
//
//   u(s) = Phi_theta(s) theta + Phi_lambda(s) lambda                            (Eq. 22)
//
// theta = (theta_1 ... theta_N) are the via-points, passed at the uniform phases s_n = n / N
// (n = 1..N, theta_N is the goal); lambda = (u_0, u'_0, u'_1) is the start position and the start
// and end phase velocities du/ds (zero in the paper's experiments and in tbe's candidates).
//
// The basis is one scalar function per parameter, shared by every joint: each joint's positions
// are the same linear map of that joint's parameter column. The map is built once per N by
// solving the clamped-spline (C2 at interior knots) tridiagonal system for the knot slopes as a
// linear function of the parameters; inside a segment the spline is the cubic Hermite
// interpolant of the two knot positions and slopes.
//
// Time scaling: t = T s, so dq/dt = u'(s) / T and d2q/dt2 = u''(s) / T^2. The minimum duration
// that keeps every joint within its scaled velocity and acceleration limits is computed exactly
// (u' is quadratic and u'' linear on each segment, so their extremes are found in closed form).
#pragma once

#include <array>
#include <cstddef>

#include <mujoco/mujoco.h>
#include <Eigen/Dense>

#include "tbe/engine/mujoco/impedance.hpp"
#include "tbe/engine/mujoco/scene.hpp"

namespace tbe {

// The parameter layout of Eq. 22 for N via-points: indices 0..N-1 are theta_1..theta_N, then
// N is u_0, N+1 is u'_0 (= du/ds at s = 0), N+2 is u'_1 (= du/ds at s = 1).
class SplineBasis {
 public:
  // Throws InputError if n_via < 1.
  explicit SplineBasis(int n_via);

  [[nodiscard]] int n_via() const { return n_via_; }
  [[nodiscard]] int n_params() const { return n_via_ + 3; }
  [[nodiscard]] int segments() const { return n_via_; }
  [[nodiscard]] double knot(int n) const { return static_cast<double>(n) / n_via_; }

  // The row Phi(s) = [Phi_theta(s), Phi_lambda(s)] of the `order`-th phase derivative
  // (0 position, 1 d/ds, 2 d2/ds2) at phase s (clamped to [0, 1]). `out` has n_params() entries.
  // Throws InputError for an order outside 0..2.
  void weights(double s, int order, double* out) const;
  // Same, but with the cubic of segment `segment` (0..segments()-1, covering
  // [knot(segment), knot(segment + 1)]) evaluated at s, even outside that interval; used to
  // compare one-sided limits at a knot.
  void segment_weights(int segment, double s, int order, double* out) const;

  // The knot slopes du/ds at s_0..s_N as a linear map of the parameters,
  // (N+1 x N+3): slopes = knot_slope_map() * params.
  [[nodiscard]] const Eigen::MatrixXd& knot_slope_map() const { return slope_map_; }

  // The segment holding phase s (s clamped to [0, 1]; s = 1 belongs to the last segment).
  [[nodiscard]] int segment_of(double s) const;

 private:
  int n_via_;
  Eigen::MatrixXd slope_map_;  // (N+1 x N+3)
};

// A spline through concrete via-points for `dof` joints. Positions and slopes at the knots are
// precomputed (from the basis), so evaluation costs one cubic per joint. Evaluation uses the
// Hermite form, so the spline returns the via-points, q0 and the end velocities exactly (bit for
// bit) at the knots.
class ViaPointSpline {
 public:
  // q0 (dof) start; via (N x dof) via-points, row n-1 passed at s = n/N; dq0_phase, dq1_phase
  // (dof) are du/ds at s = 0 and s = 1 (phase units, rad per unit phase; zero for rest-to-rest).
  // Throws InputError on mismatched sizes, N < 1, or a non-finite entry.
  ViaPointSpline(const Eigen::VectorXd& q0, const Eigen::MatrixXd& via,
                 const Eigen::VectorXd& dq0_phase, const Eigen::VectorXd& dq1_phase);
  // Rest-to-rest: zero start and end velocity.
  ViaPointSpline(const Eigen::VectorXd& q0, const Eigen::MatrixXd& via);
  // Re-targets this spline (same checks and result as constructing it anew) and reuses its
  // storage: no allocation when the number of via-points and joints are unchanged.
  void assign(const Eigen::VectorXd& q0, const Eigen::MatrixXd& via,
              const Eigen::VectorXd& dq0_phase, const Eigen::VectorXd& dq1_phase);

  [[nodiscard]] int dof() const { return static_cast<int>(params_.cols()); }
  [[nodiscard]] const SplineBasis& basis() const { return basis_; }
  // The stacked parameters (N+3 x dof) in the basis' layout.
  [[nodiscard]] const Eigen::MatrixXd& params() const { return params_; }

  // The `order`-th phase derivative (0, 1, 2) of every joint at s in [0, 1] (clamped), into
  // out (dof).
  void evaluate(double s, int order, double* out) const;
  // The cubic of one segment evaluated at s (see SplineBasis::segment_weights), into out (dof).
  void evaluate_segment(int segment, double s, int order, double* out) const;
  [[nodiscard]] Eigen::VectorXd position(double s) const;
  [[nodiscard]] Eigen::VectorXd velocity(double s) const;      // du/ds
  [[nodiscard]] Eigen::VectorXd acceleration(double s) const;  // d2u/ds2

  // max over s in [0, 1] of |du_j/ds| and |d2u_j/ds2| per joint (exact), each (dof).
  [[nodiscard]] Eigen::VectorXd max_abs_velocity() const;
  [[nodiscard]] Eigen::VectorXd max_abs_acceleration() const;
  // The same into out (dof), without allocating.
  void max_abs_velocity(double* out) const;
  void max_abs_acceleration(double* out) const;

 private:
  SplineBasis basis_;
  Eigen::MatrixXd params_;   // (N+3 x dof)
  Eigen::MatrixXd knots_;    // (N+1 x dof) positions at s_0..s_N
  Eigen::MatrixXd hslopes_;  // (N+1 x dof) h * du/ds at s_0..s_N, h = 1/N
  Eigen::MatrixXd coeff_;    // (4N x dof): segment i holds c0..c3 of u = sum c_k t^k, t in [0, 1]
};

// Franka's published joint limits (datasheet).
inline constexpr std::array<double, kMaxArmDof> kPandaVelocityLimit{2.175, 2.175, 2.175, 2.175,
                                                                    2.61,  2.61,  2.61};  // rad/s
inline constexpr std::array<double, kMaxArmDof> kPandaAccelerationLimit{15, 7.5, 10, 12.5,
                                                                        15, 20,  20};  // rad/s^2

// How a spline is turned into a time-sampled reference.
struct TrajectoryTiming {
  std::array<double, kMaxArmDof> velocity_limit = kPandaVelocityLimit;          // rad/s
  std::array<double, kMaxArmDof> acceleration_limit = kPandaAccelerationLimit;  // rad/s^2
  // The share of the limits a candidate may use. 0.5 keeps exploration gentle (moderate contact
  // speeds, and headroom for the impedance controller's tracking); must be in (0, 1].
  double velocity_scale = 0.5;
  double acceleration_scale = 0.5;
  double dt = 0.001;          // s, sampling period (the 1 kHz control rate)
  double min_duration = 0.0;  // s, lower bound on T (a motionless spline still gets one sample)
};

// The limits stored in a model's custom numeric fields `panda_dq_max` / `panda_ddq_max` (7 values
// each, see scenes/panda.xml) over the published defaults; fields that are absent or of the
// wrong size leave the defaults.
TrajectoryTiming timing_from_model(const mjModel& m, TrajectoryTiming base = {});

// `base` with the robot's velocity and acceleration limits (RobotDescription::velocity_limits,
// acceleration_limits; the Panda's are kPandaVelocityLimit, kPandaAccelerationLimit).
TrajectoryTiming robot_timing(const RobotDescription& robot, TrajectoryTiming base = {});

// The smallest T (s) with |u'_j(s)| / T <= velocity_scale * velocity_limit_j and
// |u''_j(s)| / T^2 <= acceleration_scale * acceleration_limit_j for all s and joints j, before
// rounding to dt and before min_duration. Zero for a motionless spline. Throws InputError for a
// spline with dof != 7 or invalid timing.
double minimum_duration(const ViaPointSpline& spline, const TrajectoryTiming& timing);

// Samples the spline at t_k = (k + 1) dt, k = 0..K-1, with K = ceil(T / dt) and
// T = max(minimum_duration, min_duration) rounded up to a whole number of periods (K >= 1), so
// the first sample is one period after the start (the command for the first control step) and
// the last one is exactly the final via-point with zero velocity. q and dq are (K x 7);
// dq = u'(t / T) / T. Rounding T up only lowers velocities and accelerations, so the limits
// still hold. Throws InputError for dof != 7 or invalid timing.
JointTrajectory sample_trajectory(const ViaPointSpline& spline, const TrajectoryTiming& timing);
// The same into `out`, reusing its storage (no allocation once its capacity suffices).
void sample_trajectory(const ViaPointSpline& spline, const TrajectoryTiming& timing,
                       JointTrajectory& out);
// Same with a given duration (s, > 0; rounded up to a whole number of periods dt).
JointTrajectory sample_trajectory(const ViaPointSpline& spline, double duration, double dt);

}  // namespace tbe
