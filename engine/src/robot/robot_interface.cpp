#include "tbe/engine/robot/robot_interface.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "tbe/engine/core/errors.hpp"

namespace tbe {

static_assert(kPandaJoints == kMaxArmDof, "the shim and the scene must agree on the arm's joints");

bool all_finite(const JointVector& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

// ---------------------------------------------------------------------------------------------
// Limits, state helpers

void validate_limits(const PandaLimits& l) {
  for (int j = 0; j < kPandaJoints; ++j) {
    const bool ok = std::isfinite(l.q_min[j]) && std::isfinite(l.q_max[j]) &&
                    l.q_min[j] < l.q_max[j] && std::isfinite(l.dq_max[j]) && l.dq_max[j] > 0 &&
                    std::isfinite(l.ddq_max[j]) && l.ddq_max[j] > 0 &&
                    std::isfinite(l.tau_max[j]) && l.tau_max[j] > 0 &&
                    std::isfinite(l.dtau_max[j]) && l.dtau_max[j] > 0;
    if (!ok)
      throw InputError("robot limits: joint " + std::to_string(j + 1) + " has an invalid limit");
  }
}

double external_force_norm(const RobotState& s) {
  return std::sqrt(s.wrench_ext[0] * s.wrench_ext[0] + s.wrench_ext[1] * s.wrench_ext[1] +
                   s.wrench_ext[2] * s.wrench_ext[2]);
}

double contact_torque_norm(const RobotState& s, std::size_t sensing_joints) {
  if (sensing_joints < 1 || sensing_joints > s.tau_ext_estimated.size()) {
    throw InputError("contact_torque_norm: sensing_joints must be in [1, 7]");
  }
  double sq = 0;
  for (std::size_t j = 0; j < sensing_joints; ++j) {
    sq += s.tau_ext_estimated[j] * s.tau_ext_estimated[j];
  }
  return std::sqrt(sq);
}

bool contact_signal(const RobotState& s, double threshold, std::size_t sensing_joints) {
  return contact_torque_norm(s, sensing_joints) > threshold;
}

bool state_is_finite(const RobotState& s) {
  return all_finite(s.q) && all_finite(s.dq) && all_finite(s.q_d) && all_finite(s.dq_d) &&
         all_finite(s.tau_measured) && all_finite(s.tau_commanded) &&
         all_finite(s.tau_ext_estimated) &&
         std::all_of(s.wrench_ext.begin(), s.wrench_ext.end(),
                     [](double x) { return std::isfinite(x); }) &&
         std::isfinite(s.finger_width) && std::isfinite(s.time);
}

bool command_is_finite(const JointImpedanceCommand& c) {
  return all_finite(c.q_d) && all_finite(c.dq_d) &&
         (!c.gains || (all_finite(c.gains->stiffness) && all_finite(c.gains->damping))) &&
         std::isfinite(c.finger_width) && std::isfinite(c.grasp_force);
}

RobotBackend::~RobotBackend() = default;

std::string_view to_string(MotionEnd e) noexcept {
  switch (e) {
    case MotionEnd::finished:
      return "finished";
    case MotionEnd::early_stop_contact_force:
      return "early_stop_contact_force";
    case MotionEnd::reflex:
      return "reflex";
    case MotionEnd::non_finite_command:
      return "non_finite_command";
    case MotionEnd::invalid_command:
      return "invalid_command";
    case MotionEnd::missed_cycles:
      return "missed_cycles";
    case MotionEnd::sensor_dropout:
      return "sensor_dropout";
    case MotionEnd::torque_limit_violation:
      return "torque_limit_violation";
    case MotionEnd::cycle_limit:
      return "cycle_limit";
  }
  return "unknown";
}

// ---------------------------------------------------------------------------------------------
// TorqueLimiter

TorqueLimiter::TorqueLimiter(const PandaLimits& limits, double dt) {
  validate_limits(limits);
  if (!(dt > 0) || !std::isfinite(dt))
    throw InputError("torque limiter: cycle period must be positive");
  for (int j = 0; j < kPandaJoints; ++j) {
    tau_max_[j] = limits.tau_max[j];
    step_max_[j] = limits.dtau_max[j] * dt;
  }
}

void TorqueLimiter::reset(const JointVector& tau_now) {
  for (int j = 0; j < kPandaJoints; ++j) {
    const double t = std::isfinite(tau_now[j]) ? tau_now[j] : 0.0;
    last_[j] = std::clamp(t, -tau_max_[j], tau_max_[j]);
  }
  limited_ = false;
}

JointVector TorqueLimiter::limit(const JointVector& tau) {
  JointVector out{};
  limited_ = false;
  for (int j = 0; j < kPandaJoints; ++j) {
    // A non-finite torque (a diverged model) is replaced by the previous one.
    const double want = std::isfinite(tau[j]) ? tau[j] : last_[j];
    double t = std::clamp(want, last_[j] - step_max_[j], last_[j] + step_max_[j]);
    t = std::clamp(t, -tau_max_[j], tau_max_[j]);
    if (t != tau[j]) limited_ = true;
    out[j] = t;
  }
  last_ = out;
  return out;
}

// ---------------------------------------------------------------------------------------------
// SetpointLimiter

SetpointLimiter::SetpointLimiter(const PandaLimits& limits, double dt) : lim_(limits), dt_(dt) {
  validate_limits(limits);
  if (!(dt > 0) || !std::isfinite(dt))
    throw InputError("set-point limiter: cycle period must be positive");
}

void SetpointLimiter::reset(const JointVector& q) {
  for (int j = 0; j < kPandaJoints; ++j) x_[j] = std::clamp(q[j], lim_.q_min[j], lim_.q_max[j]);
  r_ = x_;
  v_.fill(0.0);
  dq_.fill(0.0);
}

bool SetpointLimiter::limit(const JointVector& q_req, const JointVector& dq_req, JointVector& q_out,
                            JointVector& dq_out) {
  bool changed = false;
  for (int j = 0; j < kPandaJoints; ++j) {
    const double vmax = lim_.dq_max[j];
    const double dv = lim_.ddq_max[j] * dt_;  // largest velocity change per cycle
    const double r = std::clamp(q_req[j], lim_.q_min[j], lim_.q_max[j]);
    const double v_ff = std::clamp(dq_req[j], -vmax, vmax);
    // The reference's own velocity, from its positions (a caller may send positions only).
    const double v_ref = std::clamp((r - r_[j]) / dt_, -vmax, vmax);
    r_[j] = r;
    const double x = x_[j];
    const double v = v_[j];
    const double v_step = (r - x) / dt_;
    double x_new = 0;
    double v_new = 0;
    double dq_new = 0;
    // A tiny slack so that a stream planned exactly at the limits is not flagged by round-off.
    const double slack = 1e-9;
    const double tol = dv * (1 + slack) + 1e-12;
    if (std::abs(v_step) <= vmax * (1 + slack) && std::abs(v_step - v) <= tol &&
        std::abs(v_step - v_ref) <= tol) {
      x_new = r;
      v_new = v_step;
      dq_new = std::clamp(v_ff, dq_[j] - dv, dq_[j] + dv);
      if (r != q_req[j] || dq_new != dq_req[j]) changed = true;
    } else {
      changed = true;
      const double e = r - x;
      const double ae = std::abs(e);
      // Largest speed v from which steps decelerating by dv each (v, v - dv, ..., down to 0)
      // cover at most ae: with m whole steps beyond the first, dt ((m + 1) v - dv m (m + 1) / 2)
      // <= ae, m = floor(n) for the continuous n with dt dv n (n + 1) / 2 = ae.
      const double n = -0.5 + std::sqrt(0.25 + 2.0 * ae / (dv * dt_));
      const double mf = std::floor(std::max(n, 0.0));
      const double v_brake = (ae / dt_ + dv * mf * (mf + 1) / 2) / (mf + 1);
      const double v_rel = std::min(ae / dt_, v_brake);
      double v_des = v_ref + (e >= 0 ? v_rel : -v_rel);
      v_des = std::clamp(v_des, -vmax, vmax);
      v_new = std::clamp(v_des, v - dv, v + dv);
      x_new = std::clamp(x + v_new * dt_, lim_.q_min[j], lim_.q_max[j]);
      v_new = (x_new - x) / dt_;
      dq_new = v_new;
    }
    x_[j] = x_new;
    v_[j] = v_new;
    dq_[j] = dq_new;
    q_out[j] = x_new;
    dq_out[j] = dq_new;
  }
  return changed;
}

}  // namespace tbe
