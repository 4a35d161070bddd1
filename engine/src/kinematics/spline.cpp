#include "tbe/engine/kinematics/spline.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/headroom.hpp"
#include "tbe/engine/core/errors.hpp"

namespace tbe {
namespace {

// Cubic Hermite basis on t in [0, 1] and its first two t-derivatives:
// (h00, h10, h01, h11) multiply (p_i, h m_i, p_{i+1}, h m_{i+1}).
std::array<double, 4> hermite(double t, int order) {
  const double t2 = t * t, t3 = t2 * t;
  switch (order) {
    case 0:
      return {2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + t, -2 * t3 + 3 * t2, t3 - t2};
    case 1:
      return {6 * t2 - 6 * t, 3 * t2 - 4 * t + 1, -6 * t2 + 6 * t, 3 * t2 - 2 * t};
    case 2:
      return {12 * t - 6, 6 * t - 4, -12 * t + 6, 6 * t - 2};
    default:
      throw InputError("spline: derivative order must be 0, 1 or 2, got " + std::to_string(order));
  }
}

template <class Derived>  // any dense expression: no temporary copy of a vector
void check_finite(const Eigen::DenseBase<Derived>& a, const char* what) {
  if (!a.allFinite()) throw InputError(std::string("spline: non-finite value in ") + what);
}

void check_timing(const TrajectoryTiming& t) {
  for (int j = 0; j < kMaxArmDof; ++j) {
    if (!(t.velocity_limit[j] > 0) || !std::isfinite(t.velocity_limit[j]) ||
        !(t.acceleration_limit[j] > 0) || !std::isfinite(t.acceleration_limit[j])) {
      throw InputError("trajectory timing: limits must be positive and finite");
    }
  }
  if (!(t.velocity_scale > 0 && t.velocity_scale <= 1) ||
      !(t.acceleration_scale > 0 && t.acceleration_scale <= 1)) {
    throw InputError("trajectory timing: velocity_scale and acceleration_scale must be in (0, 1]");
  }
  if (!(t.dt > 0) || !std::isfinite(t.dt)) throw InputError("trajectory timing: dt must be > 0");
  if (!(t.min_duration >= 0) || !std::isfinite(t.min_duration)) {
    throw InputError("trajectory timing: min_duration must be >= 0");
  }
}

}  // namespace

SplineBasis::SplineBasis(int n_via) : n_via_(n_via) {
  if (n_via < 1) throw InputError("spline: need at least one via-point");
  const int n = n_via, np = n + 3;
  const double h = 1.0 / n;
  // Parameter column of knot position k (k = 0 is u_0, k >= 1 is theta_k).
  auto pcol = [n](int k) { return k == 0 ? n : k - 1; };
  slope_map_ = Eigen::MatrixXd::Zero(n + 1, np);
  slope_map_(0, n + 1) = 1.0;  // m_0 = u'_0
  slope_map_(n, n + 2) = 1.0;  // m_N = u'_1
  if (n >= 2) {
    // C2 at interior knot i (uniform spacing h): m_{i-1} + 4 m_i + m_{i+1} = 3 (p_{i+1} -
    // p_{i-1})/h.
    const int ni = n - 1;
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(ni, ni);  // (N-1 x N-1), tridiagonal
    Eigen::MatrixXd r = Eigen::MatrixXd::Zero(ni, np);  // (N-1 x N+3)
    for (int i = 1; i <= ni; ++i) {
      const int row = i - 1;
      a(row, row) = 4.0;
      if (i > 1) {
        a(row, row - 1) = 1.0;
      } else {
        r(row, n + 1) -= 1.0;
      }
      if (i < ni) {
        a(row, row + 1) = 1.0;
      } else {
        r(row, n + 2) -= 1.0;
      }
      r(row, pcol(i + 1)) += 3.0 / h;
      r(row, pcol(i - 1)) -= 3.0 / h;
    }
    // Strictly diagonally dominant, so LU without pivoting trouble; N is small.
    slope_map_.middleRows(1, ni) = a.partialPivLu().solve(r);
  }
}

int SplineBasis::segment_of(double s) const {
  s = std::clamp(s, 0.0, 1.0);
  return std::min(static_cast<int>(std::floor(s * n_via_)), n_via_ - 1);
}

void SplineBasis::segment_weights(int segment, double s, int order, double* out) const {
  if (segment < 0 || segment >= n_via_) throw InputError("spline: segment out of range");
  const int n = n_via_, np = n + 3;
  const double h = 1.0 / n;
  const double t = s * n - segment;  // exact 0 and 1 at the segment's knots
  const auto hb = hermite(t, order);
  const double scale = std::pow(h, -order);
  auto pcol = [n](int k) { return k == 0 ? n : k - 1; };
  for (int c = 0; c < np; ++c) {
    out[c] = scale * (hb[1] * h * slope_map_(segment, c) + hb[3] * h * slope_map_(segment + 1, c));
  }
  out[pcol(segment)] += scale * hb[0];
  out[pcol(segment + 1)] += scale * hb[2];
}

void SplineBasis::weights(double s, int order, double* out) const {
  s = std::clamp(s, 0.0, 1.0);
  segment_weights(segment_of(s), s, order, out);
}

ViaPointSpline::ViaPointSpline(const Eigen::VectorXd& q0, const Eigen::MatrixXd& via)
    : ViaPointSpline(q0, via, Eigen::VectorXd::Zero(q0.size()), Eigen::VectorXd::Zero(q0.size())) {}

ViaPointSpline::ViaPointSpline(const Eigen::VectorXd& q0, const Eigen::MatrixXd& via,
                               const Eigen::VectorXd& dq0_phase, const Eigen::VectorXd& dq1_phase)
    : basis_(static_cast<int>(via.rows())) {
  assign(q0, via, dq0_phase, dq1_phase);
}

void ViaPointSpline::assign(const Eigen::VectorXd& q0, const Eigen::MatrixXd& via,
                            const Eigen::VectorXd& dq0_phase, const Eigen::VectorXd& dq1_phase) {
  if (via.rows() != basis_.n_via()) basis_ = SplineBasis(static_cast<int>(via.rows()));
  const long dof = q0.size();
  if (dof < 1 || via.cols() != dof || dq0_phase.size() != dof || dq1_phase.size() != dof) {
    throw InputError("spline: q0, via-point columns and end velocities must have the same size");
  }
  check_finite(q0, "q0");
  check_finite(via, "via-points");
  check_finite(dq0_phase, "start velocity");
  check_finite(dq1_phase, "end velocity");
  const int n = basis_.n_via();
  params_.resize(n + 3, dof);
  params_.topRows(n) = via;
  params_.row(n) = q0.transpose();
  params_.row(n + 1) = dq0_phase.transpose();
  params_.row(n + 2) = dq1_phase.transpose();

  // Knot positions and slopes, then each segment's power-basis coefficients in t in [0, 1].
  const double h = 1.0 / n;
  knots_.resize(n + 1, dof);
  knots_.row(0) = params_.row(n);
  knots_.bottomRows(n) = via;
  hslopes_.resize(n + 1, dof);  // (N+1 x dof)
  hslopes_.noalias() = basis_.knot_slope_map() * params_;
  hslopes_ *= h;
  coeff_.resize(4 * n, dof);
  for (int i = 0; i < n; ++i) {
    const auto p0 = knots_.row(i), p1 = knots_.row(i + 1);
    const auto m0 = hslopes_.row(i), m1 = hslopes_.row(i + 1);
    coeff_.row(4 * i) = p0;
    coeff_.row(4 * i + 1) = m0;
    coeff_.row(4 * i + 2) = -3 * p0 - 2 * m0 + 3 * p1 - m1;
    coeff_.row(4 * i + 3) = 2 * p0 + m0 - 2 * p1 + m1;
  }
}

void ViaPointSpline::evaluate_segment(int segment, double s, int order, double* out) const {
  const int n = basis_.n_via();
  if (segment < 0 || segment >= n) throw InputError("spline: segment out of range");
  const double h = 1.0 / n;
  const double t = s * n - segment;   // exact 0 and 1 at the segment's knots
  const auto hb = hermite(t, order);  // throws for a bad order
  const double scale = order == 0 ? 1.0 : order == 1 ? 1.0 / h : 1.0 / (h * h);
  for (long j = 0; j < params_.cols(); ++j) {
    out[j] = scale * (hb[0] * knots_(segment, j) + hb[1] * hslopes_(segment, j) +
                      hb[2] * knots_(segment + 1, j) + hb[3] * hslopes_(segment + 1, j));
  }
}

void ViaPointSpline::evaluate(double s, int order, double* out) const {
  s = std::clamp(s, 0.0, 1.0);
  evaluate_segment(basis_.segment_of(s), s, order, out);
}

Eigen::VectorXd ViaPointSpline::position(double s) const {
  Eigen::VectorXd v(dof());
  evaluate(s, 0, v.data());
  return v;
}

Eigen::VectorXd ViaPointSpline::velocity(double s) const {
  Eigen::VectorXd v(dof());
  evaluate(s, 1, v.data());
  return v;
}

Eigen::VectorXd ViaPointSpline::acceleration(double s) const {
  Eigen::VectorXd v(dof());
  evaluate(s, 2, v.data());
  return v;
}

Eigen::VectorXd ViaPointSpline::max_abs_velocity() const {
  Eigen::VectorXd mx(dof());
  max_abs_velocity(mx.data());
  return mx;
}

Eigen::VectorXd ViaPointSpline::max_abs_acceleration() const {
  Eigen::VectorXd mx(dof());
  max_abs_acceleration(mx.data());
  return mx;
}

void ViaPointSpline::max_abs_velocity(double* mx) const {
  const int n = basis_.n_via();
  const double h = 1.0 / n;
  std::fill(mx, mx + dof(), 0.0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < dof(); ++j) {
      const double c1 = coeff_(4 * i + 1, j), c2 = coeff_(4 * i + 2, j), c3 = coeff_(4 * i + 3, j);
      // du/dt = c1 + 2 c2 t + 3 c3 t^2: extremes at the ends or at the vertex.
      auto d = [&](double t) { return std::abs(c1 + t * (2 * c2 + 3 * c3 * t)); };
      double m = std::max(d(0.0), d(1.0));
      if (c3 != 0) {
        const double tv = -c2 / (3 * c3);
        if (tv > 0 && tv < 1) m = std::max(m, d(tv));
      }
      mx[j] = std::max(mx[j], m / h);
    }
  }
}

void ViaPointSpline::max_abs_acceleration(double* mx) const {
  const int n = basis_.n_via();
  const double h = 1.0 / n;
  std::fill(mx, mx + dof(), 0.0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < dof(); ++j) {
      // d2u/dt2 = 2 c2 + 6 c3 t is linear: extremes at the segment ends.
      const double c2 = coeff_(4 * i + 2, j), c3 = coeff_(4 * i + 3, j);
      const double m = std::max(std::abs(2 * c2), std::abs(2 * c2 + 6 * c3));
      mx[j] = std::max(mx[j], m / (h * h));
    }
  }
}

TrajectoryTiming timing_from_model(const mjModel& m, TrajectoryTiming base) {
  auto read = [&](const char* name, std::array<double, kMaxArmDof>& dst) {
    const int id = mj_name2id(&m, mjOBJ_NUMERIC, name);
    if (id < 0 || m.numeric_size[id] != kMaxArmDof) return;
    const mjtNum* v = m.numeric_data + m.numeric_adr[id];
    for (int j = 0; j < kMaxArmDof; ++j) {
      if (!(v[j] > 0) || !std::isfinite(v[j])) return;
    }
    for (int j = 0; j < kMaxArmDof; ++j) dst[j] = v[j];
  };
  read("panda_dq_max", base.velocity_limit);
  read("panda_ddq_max", base.acceleration_limit);
  return base;
}

TrajectoryTiming robot_timing(const RobotDescription& robot, TrajectoryTiming base) {
  // An arm of fewer joints keeps base's limits in the padding slots (their motion is 0).
  const std::size_t n = robot.velocity_limits.size();
  if (n == 0 || n > kMaxArmDof || robot.acceleration_limits.size() != n) {
    throw InputError("trajectory timing: one velocity and acceleration limit per arm joint");
  }
  std::copy(robot.velocity_limits.begin(), robot.velocity_limits.end(),
            base.velocity_limit.begin());
  std::copy(robot.acceleration_limits.begin(), robot.acceleration_limits.end(),
            base.acceleration_limit.begin());
  return base;
}

double minimum_duration(const ViaPointSpline& spline, const TrajectoryTiming& timing) {
  if (spline.dof() != kMaxArmDof)
    throw InputError("trajectory timing: the spline must have 7 joints");
  check_timing(timing);
  std::array<double, kMaxArmDof> v{}, a{};
  spline.max_abs_velocity(v.data());
  spline.max_abs_acceleration(a.data());
  double t_v = 0, t_a2 = 0;
  for (int j = 0; j < kMaxArmDof; ++j) {
    t_v = std::max(t_v, v[j] / (timing.velocity_scale * timing.velocity_limit[j]));
    t_a2 = std::max(t_a2, a[j] / (timing.acceleration_scale * timing.acceleration_limit[j]));
  }
  return std::max(t_v, std::sqrt(t_a2));
}

namespace {

void sample_into(const ViaPointSpline& spline, double duration, double dt, JointTrajectory& traj) {
  if (spline.dof() != kMaxArmDof)
    throw InputError("trajectory sampling: the spline must have 7 joints");
  if (!(dt > 0) || !std::isfinite(dt)) throw InputError("trajectory sampling: dt must be > 0");
  if (!(duration > 0) || !std::isfinite(duration)) {
    throw InputError("trajectory sampling: duration must be > 0");
  }
  const double steps_real = std::ceil(duration / dt);
  if (steps_real > 1e8) throw InputError("trajectory sampling: more than 1e8 samples");
  const auto steps = static_cast<std::size_t>(std::max(1.0, steps_real));
  const double total = static_cast<double>(steps) * dt;  // T rounded up to whole periods
  traj.dt = dt;
  detail::resize_with_headroom(traj.q, steps * kMaxArmDof);
  detail::resize_with_headroom(traj.dq, steps * kMaxArmDof);
  for (std::size_t k = 0; k < steps; ++k) {
    const double s = static_cast<double>(k + 1) / static_cast<double>(steps);  // exactly 1 at end
    double* q = traj.q.data() + kMaxArmDof * k;
    double* dq = traj.dq.data() + kMaxArmDof * k;
    spline.evaluate(s, 0, q);
    spline.evaluate(s, 1, dq);
    for (int j = 0; j < kMaxArmDof; ++j) dq[j] /= total;
  }
}

}  // namespace

JointTrajectory sample_trajectory(const ViaPointSpline& spline, double duration, double dt) {
  JointTrajectory traj;
  sample_into(spline, duration, dt, traj);
  return traj;
}

void sample_trajectory(const ViaPointSpline& spline, const TrajectoryTiming& timing,
                       JointTrajectory& out) {
  const double t = std::max(minimum_duration(spline, timing), timing.min_duration);
  sample_into(spline, t > 0 ? t : timing.dt, timing.dt, out);
}

JointTrajectory sample_trajectory(const ViaPointSpline& spline, const TrajectoryTiming& timing) {
  JointTrajectory traj;
  sample_trajectory(spline, timing, traj);
  return traj;
}

}  // namespace tbe
