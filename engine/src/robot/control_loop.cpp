// The 1 kHz control loop of the hardware shim and the execution of a joint trajectory through it.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/robot/robot_interface.hpp"

namespace tbe {
namespace {

// Relative and absolute slack when checking a backend's reported torque against the limits, so
// that round-off in a backend's own limiter never reads as a violation.
constexpr double kTorqueSlackRel = 1e-9;
constexpr double kTorqueSlackAbs = 1e-9;

std::string first_non_finite(const JointImpedanceCommand& c) {
  auto check = [](const char* name, const JointVector& v) -> std::string {
    for (int j = 0; j < kPandaJoints; ++j) {
      if (!std::isfinite(v[j])) {
        std::ostringstream os;
        os << name << "[" << j << "] = " << v[j];
        return os.str();
      }
    }
    return {};
  };
  if (auto s = check("q_d", c.q_d); !s.empty()) return s;
  if (auto s = check("dq_d", c.dq_d); !s.empty()) return s;
  if (c.gains) {
    if (auto s = check("stiffness", c.gains->stiffness); !s.empty()) return s;
    if (auto s = check("damping", c.gains->damping); !s.empty()) return s;
  }
  if (!std::isfinite(c.finger_width)) return "finger_width = " + std::to_string(c.finger_width);
  if (!std::isfinite(c.grasp_force)) return "grasp_force = " + std::to_string(c.grasp_force);
  return "?";
}

// Why a finite command is unusable ("" if it is fine).
std::string invalid_field(const JointImpedanceCommand& c) {
  if (c.gains) {
    for (int j = 0; j < kPandaJoints; ++j) {
      if (c.gains->stiffness[j] < 0) return "negative stiffness on joint " + std::to_string(j);
      if (c.gains->damping[j] < 0) return "negative damping on joint " + std::to_string(j);
    }
  }
  if (c.finger_width < 0) return "negative finger_width";
  if (c.grasp_force < 0) return "negative grasp_force";
  return {};
}

std::string format_force(double f) {
  std::ostringstream os;
  os.precision(3);
  os << f;
  return os.str();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// ControlLoop

ControlLoop::ControlLoop(RobotBackend& backend, const ControlLoopConfig& config,
                         const WorldModel& world)
    : backend_(backend),
      cfg_(config),
      lim_(backend.limits()),
      dt_(backend.cycle_period()),
      limiter_(lim_, dt_) {
  if (std::isnan(cfg_.reflex_force) || !(cfg_.reflex_force > 0)) {
    throw InputError("control loop: reflex_force must be positive");
  }
  set_early_stop_force(world.stop_force);
  if (!(std::abs(dt_ - world.time.control_period) <= 1e-12)) {
    throw InputError("control loop: the robot's cycle is not the world's control_period");
  }
  if (cfg_.max_missed_cycles < 1) throw InputError("control loop: max_missed_cycles must be >= 1");
  if (cfg_.max_sensor_dropouts < 1) {
    throw InputError("control loop: max_sensor_dropouts must be >= 1");
  }
}

void ControlLoop::latch(LoopMode mode, MotionEnd reason, std::string message) {
  mode_ = mode;
  mode_reason_ = reason;
  mode_message_ = std::move(message);
}

void ControlLoop::hold_at(const JointVector& q, const JointImpedanceCommand& like) {
  hold_ = like;
  hold_.q_d = q;
  hold_.dq_d.fill(0.0);
  hold_.motion_finished = false;
  have_hold_ = true;
  send(hold_);
}

void ControlLoop::send(const JointImpedanceCommand& c) {
  backend_.write_command(c);
  last_sent_q_ = c.q_d;
  have_sent_ = true;
}

bool ControlLoop::observe(const RobotState& raw, RobotState& usable, MotionOutcome& out) {
  const bool ok = raw.fresh && state_is_finite(raw);
  if (!ok) {
    ++out.sensor_dropouts;
    ++consecutive_dropouts_;
    if (have_usable_) {
      usable = last_usable_;
    } else {
      usable = raw;
    }
    usable.fresh = false;
    if (consecutive_dropouts_ >= cfg_.max_sensor_dropouts && mode_ != LoopMode::stopped) {
      latch(LoopMode::stopped, MotionEnd::sensor_dropout,
            std::to_string(consecutive_dropouts_) + " consecutive sensor dropouts at cycle " +
                std::to_string(raw.cycle));
      // The robot's pose is unknown now; it was tracking the set-points: hold the last one.
      if (have_sent_) {
        hold_at(last_sent_q_, hold_);
      } else if (have_usable_) {
        hold_at(last_usable_.q, hold_);
      }
      return false;
    }
    return true;
  }
  consecutive_dropouts_ = 0;
  if (have_usable_ && raw.cycle < last_usable_.cycle) {
    // The backend was reset (its cycle counter went back): the old hold pose means nothing now.
    have_hold_ = false;
    have_sent_ = false;
    have_usable_ = false;
    consecutive_missed_ = 0;
  }
  // The backend's applied torque must respect the torque and torque-rate limits.
  std::string violation;
  for (int j = 0; j < kPandaJoints && violation.empty(); ++j) {
    const double t = raw.tau_commanded[j];
    if (std::abs(t) > lim_.tau_max[j] * (1 + kTorqueSlackRel) + kTorqueSlackAbs) {
      violation = "joint " + std::to_string(j + 1) + " torque " + format_force(t) + " Nm beyond " +
                  format_force(lim_.tau_max[j]) + " Nm";
    } else if (have_usable_ && raw.cycle > last_usable_.cycle) {
      const double cycles = static_cast<double>(raw.cycle - last_usable_.cycle);
      const double step = lim_.dtau_max[j] * dt_ * cycles;
      if (std::abs(t - last_usable_.tau_commanded[j]) >
          step * (1 + kTorqueSlackRel) + kTorqueSlackAbs) {
        violation = "joint " + std::to_string(j + 1) + " torque rate beyond " +
                    format_force(lim_.dtau_max[j]) + " Nm/s";
      }
    }
  }
  last_usable_ = raw;
  have_usable_ = true;
  usable = raw;
  if (!violation.empty()) {
    if (mode_ != LoopMode::stopped) {
      latch(LoopMode::stopped, MotionEnd::torque_limit_violation,
            "backend applied a torque beyond the limits: " + violation);
      hold_at(raw.q, hold_);
      return false;
    }
    return true;
  }
  const double force = external_force_norm(raw);
  out.max_force = std::max(out.max_force, force);
  if (force > cfg_.reflex_force && mode_ == LoopMode::ready) {
    latch(LoopMode::reflex, MotionEnd::reflex,
          "reflex stop: ||F_ext|| = " + format_force(force) + " N > " +
              format_force(cfg_.reflex_force) + " N at cycle " + std::to_string(raw.cycle) +
              "; call recover()");
    hold_at(raw.q, hold_);
    return false;
  }
  return true;
}

bool ControlLoop::count_cycle(const CycleReport& report, MotionOutcome& out) {
  ++out.cycles;
  if (!report.command_missed) {
    consecutive_missed_ = 0;
    return true;
  }
  ++out.missed_cycles;
  ++consecutive_missed_;
  if (consecutive_missed_ >= cfg_.max_missed_cycles && mode_ != LoopMode::stopped) {
    latch(LoopMode::stopped, MotionEnd::missed_cycles,
          std::to_string(consecutive_missed_) + " consecutive missed cycles");
    hold_at(have_usable_ ? last_usable_.q : hold_.q_d, hold_);
    return false;
  }
  return true;
}

void ControlLoop::set_early_stop_force(double force) {
  if (std::isnan(force) || !(force > 0)) {
    throw InputError("control loop: early_stop_force must be positive (+inf disables it)");
  }
  early_stop_force_ = force;
}

MotionOutcome ControlLoop::run(const Callback& callback, std::uint64_t max_cycles) {
  MotionOutcome out;
  if (mode_ != LoopMode::ready) {
    out.reason = mode_reason_;
    out.message = mode_message_;
    return out;
  }
  RobotState s;
  JointImpedanceCommand last_sent;
  bool early_stop_armed = false;
  for (std::uint64_t c = 0;; ++c) {
    const RobotState raw = backend_.read_state();
    if (!observe(raw, s, out)) {
      out.reason = mode_reason_;
      out.message = mode_message_;
      return out;
    }
    if (c == 0) {
      // The stream starts where the robot is, at rest.
      JointVector start = s.q;
      if (!all_finite(start)) {
        if (!have_hold_) {
          latch(LoopMode::stopped, MotionEnd::sensor_dropout,
                "no usable robot state to start from");
          out.reason = mode_reason_;
          out.message = mode_message_;
          return out;
        }
        start = hold_.q_d;
      }
      limiter_.reset(start);
      if (!have_hold_) {
        hold_ = JointImpedanceCommand{};
        hold_.q_d = start;
        hold_.finger_width = std::isfinite(s.finger_width) ? s.finger_width : hold_.finger_width;
        have_hold_ = true;
      }
      last_sent = hold_;
      last_sent.q_d = limiter_.position();
    }
    if (s.fresh) {
      const double force = external_force_norm(s);
      if (force <= early_stop_force_) {
        early_stop_armed = true;
      } else if (early_stop_armed) {
        hold_at(s.q, last_sent);
        out.reason = MotionEnd::early_stop_contact_force;
        out.message = "early stop: ||F_ext|| = " + format_force(force) + " N > " +
                      format_force(early_stop_force_) + " N at cycle " + std::to_string(s.cycle);
        return out;
      }
    }
    if (c >= max_cycles) {
      hold_at(limiter_.position(), last_sent);
      out.reason = MotionEnd::cycle_limit;
      out.message = "motion did not finish within " + std::to_string(max_cycles) + " cycles";
      return out;
    }
    JointImpedanceCommand req;
    try {
      req = callback(s, c);
    } catch (...) {
      hold_at(limiter_.position(), last_sent);
      throw;
    }
    if (!command_is_finite(req)) {
      hold_at(limiter_.position(), last_sent);
      out.reason = MotionEnd::non_finite_command;
      out.message = "non-finite command at motion cycle " + std::to_string(c) + ": " +
                    first_non_finite(req) + "; holding the last valid set-point";
      return out;
    }
    if (const std::string why = invalid_field(req); !why.empty()) {
      hold_at(limiter_.position(), last_sent);
      out.reason = MotionEnd::invalid_command;
      out.message = "invalid command at motion cycle " + std::to_string(c) + ": " + why +
                    "; holding the last valid set-point";
      return out;
    }
    JointImpedanceCommand sent = req;
    if (limiter_.limit(req.q_d, req.dq_d, sent.q_d, sent.dq_d)) ++out.limited_cycles;
    send(sent);
    last_sent = sent;
    const CycleReport report = backend_.advance();
    if (!count_cycle(report, out)) {
      out.reason = mode_reason_;
      out.message = mode_message_;
      return out;
    }
    if (req.motion_finished) {
      hold_ = sent;
      hold_.dq_d.fill(0.0);
      hold_.motion_finished = false;
      have_hold_ = true;
      // The robot keeps the last command until the next one; make that the hold (zero velocity).
      send(hold_);
      out.reason = MotionEnd::finished;
      return out;
    }
  }
}

MotionOutcome ControlLoop::hold(std::uint64_t cycles) {
  MotionOutcome out;
  RobotState s;
  for (std::uint64_t c = 0; c < cycles; ++c) {
    const RobotState raw = backend_.read_state();
    observe(raw, s, out);
    if (!have_hold_) {
      if (!all_finite(s.q)) {
        // Nothing to hold yet: the backend keeps its own last command.
        count_cycle(backend_.advance(), out);
        continue;
      }
      hold_ = JointImpedanceCommand{};
      hold_.q_d = s.q;
      hold_.finger_width = std::isfinite(s.finger_width) ? s.finger_width : hold_.finger_width;
      have_hold_ = true;
    }
    send(hold_);
    count_cycle(backend_.advance(), out);
  }
  out.reason = mode_ == LoopMode::ready ? MotionEnd::finished : mode_reason_;
  out.message = mode_message_;
  return out;
}

void ControlLoop::recover() {
  if (mode_ == LoopMode::reflex) latch(LoopMode::ready, MotionEnd::finished, {});
}

void ControlLoop::reset() {
  latch(LoopMode::ready, MotionEnd::finished, {});
  have_hold_ = false;
  have_sent_ = false;
  have_usable_ = false;
  last_usable_ = RobotState{};
  consecutive_missed_ = 0;
  consecutive_dropouts_ = 0;
}

// ---------------------------------------------------------------------------------------------
// execute_trajectory

bool ExecutionResult::any_contact() const {
  return std::any_of(z.begin(), z.end(), [](std::uint8_t v) { return v != 0; });
}

ExecutionResult execute_trajectory(ControlLoop& loop, const JointTrajectory& traj,
                                   const ExecutionConfig& cfg) {
  const std::size_t steps = traj.steps();
  if (steps == 0) throw InputError("execute_trajectory: the trajectory has no samples");
  if (traj.q.size() != steps * kMaxArmDof || traj.dq.size() != traj.q.size()) {
    throw InputError("execute_trajectory: q and dq must both hold steps x 7 values");
  }
  const double cycle = loop.backend().cycle_period();
  if (!std::isfinite(traj.dt) || !(traj.dt > 0)) {
    throw InputError("execute_trajectory: trajectory dt must be positive");
  }
  const double ratio = traj.dt / cycle;
  const auto m = static_cast<std::uint64_t>(std::llround(ratio));
  if (m < 1 || std::abs(ratio - static_cast<double>(m)) > 1e-6) {
    throw InputError("execute_trajectory: trajectory dt must be a whole multiple of the " +
                     std::to_string(cycle) + " s cycle");
  }
  if (!std::isfinite(cfg.measurement_period) || !(cfg.measurement_period > 0)) {
    throw InputError("execute_trajectory: measurement_period must be positive");
  }
  if (!std::isfinite(cfg.contact_threshold) || cfg.contact_threshold < 0) {
    throw InputError("execute_trajectory: contact_threshold must be finite and >= 0");
  }
  if (cfg.sensing_joints < 1 || cfg.sensing_joints > static_cast<std::size_t>(kMaxArmDof)) {
    throw InputError("execute_trajectory: sensing_joints must be in [1, 7]");
  }
  if (!std::isfinite(cfg.settle_time) || cfg.settle_time < 0) {
    throw InputError("execute_trajectory: settle_time must be finite and >= 0");
  }
  const auto period = static_cast<std::uint64_t>(
      std::max<long long>(1, std::llround(cfg.measurement_period / cycle)));
  const auto settle = static_cast<std::uint64_t>(std::llround(cfg.settle_time / cycle));
  const std::uint64_t total = static_cast<std::uint64_t>(steps) * m + settle;

  ExecutionResult res;
  const std::size_t n_expected = static_cast<std::size_t>(total / period + 1);
  res.z.reserve(n_expected);
  res.t_meas.reserve(n_expected);
  res.step_meas.reserve(n_expected);
  res.q_meas.reserve(n_expected * kMaxArmDof);
  res.contact_torque.reserve(n_expected);
  res.stale.reserve(n_expected);

  // Samples reached by the last command the loop sent (sample k is the set-point for time
  // (k + 1) dt, i.e. it is reached by the command of cycle (k + 1) m - 1).
  std::size_t reached = 0;
  std::size_t pending_reached = 0;
  std::uint64_t calls = 0;
  bool period_any = false;
  std::uint64_t last_recorded = 0;
  auto record = [&](const RobotState& s, std::uint64_t c, bool z_value) {
    res.z.push_back(z_value ? 1 : 0);
    res.t_meas.push_back(static_cast<double>(c) * cycle);
    res.step_meas.push_back(reached > 0 ? reached - 1 : 0);
    res.q_meas.insert(res.q_meas.end(), s.q.begin(), s.q.end());
    res.contact_torque.push_back(contact_torque_norm(s, cfg.sensing_joints));
    res.stale.push_back(s.fresh ? 0 : 1);
    last_recorded = c;
    period_any = false;
  };
  auto signal = [&](const RobotState& s) {
    const double norm = contact_torque_norm(s, cfg.sensing_joints);
    return std::isfinite(norm) && norm > cfg.contact_threshold;  // contact_signal's test
  };
  auto take = [&](const RobotState& s, std::uint64_t c, bool on_grid) {
    const bool zs = signal(s);
    if (s.fresh) period_any = period_any || zs;
    if (!on_grid) return;
    record(s, c, cfg.aggregation == ContactAggregation::any ? period_any : zs);
  };

  const JointTrajectory* tp = &traj;
  const std::uint64_t motion_cycles = static_cast<std::uint64_t>(steps) * m;
  auto callback = [&, tp](const RobotState& s, std::uint64_t c) {
    // Every call after the first means the previous call's command was sent.
    if (calls > 0) reached = pending_reached;
    ++calls;
    if (c == 0) {
      res.start_state = s;
    } else {
      take(s, c, c % period == 0);
    }
    // The command of cycle c is the set-point for time (c + 1) cycle: between sample lo and
    // lo + 1 (lo = -1: the start pose at rest), linearly.
    JointImpedanceCommand cmd;
    const std::uint64_t ahead = c + 1;  // cycles from the motion start to this command's time
    if (ahead >= motion_cycles) {
      const double* q = tp->q_at(steps - 1);
      for (int j = 0; j < kMaxArmDof; ++j) cmd.q_d[j] = q[j];
      if (ahead == motion_cycles) {
        const double* dq = tp->dq_at(steps - 1);
        for (int j = 0; j < kMaxArmDof; ++j) cmd.dq_d[j] = dq[j];
      }  // settling: zero velocity
    } else {
      const std::uint64_t hi = ahead / m;  // sample hi - 1 lies at or before this time
      const std::uint64_t rem = ahead % m;
      const double frac = static_cast<double>(rem) / static_cast<double>(m);
      const double* q1 = tp->q_at(rem == 0 ? hi - 1 : hi);
      const double* dq1 = tp->dq_at(rem == 0 ? hi - 1 : hi);
      const double* q0 = rem == 0 ? q1 : (hi > 0 ? tp->q_at(hi - 1) : res.start_state.q.data());
      const double* dq0 = rem == 0 ? dq1 : (hi > 0 ? tp->dq_at(hi - 1) : nullptr);
      for (int j = 0; j < kMaxArmDof; ++j) {
        const double v0 = dq0 ? dq0[j] : 0.0;
        cmd.q_d[j] = rem == 0 ? q1[j] : q0[j] + frac * (q1[j] - q0[j]);
        cmd.dq_d[j] = rem == 0 ? dq1[j] : v0 + frac * (dq1[j] - v0);
      }
    }
    cmd.gains = cfg.gains;
    cmd.finger_width = tp->finger_width;
    cmd.grasp_force = cfg.grasp_force;
    cmd.motion_finished = c + 1 >= total;
    pending_reached = static_cast<std::size_t>(std::min<std::uint64_t>(ahead / m, steps));
    return cmd;
  };

  res.outcome = loop.run(callback, total);
  // The last call's command was sent unless the loop rejected it.
  const bool last_rejected = res.outcome.reason == MotionEnd::non_finite_command ||
                             res.outcome.reason == MotionEnd::invalid_command;
  if (calls > 0 && !last_rejected) reached = pending_reached;
  if (calls == 0) res.start_state = loop.read_state();
  RobotState fin = loop.read_state();
  if (!fin.fresh || !state_is_finite(fin)) {
    const std::uint64_t cyc = fin.cycle;
    fin = loop.last_usable_state();
    fin.fresh = false;
    fin.cycle = cyc;
  }
  res.final_state = fin;
  const std::uint64_t done = res.outcome.cycles;
  if (done > 0 && done > last_recorded) take(fin, done, true);
  res.executed_steps = reached;
  return res;
}

}  // namespace tbe
