// The hardware shim: a robot interface shaped like a real Franka Panda controller.
//
// A `RobotBackend` is one robot (simulated or real) in joint impedance mode: every 1 ms cycle it
// delivers a `RobotState` and takes a `JointImpedanceCommand` (set-points, optional gains, a
// gripper command); the impedance law and gravity compensation run inside the backend, as they
// do inside a real Panda. A `ControlLoop` drives any backend at its cycle rate: each cycle it reads
// the state, asks the caller for a command, makes the command safe, sends it and advances.
// Nothing here depends on MuJoCo, so a libfranka backend plugs in without touching the loop.
//
// Safety, what is enforced where:
//   - set-point stream (ControlLoop, every cycle): positions clamped to [q_min, q_max]; the
//     commanded position's per-cycle change and the commanded velocity RATE-LIMITED (never
//     rejected) to the velocity limits dq_max and to the acceleration limits ddq_max, see
//     `SetpointLimiter`. A stream that already respects the limits passes bit-exactly.
//   - torque (the backend, where the impedance torque is computed): every backend clamps the
//     torque it applies to +-tau_max and its change to dtau_max per second with a
//     `TorqueLimiter`, and reports the applied torque as RobotState::tau_commanded; the loop checks
//     that report every cycle and stops the robot (torque_limit_violation) if a backend breaks it.
//   - non-finite or invalid commands: rejected; safe stop (hold the last valid set-point with zero
//     velocity); the motion ends with non_finite_command / invalid_command; the loop stays usable.
//   - reflex: ||F_ext|| (force part of RobotState::wrench_ext) above reflex_force: the robot is
//     held at its measured pose and the loop ignores motions until `recover()`.
//   - early stop: ||F_ext|| above early_stop_force ends the motion (held at the measured pose);
//     an ordinary outcome, not latched. It arms once the force has been at or below the threshold
//     on a usable state of the motion, so that a motion starting in contact (right after an early
//     stop) can move away; the reflex guards such a motion.
//   - missed cycles: max_missed_cycles (20) consecutive missed cycles stop the loop for good
//     (terminal `stopped`, reason missed_cycles) until `reset()`.
//   - sensor dropouts: a state that is stale (fresh == false) or holds a non-finite number is a
//     dropout; the callback gets the last usable state (fresh == false) and no stop decision is
//     taken on it; max_sensor_dropouts consecutive dropouts stop the loop (sensor_dropout),
//     holding the last set-point sent (the robot's measured pose is unknown by then).
//   - every hold is a set-point with zero velocity, the gains and gripper command of the last
//     command sent (a grasped object stays grasped); it bypasses the set-point limiter, the
//     backend's torque limits bound the braking. Held poses: finished -> the last set-point;
//     early stop, reflex, missed cycles, torque violation -> the measured pose; non-finite or
//     invalid command, cycle limit -> the last valid set-point.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "tbe/engine/core/joint_trajectory.hpp"
#include "tbe/engine/core/world_model.hpp"

namespace tbe {

inline constexpr int kPandaJoints = 7;
using JointVector = std::array<double, kPandaJoints>;

// The Panda's published limits (Franka datasheet); every member defaults to the datasheet value.
struct PandaLimits {
  JointVector q_min{-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};  // rad
  JointVector q_max{2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};        // rad
  JointVector dq_max{2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61};                  // rad/s
  JointVector ddq_max{15, 7.5, 10, 12.5, 15, 20, 20};                                // rad/s^2
  JointVector tau_max{87, 87, 87, 87, 12, 12, 12};                                   // Nm
  JointVector dtau_max{1000, 1000, 1000, 1000, 1000, 1000, 1000};                    // Nm/s
};

// Throws tbe::InputError unless every limit is finite, q_min < q_max and the rest positive.
void validate_limits(const PandaLimits& limits);

// Joint impedance gains (Panda joint impedance mode).
struct JointGains {
  JointVector stiffness{};  // Nm/rad, >= 0
  JointVector damping{};    // Nm s/rad, >= 0
};

// One cycle's command.
struct JointImpedanceCommand {
  JointVector q_d{};                // rad, desired joint positions
  JointVector dq_d{};               // rad/s, desired joint velocities
  std::optional<JointGains> gains;  // overrides the backend's default gains when set
  double finger_width = 0.08;       // m, commanded opening of the hand (both fingers), [0, 0.08]
  double grasp_force = 0.0;         // N, total squeeze force cap; 0 = the gripper's default
  bool motion_finished = false;     // this is the motion's last command (libfranka's
                                    // MotionFinished): it is sent, the cycle runs, run() returns
};

// One cycle's robot state, as a real Panda reports it (libfranka's RobotState, trimmed).
struct RobotState {
  JointVector q{};                     // rad, measured joint positions
  JointVector dq{};                    // rad/s, measured joint velocities
  JointVector q_d{};                   // rad, set-point the robot used in the last cycle
  JointVector dq_d{};                  // rad/s, set-point velocity used in the last cycle
  JointVector tau_measured{};          // Nm, joint torque sensors (noise and bias included)
  JointVector tau_commanded{};         // Nm, torque the robot applied in the last cycle, after the
                                       // torque limits (libfranka's tau_J_d, gravity included)
  JointVector tau_ext_estimated{};     // Nm, estimated external torque: the torque the environment
                                       // exerts on each joint (positive along the joint axis)
  std::array<double, 6> wrench_ext{};  // estimated external wrench the environment exerts on the
                                       // hand, at the tcp, base frame: fx fy fz (N) mx my mz (Nm)
                                       // (libfranka's O_F_ext_hat_K)
  double finger_width = 0.0;           // m, measured opening of the hand
  double time = 0.0;                   // s since the backend's last reset
  std::uint64_t cycle = 0;             // cycles since the backend's last reset
  bool fresh = true;                   // false: a sensor dropout; the other fields are stale copies
};

// ||F_ext||: norm of the force part of the wrench estimate (N).
double external_force_norm(const RobotState& s);
// ||tau_ext[joints 1-K]|| (Nm), the paper's contact statistic (Appendix E): K = sensing_joints,
// in [1, 7] (RobotDescription::sensing_joints; the Panda's 5).
inline constexpr std::size_t kDefaultSensingJoints = 5;
double contact_torque_norm(const RobotState& s, std::size_t sensing_joints = kDefaultSensingJoints);
// Default contact threshold on contact_torque_norm (Nm). Chosen well above the simulated noise
// floor (default sensor model: largest value in fast free motion about 0.17 Nm, mostly the
// sensor bias; no false positive in 2700 cycles, see test_simulated_panda.cpp) and low enough
// that a push of a few newtons on the hand is seen (with a lever of about 0.5 m).
inline constexpr double kDefaultContactThreshold = 2.0;
// The contact signal z = [contact_torque_norm(s, sensing_joints) > threshold].
bool contact_signal(const RobotState& s, double threshold = kDefaultContactThreshold,
                    std::size_t sensing_joints = kDefaultSensingJoints);
// Whether every entry of v is finite.
bool all_finite(const JointVector& v);
// True if every field of the state is finite.
bool state_is_finite(const RobotState& s);
// True if every number of the command is finite (gains included).
bool command_is_finite(const JointImpedanceCommand& c);

// What a backend reports about one cycle.
struct CycleReport {
  bool command_missed = false;  // the cycle's command did not reach the robot; it reused the
                                // previous one
};

// One robot in joint impedance mode. A cycle is: read_state() (the state at the start of the
// cycle), write_command() (the command for this cycle), advance() (the cycle runs; the next
// read_state() gives the state at the start of the next cycle). Between motions the backend keeps
// applying the last command it received (the robot holds). Implementations must apply
// TorqueLimiter (or an equivalent) to the torque they compute and report it in tau_commanded.
class RobotBackend {
 public:
  RobotBackend() = default;
  RobotBackend(const RobotBackend&) = delete;
  RobotBackend& operator=(const RobotBackend&) = delete;
  virtual ~RobotBackend();

  [[nodiscard]] virtual RobotState read_state() = 0;
  virtual void write_command(const JointImpedanceCommand& command) = 0;
  virtual CycleReport advance() = 0;
  // s per cycle (0.001 for a Panda).
  [[nodiscard]] virtual double cycle_period() const = 0;
  // The limits the backend enforces on torque and the loop enforces on set-points.
  [[nodiscard]] virtual const PandaLimits& limits() const = 0;
};

// Clamps a backend's applied torque per joint to [-tau_max, tau_max] and its change per cycle to
// dtau_max * dt (rate limit first, then the magnitude clamp, so both hold at once whenever the
// previous output was within the magnitude limits).
class TorqueLimiter {
 public:
  TorqueLimiter(const PandaLimits& limits, double dt);
  // The torque being applied now (e.g. gravity compensation at a reset); clamped to +-tau_max.
  void reset(const JointVector& tau_now);
  // The limited torque for this cycle; it becomes the previous output.
  JointVector limit(const JointVector& tau);
  [[nodiscard]] const JointVector& last() const { return last_; }
  // Whether the last call changed any joint's torque.
  [[nodiscard]] bool last_limited() const { return limited_; }

 private:
  JointVector tau_max_{};
  JointVector step_max_{};  // Nm per cycle
  JointVector last_{};
  bool limited_ = false;
};

// Second-order rate limiter on the set-point stream, per joint j with dt the cycle period, x and v
// the last sent position and its step velocity, r_prev the previous (clamped) request:
//   1. r = clamp(q_req, q_min, q_max); v_ref = clamp((r - r_prev) / dt, +-dq_max), the request's
//      own velocity; v_ff = clamp(dq_req, +-dq_max).
//   2. Pass: if the step v_s = (r - x) / dt is within +-dq_max, within v +- ddq_max dt and within
//      v_ref +- ddq_max dt, the request passes unchanged: x' = r (bit-exact), and the velocity
//      set-point is dq_sent = clamp(v_ff, dq_prev_sent +- ddq_max dt).
//   3. Limit: otherwise the set-point moves towards r at most as fast as it can still brake to it:
//      v_des = v_ref + sign(e) min(|e| / dt, v_brake(|e|)), e = r - x, v_brake the largest speed
//      from which discrete steps decelerating by ddq_max dt each stop within |e| (exact for the
//      discrete stream, so a step request lands on r without overshoot);
//      v' = clamp(clamp(v_des, +-dq_max), v +- ddq_max dt); x' = clamp(x + v' dt, q_min, q_max);
//      dq_sent = v'.
// So the sent stream never steps faster than dq_max or accelerates faster than ddq_max, except
// where the position clamp itself halts a request that runs into a joint limit at speed. A stream
// that respects the limits (positions and their differences) passes bit-exactly.
class SetpointLimiter {
 public:
  SetpointLimiter(const PandaLimits& limits, double dt);
  // Starts a stream at position q (rad) with zero velocity.
  void reset(const JointVector& q);
  // Limits one request; returns whether any joint was changed.
  bool limit(const JointVector& q_req, const JointVector& dq_req, JointVector& q_out,
             JointVector& dq_out);
  [[nodiscard]] const JointVector& position() const { return x_; }
  [[nodiscard]] const JointVector& velocity() const { return v_; }

 private:
  PandaLimits lim_;
  double dt_;
  JointVector x_{};   // last sent position
  JointVector r_{};   // last clamped request
  JointVector v_{};   // (x_ - previous x_) / dt
  JointVector dq_{};  // last sent velocity set-point
};

// Why a motion ended.
enum class MotionEnd : std::uint8_t {
  finished,                  // the callback's motion_finished command was executed
  early_stop_contact_force,  // ||F_ext|| > early_stop_force; held at the measured pose
  reflex,                    // ||F_ext|| > reflex_force; held, latched until recover()
  non_finite_command,        // NaN/inf in the command; safe stop at the last valid set-point
  invalid_command,           // negative gains, width or grasp force; same safe stop
  missed_cycles,             // max_missed_cycles consecutive missed cycles; loop stopped
  sensor_dropout,            // max_sensor_dropouts consecutive stale states; loop stopped
  torque_limit_violation,    // the backend reported an applied torque beyond the limits; stopped
  cycle_limit,               // run() reached its cycle budget; held at the last set-point
};

// "finished", "early_stop_contact_force", ... (the enumerator's name).
std::string_view to_string(MotionEnd e) noexcept;

// A motion's outcome, as data.
struct MotionOutcome {
  MotionEnd reason = MotionEnd::finished;
  std::uint64_t cycles = 0;           // cycles advanced in this call
  std::uint64_t limited_cycles = 0;   // cycles in which the set-point limiter changed the request
  std::uint64_t missed_cycles = 0;    // cycles whose command the backend missed
  std::uint64_t sensor_dropouts = 0;  // cycles whose state was stale or non-finite
  double max_force = 0.0;             // N, largest ||F_ext|| seen on a usable state
  std::string message;                // one line for every reason but finished

  // finished or early_stop_contact_force: the motion ended as the caller can expect.
  [[nodiscard]] bool ok() const {
    return reason == MotionEnd::finished || reason == MotionEnd::early_stop_contact_force;
  }
};

struct ControlLoopConfig {
  double reflex_force = 30.0;    // N; > the early stop (WorldModel::stop_force)
  int max_missed_cycles = 20;    // consecutive missed cycles that stop the loop (>= 1)
  int max_sensor_dropouts = 20;  // consecutive stale/non-finite states that stop the loop (>= 1)
};

enum class LoopMode : std::uint8_t {
  ready,    // accepts motions
  reflex,   // reflex stop active: motions are refused until recover()
  stopped,  // terminal: missed cycles, dropouts or a torque violation; reset() to start over
};

// The 1 kHz loop. Not thread-safe; the backend must outlive the loop.
class ControlLoop {
 public:
  // Called once per cycle with the state at the start of the cycle (the last usable one, with
  // fresh == false, after a dropout) and the cycle index within the motion (0, 1, ...). May throw:
  // the loop then leaves the robot holding its last set-point and rethrows.
  using Callback = std::function<JointImpedanceCommand(const RobotState&, std::uint64_t)>;

  // The early stop is world.stop_force; the backend's cycle must be world.time.control_period.
  // Throws tbe::InputError for a bad config or bad backend limits.
  explicit ControlLoop(RobotBackend& backend, const ControlLoopConfig& config = {},
                       const WorldModel& world = {});

  // Runs one motion: cycles until a command with motion_finished has run, a stop, or max_cycles
  // cycles. The set-point stream starts at the measured position with zero velocity. In reflex
  // or stopped mode it runs no cycle and returns that reason with a message.
  MotionOutcome run(const Callback& callback, std::uint64_t max_cycles = UINT64_MAX);
  // Advances `cycles` cycles holding the current hold set-point (the robot standing still),
  // watching missed cycles, dropouts, torque and the reflex (but no early stop). Runs in every
  // mode; returns finished, or the reason the loop is in reflex/stopped.
  MotionOutcome hold(std::uint64_t cycles);
  // Clears a reflex stop (robot stays held where the reflex left it). No effect in other modes;
  // a stopped loop stays stopped.
  void recover();
  // Clears every latched state and counter (after the backend was reset for a new session).
  // Without it, a backend reset is still recognised by a fresh state's cycle counter going back:
  // the loop then forgets its hold set-point and missed-cycle count, but a reflex or stop stays.
  void reset();

  [[nodiscard]] LoopMode mode() const { return mode_; }
  // Why the loop is in reflex/stopped mode (finished when ready).
  [[nodiscard]] MotionEnd mode_reason() const { return mode_reason_; }
  // The command the robot is holding between motions.
  [[nodiscard]] const JointImpedanceCommand& hold_command() const { return hold_; }
  // The state at the start of the next cycle (raw, as the backend delivers it).
  [[nodiscard]] RobotState read_state() { return backend_.read_state(); }
  // The last usable (fresh, finite) state the loop saw; default-constructed before the first.
  [[nodiscard]] const RobotState& last_usable_state() const { return last_usable_; }
  // One line on why the loop is in reflex/stopped mode ("" when ready).
  [[nodiscard]] const std::string& mode_message() const { return mode_message_; }
  [[nodiscard]] RobotBackend& backend() { return backend_; }
  [[nodiscard]] const ControlLoopConfig& config() const { return cfg_; }
  // Sets the early stop's threshold for the motions that follow (a real Panda's contact
  // thresholds are set per phase: the grasp's lift carries the object's weight). Throws
  // InputError unless positive (+inf disables the early stop).
  void set_early_stop_force(double force);
  [[nodiscard]] double early_stop_force() const { return early_stop_force_; }

 private:
  // Takes a raw state: counts dropouts, checks the reported torque and the reflex threshold, and
  // puts the state the callback gets into `usable`. Returns false if it latched a reflex or a
  // stop (mode_, hold_ updated and written to the backend).
  bool observe(const RobotState& raw, RobotState& usable, MotionOutcome& out);
  // Counts a missed cycle; returns false if that stopped the loop.
  bool count_cycle(const CycleReport& report, MotionOutcome& out);
  // Makes hold_ hold q with zero velocity (gains and gripper from `like`) and sends it.
  void hold_at(const JointVector& q, const JointImpedanceCommand& like);
  void latch(LoopMode mode, MotionEnd reason, std::string message);
  // write_command, remembering the set-point.
  void send(const JointImpedanceCommand& c);

  RobotBackend& backend_;
  ControlLoopConfig cfg_;
  double early_stop_force_ = 0;  // N
  PandaLimits lim_;
  double dt_;
  SetpointLimiter limiter_;
  LoopMode mode_ = LoopMode::ready;
  MotionEnd mode_reason_ = MotionEnd::finished;
  std::string mode_message_;
  JointImpedanceCommand hold_{};
  bool have_hold_ = false;
  JointVector last_sent_q_{};  // q_d of the last command written to the backend
  bool have_sent_ = false;
  RobotState last_usable_{};
  bool have_usable_ = false;
  int consecutive_missed_ = 0;
  int consecutive_dropouts_ = 0;
};

// Executing a whole joint trajectory through a loop, with the paper's contact measurements.
enum class ContactAggregation : std::uint8_t {
  sample,  // z_i is the signal on the state at the end of period i
  any,     // z_i is 1 if the signal was 1 on any usable state within period i
};

struct ExecutionConfig {
  double measurement_period = 0.01;  // s; rounded to a whole number P >= 1 of cycles
  double contact_threshold = kDefaultContactThreshold;  // Nm, on ||tau_ext[joints 1-K]||
  std::size_t sensing_joints = kDefaultSensingJoints;   // K, in [1, 7]
  ContactAggregation aggregation = ContactAggregation::sample;
  double settle_time = 0.0;         // s, the last sample is held this long after the trajectory
  std::optional<JointGains> gains;  // sent with every set-point; unset: the backend's default
  double grasp_force = 0.0;         // N, sent with the trajectory's finger_width
};

struct ExecutionResult {
  MotionOutcome outcome;
  std::size_t executed_steps = 0;      // trajectory samples reached (the executed prefix)
  std::vector<std::uint8_t> z;         // (n_meas) contact signal, 0/1
  std::vector<double> t_meas;          // (n_meas) s since the motion start
  std::vector<std::size_t> step_meas;  // (n_meas) last trajectory sample reached
  std::vector<double> q_meas;          // (n_meas x 7) measured joint positions, rad
  std::vector<double> contact_torque;  // (n_meas) ||tau_ext[joints 1-K]|| at the measurement, Nm
  std::vector<std::uint8_t> stale;     // (n_meas) 1 if the measurement state was a dropout
  RobotState start_state;              // state at the first cycle
  RobotState final_state;              // state after the last cycle

  [[nodiscard]] std::size_t measurements() const { return z.size(); }
  [[nodiscard]] bool any_contact() const;
};

// Executes `traj` through `loop`. The trajectory's dt must be a whole multiple m >= 1 of the
// backend's cycle period, and it must have at least one sample; otherwise tbe::InputError.
// Timing as in tbe::resample: sample k is the set-point for time (k + 1) dt after the motion
// start (the start pose, at rest, is time 0). The command of motion cycle c is the set-point for
// time (c + 1) cycle, linearly interpolated between samples for m > 1 (for m = 1: sample c), so
// sample k is reached by cycle (k + 1) m - 1; after the last sample (plus settle_time, zero
// velocity) the motion finishes. executed_steps counts the samples reached by the commands sent
// (the prefix to filter with after an early stop).
// Measurement i is taken on the state at motion cycle (i + 1) P, i.e. after (i + 1) P cycles of
// motion, at t = (i + 1) P cycle; step_meas is the last sample reached by then (0 before the first
// one). When the motion ends off the grid (early stop, a fault) a last measurement is taken on the
// final state. A measurement that falls on a sensor dropout uses the last usable state and is
// marked stale.
// The trajectory's finger_width is commanded throughout, with cfg.grasp_force and cfg.gains.
// Non-finite samples are not checked here: the loop's safe stop handles them (outcome
// non_finite_command, the rejected sample not counted).
ExecutionResult execute_trajectory(ControlLoop& loop, const JointTrajectory& traj,
                                   const ExecutionConfig& config = {});

}  // namespace tbe
