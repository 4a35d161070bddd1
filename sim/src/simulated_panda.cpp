#include "tbe/sim/simulated_panda.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Dense>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/guard.hpp"

namespace tbe {
namespace {

constexpr double kCycle = 0.001;          // s, the Panda's control period
constexpr double kMaxFingerWidth = 0.08;  // m, Franka Hand
constexpr double kWrenchDamping = 1e-3;   // lambda of the damped pseudo-inverse

// Sub-streams of rng.split(RngPurpose::sensor_noise).
constexpr std::uint64_t kNoiseStream = 0;
constexpr std::uint64_t kBiasStream = 1;
constexpr std::uint64_t kDropoutStream = 2;
constexpr std::uint64_t kModelErrorStream = 3;

int warning_count(const mjData& d) {
  int n = 0;
  for (int i = 0; i < mjNWARNING; ++i) n += d.warning[i].number;
  return n;
}

std::string first_warning(const mjData& d, int before[mjNWARNING]) {
  static const char* names[mjNWARNING] = {"inertia",
                                          "contact buffer full",
                                          "constraint buffer full",
                                          "visual geom buffer full",
                                          "bad qpos",
                                          "bad qvel",
                                          "bad qacc",
                                          "bad ctrl"};
  for (int i = 0; i < mjNWARNING; ++i) {
    if (d.warning[i].number > before[i]) return names[i];
  }
  return "warning";
}

void check_positive(double v, const char* what) {
  if (!std::isfinite(v) || !(v > 0))
    throw InputError(std::string("simulated panda: ") + what + " must be positive");
}

void check_nonnegative(double v, const char* what) {
  if (!std::isfinite(v) || v < 0)
    throw InputError(std::string("simulated panda: ") + what + " must be >= 0");
}

ImpedanceGains to_impedance(const JointGains& g) {
  ImpedanceGains out;
  out.stiffness = g.stiffness;
  out.damping = g.damping;
  return out;
}

}  // namespace

std::string_view to_string(ForceModel f) noexcept {
  switch (f) {
    case ForceModel::quiet:
      return "quiet";
    case ForceModel::panda:
      return "panda";
  }
  return "?";
}

void check_box_size_error(const TruthWorldConfig& t, const SceneObject& object,
                          const std::string& name) {
  if (!object.is_box()) {
    if (t.box_size_error != std::array<double, 3>{0, 0, 0}) {
      throw InputError(name + ": truth.box_size_error applies to an object that is one box only");
    }
    return;
  }
  const std::array<double, 3> half = object.shape->box_half_size();
  for (int k = 0; k < 3; ++k) {
    if (!(half[k] + t.box_size_error[k] > 1e-3)) {
      throw InputError(name + ": truth.box_size_error leaves a box half size below 1 mm");
    }
  }
}

void validate(const SimulatedPandaConfig& c) {
  check_positive(c.truth.box_mass_scale, "truth.box_mass_scale");
  check_positive(c.truth.friction_scale, "truth.friction_scale");
  for (double e : c.truth.box_size_error) {
    if (!std::isfinite(e)) throw InputError("simulated panda: truth.box_size_error must be finite");
  }
  check_nonnegative(c.sensor.torque_noise_std, "sensor.torque_noise_std");
  check_nonnegative(c.sensor.torque_bias_max, "sensor.torque_bias_max");
  check_positive(c.sensor.observer_gain, "sensor.observer_gain");
  if (c.sensor.observer_gain * kCycle >= 1.0) {
    throw InputError("simulated panda: sensor.observer_gain must be below 1000 1/s (K_O h < 1)");
  }
  if (!std::isfinite(c.faults.sensor_dropout_rate) || c.faults.sensor_dropout_rate < 0 ||
      c.faults.sensor_dropout_rate > 1) {
    throw InputError("simulated panda: faults.sensor_dropout_rate must be in [0, 1]");
  }
  for (double d : c.faults.torque_bias_drift) {
    if (!std::isfinite(d))
      throw InputError("simulated panda: faults.torque_bias_drift must be finite");
  }
  validate_limits(c.limits);
  if (c.default_gains) {
    for (int j = 0; j < kMaxArmDof; ++j) {
      check_nonnegative(c.default_gains->stiffness[j], "default_gains.stiffness");
      check_nonnegative(c.default_gains->damping[j], "default_gains.damping");
    }
  }
}

void SimulatedPanda::ModelDeleter::operator()(mjModel* m) const {
  mj_deleteModel(m);
}

SimulatedPanda::SimulatedPanda(const std::filesystem::path& scene, const SimulatedPandaConfig& cfg,
                               const Rng& rng, const ObjectSelection& object,
                               const RobotDescription& robot)
    : SimulatedPanda(PandaScene::load(scene, object, robot).model, cfg, rng, scene.string(), object,
                     robot) {}

SimulatedPanda::SimulatedPanda(const ModelPtr& model, const SimulatedPandaConfig& cfg,
                               const Rng& rng, const std::string& name,
                               const ObjectSelection& object, const RobotDescription& robot)
    : cfg_(cfg), limits_(cfg.limits), rng_(rng), torque_limiter_(cfg.limits, kCycle) {
  validate(cfg_);
  if (!model) throw InputError("simulated panda: no model");
  if (std::abs(model->opt.timestep - kCycle) > 1e-12) {
    throw SceneError(name + ": the truth world needs a 0.001 s timestep (the Panda's 1 kHz cycle)");
  }
  mjModel* copy = nullptr;
  guarded([&] { copy = mj_copyModel(nullptr, model.get()); });
  if (!copy) throw MujocoError(name + ": could not copy the model");
  model_.reset(copy);
  ix_ = index_panda_scene(*model_, name, object, robot);
  // The robot's own limits: its joint ranges and motor limits, its velocity and acceleration
  // limits (a motor without a control range keeps the config's torque limit).
  for (int j = 0; j < ix_.joints; ++j) {
    limits_.q_min[j] = ix_.q_min[j];
    limits_.q_max[j] = ix_.q_max[j];
    if (ix_.tau_max[j] > 0) limits_.tau_max[j] = ix_.tau_max[j];
    limits_.dq_max[j] = ix_.robot.velocity_limits[j];
    limits_.ddq_max[j] = ix_.robot.acceleration_limits[j];
  }
  validate_limits(limits_);
  torque_limiter_ = TorqueLimiter(limits_, kCycle);
  apply_truth_config(name);

  data_ = make_data(*model_, name.c_str());
  // Constants that depend on masses (dof_M0, invweight0: the constraint solver's scaling).
  guarded([&] { mj_setConst(model_.get(), data_.get()); });
  validate_finite(*model_, name + " (truth world)");

  dt_ = model_->opt.timestep;
  default_gains_ =
      cfg_.default_gains ? to_impedance(*cfg_.default_gains) : localisation_gains(ix_.robot);
  robot_dofs_.assign(ix_.arm_dof.begin(), ix_.arm_dof.begin() + ix_.joints);
  robot_dofs_.push_back(ix_.finger_dof[0]);
  robot_dofs_.push_back(ix_.finger_dof[1]);
  for (int a : ix_.finger_actuator) {
    finger_force_nominal_.push_back(
        model_->actuator_forcelimited[a] ? model_->actuator_forcerange[2 * a + 1] : 0.0);
  }
  is_robot_geom_.assign(static_cast<std::size_t>(model_->ngeom), 0);
  for (int g = 0; g < model_->ngeom; ++g) {
    for (int b : ix_.robot_bodies) {
      if (model_->geom_bodyid[g] == b) is_robot_geom_[static_cast<std::size_t>(g)] = 1;
    }
  }
  const auto nv2 = static_cast<std::size_t>(model_->nv) * static_cast<std::size_t>(model_->nv);
  m_prev_.assign(nv2, 0.0);
  m_next_.assign(nv2, 0.0);
  jac_.assign(6 * static_cast<std::size_t>(model_->nv), 0.0);
  m_ddq_.assign(static_cast<std::size_t>(model_->nv), 0.0);

  Rng bias = rng_.split(RngPurpose::sensor_noise).split(kBiasStream);
  for (int j = 0; j < kMaxArmDof; ++j) {
    bias0_[j] = bias.uniform(-cfg_.sensor.torque_bias_max, cfg_.sensor.torque_bias_max);
  }
  Rng sign = rng_.split(RngPurpose::sensor_noise).split(kModelErrorStream);
  for (int j = 0; j < kMaxArmDof; ++j) {
    inertia_error_[j] = (sign.uniform() < 0.5 ? -1.0 : 1.0) * kPandaInertiaError;
  }

  // Start at the home keyframe (or qpos0), with the scene's object pose.
  const mjtNum* q0 =
      ix_.home_key >= 0 ? model_->key_qpos + ix_.home_key * model_->nq : model_->qpos0;
  JointVector q{};
  for (int j = 0; j < ix_.joints; ++j) {
    q[j] = std::clamp(q0[ix_.arm_qpos[j]], ix_.q_min[j], ix_.q_max[j]);
  }
  const double width =
      std::clamp(q0[ix_.finger_qpos[0]] + q0[ix_.finger_qpos[1]], 0.0, kMaxFingerWidth);
  Pose box;
  for (int k = 0; k < 3; ++k) box.pos[k] = q0[ix_.object.qpos + k];
  for (int k = 0; k < 4; ++k) box.quat[k] = q0[ix_.object.qpos + 3 + k];
  box.pos[2] -= cfg_.truth.box_size_error[2];  // reset() adds it back
  reset(box, q, width);
}

SimulatedPanda::~SimulatedPanda() = default;

void SimulatedPanda::apply_truth_config(const std::string& name) {
  mjModel& m = *model_;
  const TruthWorldConfig& t = cfg_.truth;
  const int b = ix_.object.body;
  check_box_size_error(cfg_.truth, ix_.object, name);
  if (ix_.object.is_box()) {
    const int g = ix_.object.geoms.front();
    // Box size; the inertia about each axis follows (h_a^2 + h_b^2) of the two other half sizes.
    std::array<double, 3> h_old{};
    std::array<double, 3> h_new{};
    for (int k = 0; k < 3; ++k) h_old[k] = m.geom_size[3 * g + k];
    for (int k = 0; k < 3; ++k) h_new[k] = h_old[k] + t.box_size_error[k];
    for (int k = 0; k < 3; ++k) {
      m.geom_size[3 * g + k] = h_new[k];
      const int a1 = (k + 1) % 3;
      const int a2 = (k + 2) % 3;
      const double before = h_old[a1] * h_old[a1] + h_old[a2] * h_old[a2];
      const double after = h_new[a1] * h_new[a1] + h_new[a2] * h_new[a2];
      m.body_inertia[3 * b + k] *= after / before;
    }
    m.geom_rbound[g] = std::sqrt(h_new[0] * h_new[0] + h_new[1] * h_new[1] + h_new[2] * h_new[2]);
    ix_.object.shape =
        std::make_shared<const kernels::ObjectShape>(kernels::ObjectShape::box(h_new));
    ix_.object.bound_half = h_new;
  }
  // Box mass; subtree masses of the box and all its ancestors follow.
  const double delta = m.body_mass[b] * (t.box_mass_scale - 1.0);
  m.body_mass[b] *= t.box_mass_scale;
  for (int k = 0; k < 3; ++k) m.body_inertia[3 * b + k] *= t.box_mass_scale;
  for (int id = b;; id = m.body_parentid[id]) {
    m.body_subtreemass[id] += delta;
    if (id == 0) break;
  }
  // Friction of every geom, and of every predefined pair (which carries its own: the larger
  // sliding friction of its geoms, scaled alike).
  for (int k = 0; k < m.ngeom; ++k) m.geom_friction[3 * k] *= t.friction_scale;
  for (int p = 0; p < m.npair; ++p) {
    m.pair_friction[5 * p] *= t.friction_scale;
    m.pair_friction[5 * p + 1] *= t.friction_scale;
  }
}

void SimulatedPanda::reset(const Pose& box_pose, const JointVector& q, double finger_width) {
  for (int j = 0; j < ix_.joints; ++j) {
    if (!std::isfinite(q[j]) || q[j] < ix_.q_min[j] || q[j] > ix_.q_max[j]) {
      throw InputError("simulated panda: reset q[" + std::to_string(j) +
                       "] = " + std::to_string(q[j]) + " is outside the joint range");
    }
  }
  if (!std::isfinite(finger_width) || finger_width < 0 || finger_width > kMaxFingerWidth) {
    throw InputError("simulated panda: reset finger_width must be in [0, 0.08] m");
  }
  double qn = 0;
  for (double v : box_pose.quat) qn += v * v;
  qn = std::sqrt(qn);
  const bool pose_ok = std::all_of(box_pose.pos.begin(), box_pose.pos.end(),
                                   [](double v) { return std::isfinite(v); }) &&
                       std::isfinite(qn) && qn > 1e-9;
  if (!pose_ok)
    throw InputError("simulated panda: reset box pose must be finite with a non-zero quaternion");

  mjModel* m = model_.get();
  mjData* d = data_.get();
  mj_resetData(m, d);
  for (int j = 0; j < ix_.joints; ++j) d->qpos[ix_.arm_qpos[j]] = q[j];
  for (int f = 0; f < 2; ++f) {
    const int jid = ix_.finger_joint[f];
    d->qpos[ix_.finger_qpos[f]] =
        std::clamp(0.5 * finger_width, m->jnt_range[2 * jid], m->jnt_range[2 * jid + 1]);
  }
  for (int k = 0; k < 3; ++k) d->qpos[ix_.object.qpos + k] = box_pose.pos[k];
  d->qpos[ix_.object.qpos + 2] += cfg_.truth.box_size_error[2];
  for (int k = 0; k < 4; ++k) d->qpos[ix_.object.qpos + 3 + k] = box_pose.quat[k] / qn;
  for (int a : ix_.finger_actuator) d->ctrl[a] = 0.5 * finger_width;
  set_finger_force_cap(0.0);
  guarded([&] { mj_forward(m, d); });
  if (warning_count(*d) != 0) throw MujocoError("simulated panda: MuJoCo warning at reset");

  // The robot is holding itself against gravity when control starts.
  JointVector gravity{};
  for (int j = 0; j < ix_.joints; ++j) gravity[j] = d->qfrc_bias[ix_.arm_dof[j]];
  torque_limiter_.reset(gravity);
  for (int j = 0; j < ix_.joints; ++j) d->ctrl[ix_.arm_actuator[j]] = torque_limiter_.last()[j];

  command_ = JointImpedanceCommand{};
  command_.q_d = q;
  command_.finger_width = finger_width;
  has_pending_ = false;
  box_rest_z_ = d->qpos[ix_.object.qpos + 2];
  ++epoch_;
  start_observer();
  state_ = RobotState{};
  measure(0, torque_limiter_.last(), sensor_reading(torque_limiter_.last(), 0));
  last_fresh_ = state_;
}

void SimulatedPanda::start_observer() {
  mj_fullM(model_.get(), m_prev_.data(), data_->qM);
  const int nv = model_->nv;
  for (int i = 0; i < ix_.joints; ++i) {
    const int r = ix_.arm_dof[i];
    double p = 0;
    for (int c : robot_dofs_) p += m_prev_[static_cast<std::size_t>(r * nv + c)] * data_->qvel[c];
    p0_[i] = p;
  }
  integral_.fill(0.0);
  residual_.fill(0.0);
}

JointVector SimulatedPanda::torque_bias() const {
  JointVector b{};
  const double t = data_->time;
  for (int j = 0; j < kMaxArmDof; ++j) b[j] = bias0_[j] + cfg_.faults.torque_bias_drift[j] * t;
  return b;
}

JointVector SimulatedPanda::sensor_reading(const JointVector& tau_applied, std::uint64_t cycle,
                                           const JointVector* model_error) const {
  Rng noise = rng_.split(RngPurpose::sensor_noise).split(kNoiseStream).split(epoch_).split(cycle);
  const JointVector bias = torque_bias();
  JointVector out{};
  for (int j = 0; j < kMaxArmDof; ++j) {
    // Draw even when the std is 0, so that the stream's use does not depend on the config.
    const double n = noise.normal();
    if (j >= ix_.joints) continue;  // a padding slot: no joint, no reading
    out[j] = tau_applied[j] + cfg_.sensor.torque_noise_std * n + bias[j];
    if (model_error != nullptr) out[j] += (*model_error)[j];
  }
  return out;
}

JointVector SimulatedPanda::inertia_model_error() {
  // d->qacc: the acceleration of the last step (mj_step1 does not recompute it).
  mj_mulM(model_.get(), data_.get(), m_ddq_.data(), data_->qacc);
  JointVector e{};
  for (int j = 0; j < ix_.joints; ++j) {
    e[j] = inertia_error_[j] * m_ddq_[static_cast<std::size_t>(ix_.arm_dof[j])];
  }
  return e;
}

void SimulatedPanda::measure(std::uint64_t cycle, const JointVector& tau_applied,
                             const JointVector& tau_meas) {
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  RobotState& s = state_;
  for (int j = 0; j < ix_.joints; ++j) {
    s.q[j] = d->qpos[ix_.arm_qpos[j]];
    s.dq[j] = d->qvel[ix_.arm_dof[j]];
  }
  s.q_d = command_.q_d;
  s.dq_d = command_.dq_d;
  s.tau_commanded = tau_applied;
  s.tau_measured = tau_meas;
  s.tau_ext_estimated = residual_;
  s.finger_width = d->qpos[ix_.finger_qpos[0]] + d->qpos[ix_.finger_qpos[1]];
  s.time = d->time;
  s.cycle = cycle;
  s.fresh = true;

  // Wrench at the tcp from the external torque: F = (J J^T + l^2 I)^-1 J tau_ext.
  const int nv = m->nv;
  mj_jacSite(m, d, jac_.data(), jac_.data() + 3 * nv, ix_.tcp_site);
  // A padding slot (an arm of fewer joints) has a zero column and a zero residual.
  Eigen::Matrix<double, 6, kMaxArmDof> J = Eigen::Matrix<double, 6, kMaxArmDof>::Zero();
  for (int r = 0; r < 6; ++r) {
    for (int j = 0; j < ix_.joints; ++j)
      J(r, j) = jac_[static_cast<std::size_t>(r * nv + ix_.arm_dof[j])];
  }
  const Eigen::Map<const Eigen::Matrix<double, kMaxArmDof, 1>> tau(residual_.data());
  Eigen::Matrix<double, 6, 6> A = J * J.transpose();
  A.diagonal().array() += kWrenchDamping * kWrenchDamping;
  const Eigen::Matrix<double, 6, 1> F = A.ldlt().solve(J * tau);
  for (int k = 0; k < 6; ++k) s.wrench_ext[static_cast<std::size_t>(k)] = F(k);
}

bool SimulatedPanda::dropout(std::uint64_t cycle) const {
  for (const CycleRange& r : cfg_.faults.sensor_dropouts) {
    if (r.contains(cycle)) return true;
  }
  if (cfg_.faults.sensor_dropout_rate > 0) {
    Rng u = rng_.split(RngPurpose::sensor_noise).split(kDropoutStream).split(epoch_).split(cycle);
    return u.uniform() < cfg_.faults.sensor_dropout_rate;
  }
  return false;
}

RobotState SimulatedPanda::read_state() {
  if (dropout(state_.cycle)) {
    RobotState s = last_fresh_;
    s.fresh = false;
    return s;
  }
  last_fresh_ = state_;
  return state_;
}

void SimulatedPanda::write_command(const JointImpedanceCommand& command) {
  // A real robot refuses a broken command; this one keeps the previous command instead.
  if (!command_is_finite(command)) return;
  pending_ = command;
  has_pending_ = true;
}

void SimulatedPanda::set_finger_force_cap(double grasp_force) {
  mjModel* m = model_.get();
  for (std::size_t i = 0; i < ix_.finger_actuator.size(); ++i) {
    const int a = ix_.finger_actuator[i];
    const double nominal = finger_force_nominal_[i];
    double cap = nominal;
    if (grasp_force > 0)
      cap = nominal > 0 ? std::min(0.5 * grasp_force, nominal) : 0.5 * grasp_force;
    m->actuator_forcelimited[a] = cap > 0 ? 1 : 0;
    m->actuator_forcerange[2 * a] = cap > 0 ? -cap : 0.0;
    m->actuator_forcerange[2 * a + 1] = cap > 0 ? cap : 0.0;
  }
}

CycleReport SimulatedPanda::advance() {
  mjModel* m = model_.get();
  mjData* d = data_.get();
  const std::uint64_t k = state_.cycle;
  CycleReport report;
  bool missed = false;
  for (const CycleRange& r : cfg_.faults.missed_cycles) missed = missed || r.contains(k);
  if (missed) {
    report.command_missed = true;
  } else if (has_pending_) {
    command_ = pending_;
  }
  has_pending_ = false;

  // Joint impedance with gravity compensation on the state at the start of the cycle (d holds
  // mj_step1's results for it), then the robot's torque limits.
  const ImpedanceGains gains = command_.gains ? to_impedance(*command_.gains) : default_gains_;
  apply_joint_impedance(*m, *d, ix_, gains, command_.q_d.data(), command_.dq_d.data());
  JointVector tau{};
  for (int j = 0; j < ix_.joints; ++j) tau[j] = d->ctrl[ix_.arm_actuator[j]];
  const JointVector applied = torque_limiter_.limit(tau);
  for (int j = 0; j < ix_.joints; ++j) d->ctrl[ix_.arm_actuator[j]] = applied[j];
  const double half = 0.5 * std::clamp(command_.finger_width, 0.0, kMaxFingerWidth);
  for (int a : ix_.finger_actuator) d->ctrl[a] = half;
  set_finger_force_cap(command_.grasp_force);

  // What the observer needs from this cycle's start: bias and friction forces.
  JointVector bias{};
  JointVector friction{};
  for (int j = 0; j < ix_.joints; ++j) {
    const int v = ix_.arm_dof[j];
    bias[j] = d->qfrc_bias[v];
    friction[j] = -m->dof_damping[v] * d->qvel[v];
  }
  JointVector model_error{};
  const bool panda = cfg_.sensor.force_model == ForceModel::panda;
  if (panda) model_error = inertia_model_error();
  const JointVector tau_meas = sensor_reading(applied, k + 1, panda ? &model_error : nullptr);

  int before[mjNWARNING];
  for (int i = 0; i < mjNWARNING; ++i) before[i] = d->warning[i].number;
  guarded([&] {
    mj_step2(m, d);
    mj_step1(m, d);
  });
  for (int i = 0; i < mjNWARNING; ++i) {
    if (d->warning[i].number != before[i]) {
      throw MujocoError("simulated panda: truth world " + first_warning(*d, before) +
                        " at t = " + std::to_string(d->time) + " s; reset the backend");
    }
  }

  // Momentum observer over the arm rows (see the header for the discrete form).
  const int nv = m->nv;
  mj_fullM(m, m_next_.data(), d->qM);
  const double K = cfg_.sensor.observer_gain;
  for (int i = 0; i < ix_.joints; ++i) {
    const int r = ix_.arm_dof[i];
    double p = 0;
    double dm_dq = 0;
    for (int c : robot_dofs_) {
      const auto rc = static_cast<std::size_t>(r * nv + c);
      p += m_next_[rc] * d->qvel[c];
      dm_dq += (m_next_[rc] - m_prev_[rc]) * d->qvel[c];
    }
    integral_[i] += dt_ * (tau_meas[i] - bias[i] + friction[i] + residual_[i]) + dm_dq;
    residual_[i] = K * (p - p0_[i] - integral_[i]);
  }
  m_prev_.swap(m_next_);

  measure(k + 1, applied, tau_meas);
  return report;
}

Pose SimulatedPanda::true_box_pose() const {
  Pose p;
  for (int k = 0; k < 3; ++k) p.pos[k] = data_->qpos[ix_.object.qpos + k];
  for (int k = 0; k < 4; ++k) p.quat[k] = data_->qpos[ix_.object.qpos + 3 + k];
  return p;
}

bool SimulatedPanda::robot_touches_box() const {
  for (int i = 0; i < data_->ncon; ++i) {
    const mjContact& c = data_->contact[i];
    const auto g1 = static_cast<std::size_t>(c.geom1), g2 = static_cast<std::size_t>(c.geom2);
    if (ix_.object.is_geom[g1] && is_robot_geom_[g2]) return true;
    if (ix_.object.is_geom[g2] && is_robot_geom_[g1]) return true;
  }
  return false;
}

bool SimulatedPanda::box_lifted(double min_rise) const {
  if (data_->qpos[ix_.object.qpos + 2] - box_rest_z_ < min_rise) return false;
  const std::vector<std::uint8_t>& is_object = ix_.object.is_geom;
  for (int i = 0; i < data_->ncon; ++i) {
    const mjContact& c = data_->contact[i];
    const auto g1 = static_cast<std::size_t>(c.geom1), g2 = static_cast<std::size_t>(c.geom2);
    // Any contact of the object with something other than the robot: it is not held up.
    const int other = is_object[g1] ? c.geom2 : is_object[g2] ? c.geom1 : -1;
    if (other >= 0 && !is_object[static_cast<std::size_t>(other)] &&
        !is_robot_geom_[static_cast<std::size_t>(other)]) {
      return false;
    }
  }
  return robot_touches_box();
}

JointVector SimulatedPanda::true_q() const {
  JointVector q{};
  for (int j = 0; j < ix_.joints; ++j) q[j] = data_->qpos[ix_.arm_qpos[j]];
  return q;
}

JointVector SimulatedPanda::true_dq() const {
  JointVector v{};
  for (int j = 0; j < ix_.joints; ++j) v[j] = data_->qvel[ix_.arm_dof[j]];
  return v;
}

}  // namespace tbe
