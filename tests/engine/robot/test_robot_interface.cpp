// The hardware shim's loop, limiters and trajectory execution, against a scripted fake robot (no
// MuJoCo): limits, safe stop, reflex, missed cycles, dropouts, torque checks, measurements.
#include <doctest/doctest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <set>
#include <stdexcept>
#include <vector>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/impedance.hpp"
#include "tbe/engine/robot/robot_interface.hpp"

#include "support/panda_paths.hpp"

namespace {

using tbe::test::quintic;

using tbe::JointImpedanceCommand;
using tbe::JointVector;
using tbe::MotionEnd;
using tbe::RobotState;

constexpr double kDt = 0.001;
const JointVector kHome{0, -0.785, 0, -2.356, 0, 1.571, 0.785};

// A robot that tracks its set-point perfectly (q = q_d after the cycle) and reports a scripted
// external force, scripted faults, and the torque of a TorqueLimiter fed with K (q_d - q).
class FakeRobot final : public tbe::RobotBackend {
 public:
  FakeRobot() : limiter_(limits_, kDt) { state_.q = kHome; }

  tbe::RobotState read_state() override {
    ++reads;
    RobotState s = state_;
    const double f = force ? force(state_.cycle) : 0.0;
    s.wrench_ext = {f, 0, 0, 0, 0, 0};
    s.tau_ext_estimated = {contact_torque, 0, 0, 0, 0, 0, 0};
    if (tau_override) s.tau_commanded = tau_override(state_.cycle);
    if (nan_cycles.count(state_.cycle)) s.q[2] = std::numeric_limits<double>::quiet_NaN();
    if (dropout_cycles.count(state_.cycle)) {
      RobotState stale = last_fresh_;
      stale.fresh = false;
      return stale;
    }
    last_fresh_ = s;
    return s;
  }
  void write_command(const JointImpedanceCommand& c) override {
    pending_ = c;
    have_pending_ = true;
    writes.push_back(c);
  }
  tbe::CycleReport advance() override {
    tbe::CycleReport r;
    if (missed_cycles.count(state_.cycle)) {
      r.command_missed = true;
    } else if (have_pending_) {
      applied_ = pending_;
      sent.push_back(pending_);
    }
    have_pending_ = false;
    JointVector tau{};
    for (int j = 0; j < 7; ++j) tau[j] = 600.0 * (applied_.q_d[j] - state_.q[j]);
    state_.tau_commanded = limiter_.limit(tau);
    state_.q_d = applied_.q_d;
    state_.dq_d = applied_.dq_d;
    state_.q = applied_.q_d;
    state_.dq = applied_.dq_d;
    state_.finger_width = applied_.finger_width;
    ++state_.cycle;
    state_.time = kDt * static_cast<double>(state_.cycle);
    return r;
  }
  double cycle_period() const override { return kDt; }
  const tbe::PandaLimits& limits() const override { return limits_; }

  std::function<double(std::uint64_t)> force;              // N on x, by cycle
  std::function<JointVector(std::uint64_t)> tau_override;  // reported torque, by cycle
  double contact_torque = 0.0;                             // tau_ext[0], Nm
  std::set<std::uint64_t> missed_cycles, dropout_cycles, nan_cycles;
  std::vector<JointImpedanceCommand> writes;  // every write_command
  std::vector<JointImpedanceCommand> sent;    // commands that reached the robot
  int reads = 0;
  JointImpedanceCommand applied_{};
  RobotState state_{};

 private:
  tbe::PandaLimits limits_{};
  tbe::TorqueLimiter limiter_;
  RobotState last_fresh_{};
  JointImpedanceCommand pending_{};
  bool have_pending_ = false;
};

// A callback that holds `q` for `n` cycles, then finishes.
tbe::ControlLoop::Callback hold_for(JointVector q, std::uint64_t n) {
  return [q, n](const RobotState&, std::uint64_t c) {
    JointImpedanceCommand cmd;
    cmd.q_d = q;
    cmd.motion_finished = c + 1 >= n;
    return cmd;
  };
}

}  // namespace

TEST_CASE("PandaLimits default to the datasheet and are validated") {
  const tbe::PandaLimits l;
  CHECK(l.dq_max[0] == 2.175);
  CHECK(l.dq_max[3] == 2.175);
  CHECK(l.dq_max[4] == 2.61);
  CHECK(l.dq_max[6] == 2.61);
  const JointVector acc{15, 7.5, 10, 12.5, 15, 20, 20};
  CHECK(l.ddq_max == acc);
  CHECK(l.tau_max[3] == 87);
  CHECK(l.tau_max[4] == 12);
  CHECK(l.dtau_max[0] == 1000);
  CHECK_NOTHROW(tbe::validate_limits(l));
  tbe::PandaLimits bad = l;
  bad.dq_max[2] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(tbe::validate_limits(bad), tbe::InputError);
  bad = l;
  bad.q_min[1] = bad.q_max[1];
  CHECK_THROWS_AS(tbe::validate_limits(bad), tbe::InputError);
}

TEST_CASE("TorqueLimiter bounds the magnitude and the rate of the applied torque") {
  const tbe::PandaLimits lim;
  tbe::TorqueLimiter tl(lim, kDt);
  tl.reset({0, 0, 0, 0, 0, 0, 0});
  JointVector prev = tl.last();
  double max_step = 0;
  for (int k = 0; k < 3000; ++k) {
    JointVector want{};
    for (int j = 0; j < 7; ++j) want[j] = 500.0 * std::sin(0.01 * k + j) * (k % 7 == 0 ? -1 : 1);
    if (k == 100) want[0] = std::numeric_limits<double>::quiet_NaN();
    const JointVector got = tl.limit(want);
    for (int j = 0; j < 7; ++j) {
      REQUIRE(std::isfinite(got[j]));
      CHECK(std::abs(got[j]) <= lim.tau_max[j]);
      max_step = std::max(max_step, std::abs(got[j] - prev[j]));
    }
    prev = got;
  }
  CHECK(max_step <= 1000.0 * kDt + 1e-12);
  // A feasible request passes unchanged.
  tl.reset({1, 2, 3, 4, 5, 6, 7});
  const JointVector ok{1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5};
  CHECK(tl.limit(ok) == ok);
  CHECK_FALSE(tl.last_limited());
}

TEST_CASE("SetpointLimiter passes a feasible stream bit-exactly") {
  const tbe::PandaLimits lim;
  tbe::SetpointLimiter sl(lim, kDt);
  JointVector b = kHome;
  b[0] += 0.5;
  b[3] += 0.4;
  b[6] -= 0.6;
  const tbe::JointTrajectory t = quintic(kHome, b, 1.0);
  sl.reset(kHome);
  int changed = 0;
  for (std::size_t k = 0; k < t.steps(); ++k) {
    JointVector q{}, dq{}, qo{}, dqo{};
    for (int j = 0; j < 7; ++j) {
      q[j] = t.q_at(k)[j];
      dq[j] = t.dq_at(k)[j];
    }
    changed += sl.limit(q, dq, qo, dqo) ? 1 : 0;
    CHECK(qo == q);
  }
  CHECK(changed == 0);
}

TEST_CASE("SetpointLimiter rate-limits a step to the velocity and acceleration limits") {
  const tbe::PandaLimits lim;
  tbe::SetpointLimiter sl(lim, kDt);
  sl.reset(kHome);
  JointVector target = kHome;
  for (int j = 0; j < 7; ++j) target[j] += (j % 2 ? -1.0 : 1.0);  // 1 rad on every joint
  target[3] = -0.5;                                               // joint 4: 1.856 rad
  target[5] = std::min(target[5], lim.q_max[5]);
  // Joint 2's request (-1.785 rad) lies beyond q_min (-1.7628): it is clamped there.
  JointVector reach = target;
  for (int j = 0; j < 7; ++j) reach[j] = std::clamp(target[j], lim.q_min[j], lim.q_max[j]);
  CHECK(reach[1] == lim.q_min[1]);
  JointVector prev_q = kHome, prev_v{}, qo{}, dqo{};
  double max_over = 0;
  bool vel_ok = true, acc_ok = true;
  for (int k = 0; k < 4000; ++k) {
    sl.limit(target, JointVector{}, qo, dqo);
    for (int j = 0; j < 7; ++j) {
      const double v = (qo[j] - prev_q[j]) / kDt;
      vel_ok = vel_ok && std::abs(v) <= lim.dq_max[j] * (1 + 1e-9);
      vel_ok = vel_ok && std::abs(dqo[j]) <= lim.dq_max[j] * (1 + 1e-9);
      acc_ok = acc_ok && std::abs(v - prev_v[j]) <= lim.ddq_max[j] * kDt * (1 + 1e-6);
      const double dir = target[j] >= kHome[j] ? 1.0 : -1.0;
      max_over = std::max(max_over, dir * (qo[j] - reach[j]));
      prev_v[j] = v;
    }
    prev_q = qo;
  }
  CHECK(vel_ok);
  CHECK(acc_ok);
  MESSAGE("step of 1 rad: largest overshoot " << max_over << " rad");
  CHECK(max_over < 1e-9);
  for (int j = 0; j < 7; ++j) CHECK(qo[j] == doctest::Approx(reach[j]).epsilon(1e-12));
  // Position limits: a request beyond q_max is clamped.
  sl.reset(kHome);
  JointVector beyond = kHome;
  beyond[0] = 10.0;
  for (int k = 0; k < 5000; ++k) sl.limit(beyond, JointVector{}, qo, dqo);
  CHECK(qo[0] == doctest::Approx(lim.q_max[0]));
  CHECK(qo[0] <= lim.q_max[0]);
}

TEST_CASE("ControlLoop rate-limits a command beyond the velocity limit") {
  FakeRobot robot;
  tbe::ControlLoop loop(robot);
  JointVector far = kHome;
  far[0] += 0.3;  // a 0.3 rad jump in one cycle = 300 rad/s requested
  const tbe::MotionOutcome out = loop.run(hold_for(far, 1000));
  CHECK(out.reason == MotionEnd::finished);
  CHECK(out.cycles == 1000);
  CHECK(out.limited_cycles > 0);
  double max_v = 0, max_a = 0, prev_v = 0;
  double prev_q = kHome[0];
  for (const auto& c : robot.sent) {
    const double v = (c.q_d[0] - prev_q) / kDt;
    max_v = std::max(max_v, std::abs(v));
    max_a = std::max(max_a, std::abs(v - prev_v) / kDt);
    CHECK(std::abs(c.dq_d[0]) <= 2.175 * (1 + 1e-9));
    prev_v = v;
    prev_q = c.q_d[0];
  }
  MESSAGE("sent stream: max velocity " << max_v << " rad/s, max acceleration " << max_a
                                       << " rad/s^2");
  CHECK(max_v <= 2.175 * (1 + 1e-9));
  CHECK(max_a <= 15 * (1 + 1e-6));
  CHECK(robot.sent.back().q_d[0] == doctest::Approx(far[0]));
  // Torque reported by the fake (its own TorqueLimiter) stayed within the limits.
  CHECK(loop.mode() == tbe::LoopMode::ready);
}

TEST_CASE("ControlLoop: a non-finite command makes a safe stop at the last valid set-point") {
  FakeRobot robot;
  tbe::ControlLoop loop(robot);
  JointVector last_valid{};
  auto cb = [&](const RobotState&, std::uint64_t c) {
    JointImpedanceCommand cmd;
    cmd.q_d = kHome;
    // 1 rad/s^2 from rest: within the limits, so the set-points pass unchanged.
    const double t = 0.001 * static_cast<double>(c);
    cmd.q_d[1] += 0.5 * t * t;
    cmd.dq_d[1] = t;
    if (c == 50) cmd.q_d[4] = std::numeric_limits<double>::infinity();
    if (c < 50) last_valid = cmd.q_d;
    return cmd;
  };
  const tbe::MotionOutcome out = loop.run(cb);
  CHECK(out.reason == MotionEnd::non_finite_command);
  CHECK_FALSE(out.ok());
  CHECK(out.cycles == 50);
  CHECK(out.message.find("q_d[4]") != std::string::npos);
  // The robot was told to hold the last valid set-point with zero velocity.
  const JointImpedanceCommand& h = robot.writes.back();
  CHECK(h.q_d == last_valid);
  CHECK(h.dq_d == JointVector{});
  CHECK(loop.hold_command().q_d == last_valid);
  // Nothing non-finite reached the robot, and the loop accepts the next motion.
  for (const auto& c : robot.writes) CHECK(tbe::command_is_finite(c));
  CHECK(loop.mode() == tbe::LoopMode::ready);
  CHECK(loop.run(hold_for(kHome, 10)).reason == MotionEnd::finished);

  // Invalid (finite) commands are rejected the same way.
  auto neg = [](const RobotState& s, std::uint64_t) {
    JointImpedanceCommand cmd;
    cmd.q_d = s.q;
    cmd.gains = tbe::JointGains{};
    cmd.gains->stiffness[3] = -1;
    return cmd;
  };
  const tbe::MotionOutcome o2 = loop.run(neg);
  CHECK(o2.reason == MotionEnd::invalid_command);
  CHECK(o2.cycles == 0);
}

TEST_CASE("ControlLoop: a throwing callback leaves the robot holding and rethrows") {
  FakeRobot robot;
  tbe::ControlLoop loop(robot);
  auto cb = [](const RobotState&, std::uint64_t c) -> JointImpedanceCommand {
    if (c == 5) throw std::runtime_error("planner bug");
    JointImpedanceCommand cmd;
    cmd.q_d = kHome;
    return cmd;
  };
  CHECK_THROWS_AS(loop.run(cb), std::runtime_error);
  CHECK(robot.writes.back().q_d == kHome);
  CHECK(robot.writes.back().dq_d == JointVector{});
}

TEST_CASE("ControlLoop: the reflex holds the robot until recover()") {
  FakeRobot robot;
  tbe::ControlLoopConfig cfg;
  tbe::ControlLoop loop(robot, cfg);
  loop.set_early_stop_force(std::numeric_limits<double>::infinity());
  robot.force = [](std::uint64_t c) { return c >= 30 && c < 60 ? 45.0 : 0.0; };
  auto moving = [](const RobotState&, std::uint64_t c) {
    JointImpedanceCommand cmd;
    cmd.q_d = kHome;
    cmd.q_d[0] += 0.00005 * static_cast<double>(c * c) * 0.01;
    cmd.motion_finished = c >= 999;
    return cmd;
  };
  const tbe::MotionOutcome out = loop.run(moving);
  CHECK(out.reason == MotionEnd::reflex);
  CHECK(out.cycles == 30);
  CHECK(out.max_force == doctest::Approx(45.0));
  CHECK(loop.mode() == tbe::LoopMode::reflex);
  const JointVector held = robot.state_.q;
  CHECK(loop.hold_command().q_d == held);
  // Motions are refused while the reflex is active: no cycle runs, the robot stays held.
  const std::size_t sent_before = robot.sent.size();
  const tbe::MotionOutcome refused = loop.run(moving);
  CHECK(refused.reason == MotionEnd::reflex);
  CHECK(refused.cycles == 0);
  CHECK(robot.sent.size() == sent_before);
  // Holding keeps the robot where the reflex stopped it, even after the force is gone.
  const tbe::MotionOutcome h = loop.hold(100);
  CHECK(h.reason == MotionEnd::reflex);
  CHECK(h.cycles == 100);
  CHECK(robot.state_.q == held);
  CHECK(loop.run(moving).cycles == 0);
  loop.recover();
  CHECK(loop.mode() == tbe::LoopMode::ready);
  const tbe::MotionOutcome after = loop.run(hold_for(held, 20));
  CHECK(after.reason == MotionEnd::finished);
  CHECK(after.cycles == 20);
}

TEST_CASE("ControlLoop: the early stop ends a motion at the measured pose and re-arms") {
  FakeRobot robot;
  tbe::ControlLoop loop(robot);  // early stop 10 N, reflex 30 N
  robot.force = [](std::uint64_t c) { return c >= 40 ? 12.0 : 0.0; };
  JointVector target = kHome;
  target[1] += 0.05;
  const tbe::MotionOutcome out = loop.run(hold_for(target, 500));
  CHECK(out.reason == MotionEnd::early_stop_contact_force);
  CHECK(out.ok());
  CHECK(out.cycles == 40);
  CHECK(loop.mode() == tbe::LoopMode::ready);
  CHECK(loop.hold_command().q_d == robot.state_.q);
  // The next motion starts in contact (12 N): it may move away; the early stop re-arms only once
  // the force has dropped below the threshold.
  robot.force = [](std::uint64_t c) { return c < 100 ? 12.0 : (c < 150 ? 0.0 : 12.0); };
  robot.state_.cycle = 0;
  const tbe::MotionOutcome again = loop.run(hold_for(kHome, 500));
  CHECK(again.reason == MotionEnd::early_stop_contact_force);
  CHECK(again.cycles == 150);
}

TEST_CASE("ControlLoop: 20 consecutive missed cycles stop the loop, 19 do not") {
  {
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    for (std::uint64_t c = 100; c < 119; ++c) robot.missed_cycles.insert(c);
    const tbe::MotionOutcome out = loop.run(hold_for(kHome, 300));
    CHECK(out.reason == MotionEnd::finished);
    CHECK(out.missed_cycles == 19);
    CHECK(loop.mode() == tbe::LoopMode::ready);
  }
  {
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    for (std::uint64_t c = 100; c < 120; ++c) robot.missed_cycles.insert(c);
    const tbe::MotionOutcome out = loop.run(hold_for(kHome, 300));
    CHECK(out.reason == MotionEnd::missed_cycles);
    CHECK(out.missed_cycles == 20);
    CHECK(out.cycles == 120);
    CHECK(loop.mode() == tbe::LoopMode::stopped);
    CHECK(loop.mode_reason() == MotionEnd::missed_cycles);
    // Terminal: recover() does not clear it, run() refuses.
    loop.recover();
    const tbe::MotionOutcome refused = loop.run(hold_for(kHome, 10));
    CHECK(refused.reason == MotionEnd::missed_cycles);
    CHECK(refused.cycles == 0);
    loop.reset();
    CHECK(loop.run(hold_for(kHome, 10)).reason == MotionEnd::finished);
  }
  {
    // Two runs of 19, separated by a good cycle, do not add up.
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    for (std::uint64_t c = 10; c < 29; ++c) robot.missed_cycles.insert(c);
    for (std::uint64_t c = 30; c < 49; ++c) robot.missed_cycles.insert(c);
    CHECK(loop.run(hold_for(kHome, 100)).reason == MotionEnd::finished);
  }
}

TEST_CASE("ControlLoop: sensor dropouts are reported and 20 in a row stop the loop") {
  {
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    for (std::uint64_t c = 50; c < 69; ++c) robot.dropout_cycles.insert(c);
    robot.nan_cycles.insert(200);  // a non-finite state counts as a dropout too
    int stale_seen = 0;
    auto cb = [&](const RobotState& s, std::uint64_t c) {
      if (!s.fresh) {
        ++stale_seen;
        CHECK(tbe::state_is_finite(s));
      }
      JointImpedanceCommand cmd;
      cmd.q_d = kHome;
      cmd.motion_finished = c >= 299;
      return cmd;
    };
    const tbe::MotionOutcome out = loop.run(cb);
    CHECK(out.reason == MotionEnd::finished);
    CHECK(out.sensor_dropouts == 20);
    CHECK(stale_seen == 20);
  }
  {
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    for (std::uint64_t c = 50; c < 70; ++c) robot.dropout_cycles.insert(c);
    const tbe::MotionOutcome out = loop.run(hold_for(kHome, 300));
    CHECK(out.reason == MotionEnd::sensor_dropout);
    CHECK(loop.mode() == tbe::LoopMode::stopped);
    CHECK(robot.writes.back().dq_d == JointVector{});
  }
  {
    // A reflex-level force during a dropout is not acted upon (the state is stale).
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    robot.force = [](std::uint64_t c) { return c == 60 ? 100.0 : 0.0; };
    robot.dropout_cycles.insert(60);
    CHECK(loop.run(hold_for(kHome, 100)).reason == MotionEnd::finished);
  }
}

TEST_CASE("ControlLoop stops when a backend reports a torque beyond the limits") {
  {
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    robot.tau_override = [](std::uint64_t c) {
      JointVector t{};
      t[5] = c >= 10 ? 12.5 : 0.0;  // joint 6 beyond 12 Nm
      return t;
    };
    const tbe::MotionOutcome out = loop.run(hold_for(kHome, 100));
    CHECK(out.reason == MotionEnd::torque_limit_violation);
    CHECK(loop.mode() == tbe::LoopMode::stopped);
  }
  {
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    robot.tau_override = [](std::uint64_t c) {
      JointVector t{};
      t[0] = 0.9 * static_cast<double>(c);                               // 900 Nm/s: fine
      if (c >= 20) t[0] = 0.9 * 20 + 1.5 * static_cast<double>(c - 20);  // 1500 Nm/s
      return t;
    };
    const tbe::MotionOutcome out = loop.run(hold_for(kHome, 100));
    CHECK(out.reason == MotionEnd::torque_limit_violation);
    CHECK(out.cycles == 21);
  }
}

TEST_CASE("ControlLoop rejects a bad config") {
  FakeRobot robot;
  tbe::ControlLoopConfig cfg;
  cfg.max_missed_cycles = 0;
  CHECK_THROWS_AS(tbe::ControlLoop(robot, cfg), tbe::InputError);
  cfg = {};
  cfg.reflex_force = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(tbe::ControlLoop(robot, cfg), tbe::InputError);
}

TEST_CASE("execute_trajectory: measurements, alignment and the executed prefix") {
  JointVector b = kHome;
  b[0] += 0.2;
  const tbe::JointTrajectory traj = quintic(kHome, b, 0.5);  // 501 samples
  REQUIRE(traj.steps() == 501);
  {
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    const tbe::ExecutionResult r = tbe::execute_trajectory(loop, traj);
    CHECK(r.outcome.reason == MotionEnd::finished);
    CHECK(r.outcome.cycles == 501);
    CHECK(r.executed_steps == 501);
    // 50 on the 10 ms grid (cycles 10 ... 500) and one at the end (cycle 501).
    REQUIRE(r.measurements() == 51);
    CHECK(r.q_meas.size() == 51 * 7);
    CHECK(r.t_meas[0] == doctest::Approx(0.010));
    CHECK(r.step_meas[0] == 9);
    CHECK(r.t_meas[49] == doctest::Approx(0.500));
    CHECK(r.step_meas[49] == 499);
    CHECK(r.t_meas[50] == doctest::Approx(0.501));
    CHECK(r.step_meas[50] == 500);
    // The perfect fake robot reaches sample k after cycle k: q_meas matches the trajectory.
    CHECK(r.q_meas[7 * 0 + 0] == doctest::Approx(traj.q_at(9)[0]));
    CHECK(r.final_state.q[0] == doctest::Approx(b[0]));
    CHECK_FALSE(r.any_contact());
    CHECK(r.start_state.q == kHome);
  }
  {
    // Contact torque above the threshold and a force that triggers the early stop at cycle 123.
    FakeRobot robot;
    robot.contact_torque = 2.5;
    robot.force = [](std::uint64_t c) { return c >= 123 ? 11.0 : 0.0; };
    tbe::ControlLoop loop(robot);
    const tbe::ExecutionResult r = tbe::execute_trajectory(loop, traj);
    CHECK(r.outcome.reason == MotionEnd::early_stop_contact_force);
    CHECK(r.executed_steps == 123);   // samples 0 ... 122 were commanded
    REQUIRE(r.measurements() == 13);  // 12 on the grid, one at the stop (cycle 123)
    CHECK(r.t_meas.back() == doctest::Approx(0.123));
    CHECK(r.step_meas.back() == 122);
    CHECK(r.any_contact());
    CHECK(r.contact_torque[0] == doctest::Approx(2.5));
    const tbe::JointTrajectory prefix = traj.prefix(r.executed_steps);
    CHECK(prefix.steps() == 123);
  }
  {
    // A NaN sample: safe stop; the prefix excludes it.
    tbe::JointTrajectory bad = traj;
    bad.q[7 * 200 + 3] = std::numeric_limits<double>::quiet_NaN();
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    const tbe::ExecutionResult r = tbe::execute_trajectory(loop, bad);
    CHECK(r.outcome.reason == MotionEnd::non_finite_command);
    CHECK(r.executed_steps == 200);
    CHECK(loop.hold_command().q_d[0] == doctest::Approx(traj.q_at(199)[0]));
  }
  {
    // dt = 5 cycles: linear interpolation, 'any' aggregation, settling.
    tbe::JointTrajectory coarse;
    coarse.dt = 0.005;
    for (int k = 0; k <= 20; ++k) {
      for (int j = 0; j < 7; ++j) {
        coarse.q.push_back(kHome[j] + (j == 0 ? 1e-6 * k : 0.0));
        coarse.dq.push_back(j == 0 ? 2e-4 : 0.0);
      }
    }
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    tbe::ExecutionConfig cfg;
    cfg.aggregation = tbe::ContactAggregation::any;
    cfg.settle_time = 0.02;
    robot.contact_torque = 0.0;
    const tbe::ExecutionResult r = tbe::execute_trajectory(loop, coarse, cfg);
    CHECK(r.outcome.reason == MotionEnd::finished);
    CHECK(r.outcome.cycles == 21 * 5 + 20);
    CHECK(r.executed_steps == 21);
    // Sample k is the set-point for time (k + 1) 5 ms: cycle 7 (time 8 ms) lies 3/5 of the way
    // from sample 0 (5 ms) to sample 1 (10 ms); cycles 0-3 lie between the start and sample 0.
    CHECK(robot.sent[7].q_d[0] == doctest::Approx(kHome[0] + 0.6e-6));
    CHECK(robot.sent[4].q_d[0] == kHome[0]);
    CHECK(robot.sent[1].dq_d[0] == doctest::Approx(0.4 * 2e-4));
    CHECK(robot.sent[9].q_d[0] == doctest::Approx(kHome[0] + 1e-6));
    CHECK(r.outcome.limited_cycles == 0);
    CHECK(robot.sent.back().dq_d[0] == 0.0);
  }
  {
    FakeRobot robot;
    tbe::ControlLoop loop(robot);
    tbe::JointTrajectory empty;
    CHECK_THROWS_AS(tbe::execute_trajectory(loop, empty), tbe::InputError);
    tbe::JointTrajectory odd = traj;
    odd.dt = 0.0015;
    CHECK_THROWS_AS(tbe::execute_trajectory(loop, odd), tbe::InputError);
  }
}
