// The simulated Panda: a RobotBackend over a separate ground-truth MuJoCo world.
//
// The truth world is its own copy of a Panda-and-box scene (names per docs/design.md, "Scene
// conventions"), optionally with different physics from the planner's model (`TruthWorldConfig`),
// holding the true box pose. Every 1 ms cycle (the scene's timestep must be 1 ms):
//
//   1. Joint impedance with gravity compensation (tbe::apply_joint_impedance):
//        tau = K (q_d - q) + D (dq_d - dq) + c(q, dq)
//      with the command's gains or the configured default (tbe::localisation_gains()), then the
//      TorqueLimiter: +-87/12 Nm and at most 1000 Nm/s (1 Nm per cycle). The limiter starts from
//      the gravity torque at reset, as a real robot is already holding itself. That torque drives
//      the arm's motors; the fingers' position servos get half the commanded width each, their
//      force capped at grasp_force / 2 (grasp_force 0: the scene's force range).
//   2. One mj_step1/mj_step2 of the truth world.
//   3. Sensors: tau_measured = applied torque + N(0, torque_noise_std^2) + bias, bias_j drawn once
//      per SimulatedPanda from U(-torque_bias_max, torque_bias_max), plus the drift fault. Noise
//      streams: rng.split(sensor_noise).split(0).split(reset epoch).split(cycle).
//      With force_model panda, plus the model error of a real Panda's external-torque estimate
//      (its dynamics model is not the robot's): e_j = eps_j (M(q) ddq)_j, the inertial torque of
//      the last cycle's acceleration mis-modelled by a share eps_j = +-kPandaInertiaError, the
//      sign drawn once per SimulatedPanda (rng.split(sensor_noise).split(3)). The default white
//      noise already gives the Panda datasheet's force noise at rest (figures and sources:
//      docs/design.md, "The simulated Panda's force estimate").
//   4. External torque by a discrete momentum observer over the arm's rows of the robot's
//      dynamics (arm and finger dofs; the box is a separate tree):
//        p_k = (M(q_k) dq_k)[arm]
//        I_{k+1} = I_k + h (tau_meas_k - c_k + f_k + r_k) + ((M_{k+1} - M_k) dq_{k+1})[arm]
//        r_{k+1} = K_O (p_{k+1} - p_0 - I_{k+1})
//      h = 1 ms, c = bias force (gravity, Coriolis: MuJoCo's qfrc_bias), f = the model's joint
//      damping -b dq (a real robot's friction model), M with the rotor armature. Under MuJoCo's
//      semi-implicit Euler p_{k+1} - p_k = h F_k + dM dq_{k+1} exactly (F the total generalised
//      force), so without noise r is a first-order low-pass (time constant 1 / K_O) of the true
//      external torque. It reads only q, dq, the measured torque and the model: never contact
//      forces.
//      Together with c = C dq + g, the dM dq term makes the integrand the continuous observer's
//      tau + C^T dq - g (+ f), since dM/dt = C + C^T.
//   5. Wrench at the tcp: F = (J J^T + lambda^2 I)^-1 J tau_ext, J the 6 x 7 tcp Jacobian
//      (linear; angular rows, base frame), lambda = 1e-3 (damped pseudo-inverse transpose).
//
// Fault injection (FaultConfig), cycles counted from reset():
//   - sensor dropout: read_state() in such a cycle returns the last fresh state unchanged but with
//     fresh = false (stale). The robot's internal controller and observer keep running.
//   - torque bias drift: bias_j(t) = bias_j + drift_j t, t = time since reset.
//   - missed cycle: the command written in such a cycle never arrives: the robot applies the
//     previous command and advance() reports command_missed.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/impedance.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/robot/robot_interface.hpp"

namespace tbe {

// How the truth world differs from the scene file, applied to a private mj_copyModel copy before
// its mjData is made.
struct TruthWorldConfig {
  double box_mass_scale = 1.0;  // > 0; multiplies the object body's mass and inertia
  double friction_scale = 1.0;  // > 0; multiplies the sliding friction of EVERY geom and
                                // predefined contact pair (MuJoCo takes the larger of two geoms'
                                // coefficients, so scaling only the box would often change
                                // nothing)
  std::array<double, 3> box_size_error{0, 0, 0};  // m, added to the box geom's half sizes (the
                                                  // result must stay > 1 mm); the inertia follows
                                                  // the new size; reset() raises the box by
                                                  // box_size_error[2] so it rests where the nominal
                                                  // box rests. An object other than one box
                                                  // (SceneObject::is_box) takes 0 only.
};

// The external-force estimate's error model (step 3 above).
enum class ForceModel {
  quiet,  // the white noise and the bias: the estimate is exact up to them
  panda,  // also an inertia model error of kPandaInertiaError per joint
};
std::string_view to_string(ForceModel f) noexcept;
inline constexpr double kPandaInertiaError = 0.1;  // share of M ddq, per joint (an assumption)

struct SensorConfig {
  ForceModel force_model = ForceModel::quiet;
  double torque_noise_std = 0.05;  // Nm, white Gaussian noise per joint and cycle
  double torque_bias_max = 0.1;    // Nm, per-joint bias drawn from U(-max, max)
  double observer_gain = 100.0;    // K_O (1/s); time constant 10 ms; K_O h must stay < 1
};

// A range of cycles [first, first + count), counted from reset().
struct CycleRange {
  std::uint64_t first = 0;
  std::uint64_t count = 0;
  [[nodiscard]] bool contains(std::uint64_t c) const { return c >= first && c - first < count; }
};

struct FaultConfig {
  std::vector<CycleRange> sensor_dropouts;  // cycles whose state is stale
  double sensor_dropout_rate = 0.0;         // [0, 1], extra independent dropouts per cycle
                                            // (stream rng.split(sensor_noise).split(2))
  JointVector torque_bias_drift{};          // Nm/s per joint
  std::vector<CycleRange> missed_cycles;    // cycles whose command is lost
};

struct SimulatedPandaConfig {
  TruthWorldConfig truth;
  SensorConfig sensor;
  FaultConfig faults;
  // The torque rate limit dtau_max the robot applies. The joint ranges, velocity, acceleration
  // and torque limits the robot reports and applies are its scene's and description's
  // (SimulatedPanda::limits(): the Panda's are these members' defaults).
  PandaLimits limits;
  std::optional<JointGains> default_gains;  // unset: the robot's localisation gains
};

// Throws InputError (one line, naming the field) for a non-finite or out-of-range value.
void validate(const SimulatedPandaConfig& c);
// Throws InputError (prefixed by `name`) if t.box_size_error leaves a half size of a box object
// at or below 1 mm, or is not 0 for an object other than one box: the check SimulatedPanda makes
// on its scene, for a caller that wants the error before it starts anything.
void check_box_size_error(const TruthWorldConfig& t, const SceneObject& object,
                          const std::string& name);

class SimulatedPanda final : public RobotBackend {
 public:
  // Loads the scene (tbe::PandaScene::load: validated, names checked), copies its model and
  // applies cfg.truth. Throws tbe::SceneError for a bad scene or a timestep other than 1 ms,
  // tbe::InputError for a bad config. The robot starts at the scene's "home" keyframe (or
  // qpos0) with the scene's box pose; call reset() to place it.
  // `object` and `robot` select the scene's object and name its robot as tbe::PandaScene::load
  // does.
  SimulatedPanda(const std::filesystem::path& scene, const SimulatedPandaConfig& cfg,
                 const Rng& rng, const ObjectSelection& object = {},
                 const RobotDescription& robot = {});
  // Same from a loaded model (e.g. the planner's); the model is copied, never modified.
  SimulatedPanda(const ModelPtr& model, const SimulatedPandaConfig& cfg, const Rng& rng,
                 const std::string& name = "<model>", const ObjectSelection& object = {},
                 const RobotDescription& robot = {});
  ~SimulatedPanda() override;

  // Puts the box at `box_pose` (world frame; quaternion normalised) at rest, the arm at q (rad,
  // within the joint range) at rest, the fingers at finger_width (m, [0, 0.08]), clears applied
  // forces, time, warnings and the observer, and starts a new noise epoch. The robot then holds q.
  // Throws tbe::InputError for non-finite or out-of-range values.
  void reset(const Pose& box_pose, const JointVector& q, double finger_width = 0.08);

  // RobotBackend
  [[nodiscard]] RobotState read_state() override;
  // Stores the command for the current cycle. A non-finite command is discarded (the robot keeps
  // the previous one), the finger width is clamped to [0, 0.08] m.
  void write_command(const JointImpedanceCommand& command) override;
  // Throws tbe::MujocoError if the truth world raises a MuJoCo error or warning (e.g. a bad
  // acceleration); the backend must then be reset.
  CycleReport advance() override;
  [[nodiscard]] double cycle_period() const override { return dt_; }
  // The scene's joint ranges and motor torque limits, the description's velocity and
  // acceleration limits, the config's torque rate limit.
  [[nodiscard]] const PandaLimits& limits() const override { return limits_; }

  // Ground truth, for tests and experiments (never for the controller).
  [[nodiscard]] Pose true_box_pose() const;
  // True if the box centre is at least min_rise (m) above its height at reset, it touches no
  // non-robot geom (not the table) and it touches the robot.
  [[nodiscard]] bool box_lifted(double min_rise = 0.05) const;
  // True if any robot geom touches the box geom now.
  [[nodiscard]] bool robot_touches_box() const;
  [[nodiscard]] JointVector true_q() const;
  [[nodiscard]] JointVector true_dq() const;
  // The torque applied to the arm in the last cycle (Nm).
  [[nodiscard]] const JointVector& applied_torque() const { return torque_limiter_.last(); }
  // The truth world. Tests may write xfrc_applied (persistent until reset()); anything else
  // breaks the simulation's invariants.
  [[nodiscard]] const mjModel& truth_model() const { return *model_; }
  [[nodiscard]] mjData& truth_data() { return *data_; }
  [[nodiscard]] const mjData& truth_data() const { return *data_; }
  [[nodiscard]] const PandaIndex& index() const { return ix_; }
  [[nodiscard]] const SimulatedPandaConfig& config() const { return cfg_; }
  // The per-joint sensor bias now (Nm), drift included.
  [[nodiscard]] JointVector torque_bias() const;

 private:
  void apply_truth_config(const std::string& name);
  void start_observer();
  // Fills state_ (cycle `cycle`) from the truth world now: tau_applied was applied in the last
  // cycle and read as tau_meas by the sensors.
  void measure(std::uint64_t cycle, const JointVector& tau_applied, const JointVector& tau_meas);
  // model_error: added to the reading (force_model panda), nullptr for none.
  [[nodiscard]] JointVector sensor_reading(const JointVector& tau_applied, std::uint64_t cycle,
                                           const JointVector* model_error = nullptr) const;
  // eps_j (M(q) ddq)_j on the truth world's current q and last acceleration.
  [[nodiscard]] JointVector inertia_model_error();
  [[nodiscard]] bool dropout(std::uint64_t cycle) const;
  void set_finger_force_cap(double grasp_force);

  struct ModelDeleter {
    void operator()(mjModel* m) const;
  };

  SimulatedPandaConfig cfg_;
  PandaLimits limits_;
  Rng rng_;
  std::unique_ptr<mjModel, ModelDeleter> model_;
  DataPtr data_;
  PandaIndex ix_;
  double dt_ = 0.001;
  ImpedanceGains default_gains_;
  std::vector<int> robot_dofs_;               // arm dofs then finger dofs
  std::vector<double> finger_force_nominal_;  // (n_finger_actuators) scene's force cap, N
  TorqueLimiter torque_limiter_;
  JointVector bias0_{};          // Nm, per-joint sensor bias
  JointVector inertia_error_{};  // eps_j, signed share of the inertial torque (force_model panda)
  std::vector<double> m_ddq_;    // (nv) scratch: M(q) ddq
  std::uint64_t epoch_ = 0;      // resets so far
  double box_rest_z_ = 0.0;      // m, box centre height at reset

  JointImpedanceCommand command_{};  // the command the robot applies
  JointImpedanceCommand pending_{};  // written this cycle, applied by advance()
  bool has_pending_ = false;
  std::vector<char> is_robot_geom_;  // (ngeom) 1 for geoms on robot bodies
  RobotState state_{};               // state at the start of the current cycle
  RobotState last_fresh_{};          // the last state delivered fresh

  // Observer, all over the arm rows.
  std::vector<double> m_prev_;  // (nv x nv) mass matrix at the current state
  std::vector<double> m_next_;  // (nv x nv) scratch
  std::vector<double> jac_;     // (6 x nv) tcp Jacobian scratch
  JointVector p0_{};            // momentum at reset
  JointVector integral_{};
  JointVector residual_{};  // r, the external torque estimate
};

}  // namespace tbe
