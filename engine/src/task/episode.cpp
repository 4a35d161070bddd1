#include "tbe/engine/task/episode.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>

#include <Eigen/Core>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/kinematics/inverse_kinematics.hpp"
#include "tbe/engine/kinematics/spline.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/planning/information_gain.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tbe {
namespace {

JointState joint_state_of(const RobotState& s) {
  JointState j;
  j.q = s.q;
  j.finger_q = {0.5 * s.finger_width, 0.5 * s.finger_width};
  return j;  // at rest: the episode only plans and filters from a settled robot
}

double weighted_spread(const Belief& b) {
  const auto w = b.weights();
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < w.size(); ++i) {
    mx += w[i] * b.x[i];
    my += w[i] * b.y[i];
  }
  double v = 0;
  for (std::size_t i = 0; i < w.size(); ++i) {
    v += w[i] * ((b.x[i] - mx) * (b.x[i] - mx) + (b.y[i] - my) * (b.y[i] - my));
  }
  return std::sqrt(v);
}

// A rest-to-rest motion through `via` (rows), timed to the robot's limits at `dt`.
JointTrajectory motion_through(const RobotDescription& robot, const ArmConfig& q0,
                               const std::vector<ArmConfig>& via, double dt, double finger_width) {
  Eigen::VectorXd start(kMaxArmDof);
  Eigen::MatrixXd pts(static_cast<Eigen::Index>(via.size()), kMaxArmDof);
  for (int j = 0; j < kMaxArmDof; ++j) start[j] = q0[j];
  for (std::size_t r = 0; r < via.size(); ++r) {
    for (int j = 0; j < kMaxArmDof; ++j) pts(static_cast<Eigen::Index>(r), j) = via[r][j];
  }
  TrajectoryTiming timing = robot_timing(robot);
  timing.dt = dt;
  timing.velocity_scale = 0.3;
  timing.acceleration_scale = 0.3;
  JointTrajectory t = sample_trajectory(ViaPointSpline(start, pts), timing);
  t.finger_width = finger_width;
  return t;
}

// Holds q for `seconds` with the hand commanded to `width`.
JointTrajectory hold_at(const ArmConfig& q, double seconds, double dt, double width) {
  JointTrajectory t;
  t.dt = dt;
  t.finger_width = width;
  const auto n = static_cast<std::size_t>(std::ceil(seconds / dt));
  t.q.resize(n * kMaxArmDof);
  t.dq.assign(n * kMaxArmDof, 0.0);
  for (std::size_t k = 0; k < n; ++k) std::copy(q.begin(), q.end(), t.q.begin() + k * kMaxArmDof);
  return t;
}

// Holds the last set-point for `cycles` and clears a reflex stop; a stopped robot ends the
// episode.
void settle(ControlLoop& robot, std::uint64_t cycles) {
  robot.hold(cycles);
  if (robot.mode() == LoopMode::reflex) robot.recover();
  if (robot.mode() == LoopMode::stopped) {
    throw InputError(std::string("the robot stopped: ") + robot.mode_message());
  }
}

// What the filter needs of an executed motion: the commands reached (an early stop ends off the
// measurement grid, and its last measurement, often the contact, is taken on the final state, so
// the last set-point is held to the end of that period) and the contact signal, P planning steps
// per measurement.
ExecutedMotion executed_motion(const JointState& start, const JointTrajectory& traj,
                               const ExecutionResult& ex, std::size_t P) {
  ExecutedMotion motion;
  motion.start = start;
  motion.commands = traj.prefix(ex.executed_steps);
  const std::size_t K = (motion.commands.steps() + P - 1) / P;
  while (motion.commands.steps() > 0 && motion.commands.steps() < K * P) {
    const std::size_t last = motion.commands.steps() - 1;
    for (int j = 0; j < kMaxArmDof; ++j)
      motion.commands.q.push_back(motion.commands.q[last * kMaxArmDof + j]);
    motion.commands.dq.insert(motion.commands.dq.end(), kMaxArmDof, 0.0);
  }
  motion.z.assign(K, 0);
  for (std::size_t k = 0; k < K && k < ex.z.size(); ++k) motion.z[k] = ex.z[k];
  // The early stop is itself a contact reading (the estimated contact force passed its
  // threshold), whatever the torque-norm signal said in that last period.
  if (K > 0 && ex.outcome.reason == MotionEnd::early_stop_contact_force) motion.z[K - 1] = 1;
  motion.end = joint_state_of(ex.final_state);
  return motion;
}

// One filter step on an executed motion; returns the resampling done (none for an empty one)
// and adds the Metropolis-Hastings moves it accepted to `moves`.
ResampleKind filter_step(ParticleFilter& filter, Belief& b, const ExecutedMotion& motion,
                         const Rng& rng, std::size_t& moves) {
  if (motion.z.empty()) return ResampleKind::none;
  const ResampleReport r = filter.step(b, motion, rng).resample;
  moves += r.moves_accepted;
  return r.kind;
}

// A rest-to-rest motion lifting the tcp straight up by `height` from q (orientation kept), or
// nothing if the IK fails.
std::optional<JointTrajectory> retreat_motion(const PandaScene& model, mjData& d,
                                              const ArmConfig& q, double height, double dt,
                                              double finger_width, const Rng& rng) {
  const TcpPose now = tcp_pose(*model.model, d, model.index, q);
  IkTarget target;
  target.position = {now.position[0], now.position[1], now.position[2] + height};
  target.orientation = TcpOrientation::down_fixed_yaw;
  target.yaw = tcp_yaw(now.rotation);
  IkConfig ik;
  ik.rest_posture = q;
  const IkResult up = solve_ik(*model.model, d, model.index, target, q, ik, rng);
  if (!up.success) return std::nullopt;
  return motion_through(model.index.robot, q, {up.q}, dt, finger_width);
}

}  // namespace

void validate(const EpisodeConfig& c) {
  check_knobs(episode_knobs(), c);
  validate(c.robot);
  if (c.particles == 0) throw InputError("particles must be at least 1");
  if (!(c.sigma_pos >= 0) || !std::isfinite(c.sigma_pos))
    throw InputError("sigma_pos must be >= 0");
  if (!(c.sigma_yaw >= 0) || !std::isfinite(c.sigma_yaw))
    throw InputError("sigma_yaw must be >= 0");
  if (!std::isfinite(c.prior.offset[0]) || !std::isfinite(c.prior.offset[1])) {
    throw InputError("prior mode offset must be finite");
  }
  validate(c.scenario);
  validate(c.world);
  if (!(c.world.time.planning_dt <= 0.01)) throw InputError("planning_dt must be in (0, 0.01] s");
  if (!(c.world.stop_force < c.loop.reflex_force)) {
    throw InputError("early_stop_force must be below the reflex force");
  }
  if (!(c.grasp_threshold >= 0 && c.grasp_threshold <= 1)) {
    throw InputError("grasp_threshold must be in [0, 1]");
  }
  if (!(c.retreat_height >= 0 && c.retreat_height <= 0.3))
    throw InputError("retreat_height must be in [0, 0.3] m");
  if (!(c.contact_threshold > 0) || !std::isfinite(c.contact_threshold)) {
    throw InputError("contact_threshold must be positive");
  }
  if (std::isnan(c.grasp.early_stop_force) || !(c.grasp.early_stop_force > 0)) {
    throw InputError("grasp.early_stop_force must be positive");
  }
  validate(c.planner);
}

GraspOutcome execute_grasp(const PandaScene& model, ControlLoop& robot, const Pose& est,
                           const EpisodeConfig& cfg, const Rng& rng, mjData& d) {
  const double dt = cfg.world.time.planning_dt;
  const ArmConfig q_now = robot.read_state().q;
  IkTarget target;
  target.orientation = TcpOrientation::down_fixed_yaw;
  // Across the object's narrowest width at the estimate (the box: across its y axis, at its
  // centre plus grasp_height, as before).
  const GraspTarget across = grasp_target(est, *model.index.object.shape, cfg.grasp);
  target.yaw = across.yaw;
  target.yaw_modulo_pi = true;
  const std::array<double, 3> grasp_point = across.position;
  IkConfig ik;
  const Rng ik_rng = rng.split(RngPurpose::ik_restart).split(1000);
  target.position = {grasp_point[0], grasp_point[1], grasp_point[2] + cfg.grasp.approach_height};
  const IkResult pre = solve_ik(*model.model, d, model.index, target, q_now, ik, ik_rng.split(0));
  target.position = grasp_point;
  const IkResult at = solve_ik(*model.model, d, model.index, target, pre.q, ik, ik_rng.split(1));
  target.position = {grasp_point[0], grasp_point[1], grasp_point[2] + cfg.grasp.lift_height};
  const IkResult up = solve_ik(*model.model, d, model.index, target, at.q, ik, ik_rng.split(2));
  if (!pre.success || !at.success || !up.success) return {true, {}};
  // The grasp's own early-stop threshold, the loop's restored on every way out.
  struct RestoreStop {
    ControlLoop& loop;
    double force;
    ~RestoreStop() { loop.set_early_stop_force(force); }
  } restore{robot, robot.early_stop_force()};
  robot.set_early_stop_force(cfg.grasp.early_stop_force);
  ExecutionConfig gc;
  const ImpedanceGains soft = grasp_gains(model.index.robot);
  gc.gains = JointGains{soft.stiffness, soft.damping};
  gc.contact_threshold = cfg.contact_threshold;
  gc.sensing_joints = model.index.robot.sensing_joints;
  // Over the estimate, at rest, then straight down: one spline through both via-points keeps
  // its speed at the pre-grasp point and overshoots sideways while descending, onto the box.
  const auto over = execute_trajectory(
      robot, motion_through(model.index.robot, q_now, {pre.q}, dt, cfg.grasp.open_width), gc);
  const auto approach =
      over.outcome.reason == MotionEnd::finished
          ? execute_trajectory(robot,
                               motion_through(model.index.robot, robot.read_state().q, {at.q}, dt,
                                              cfg.grasp.open_width),
                               gc)
          : over;
  gc.grasp_force = cfg.grasp.grasp_force;
  const auto close =
      execute_trajectory(robot, hold_at(robot.read_state().q, cfg.grasp.close_time, dt, 0.0), gc);
  const auto lift = execute_trajectory(
      robot, motion_through(model.index.robot, robot.read_state().q, {up.q}, dt, 0.0), gc);
  const auto hold = execute_trajectory(robot, hold_at(up.q, cfg.grasp.hold_time, dt, 0.0), gc);
  GraspOutcome end;
  for (const auto* e : {&over, &approach, &close, &lift, &hold}) {
    end.motions.push_back(e->outcome.reason);
  }
  return end;
}

EpisodeResult run_episode(const PandaScene& scene, ControlLoop& robot, const Pose& true_pose,
                          const EpisodeConfig& cfg, const Rng& rng, int threads,
                          const SuccessJudge& judge, const IterationCallback& on_iteration) {
  validate(cfg);
  validate(true_pose, "run_episode: true_pose");
  // The scene was loaded with its object and robot: a config naming others would be silently
  // ignored, so it is refused (an empty object name is the scene's own choice).
  const SceneObject& obj = scene.index.object;
  if ((!cfg.object.body.empty() && cfg.object.body != obj.body_name) ||
      (!cfg.object.support.empty() && cfg.object.support != obj.support_name)) {
    const auto name = [](const std::string& s) { return s.empty() ? std::string("-") : s; };
    throw InputError("run_episode: config object {body: " + name(cfg.object.body) +
                     ", support: " + name(cfg.object.support) + "} is not the scene's (" +
                     name(obj.body_name) + ", " + name(obj.support_name) +
                     "): load the scene with it (PandaScene::load(path, object, robot))");
  }
  if (!(cfg.robot == scene.index.robot)) {
    throw InputError(
        "run_episode: the config's robot section differs from the scene's robot (load the scene "
        "with it: PandaScene::load(path, object, robot))");
  }
  const kernels::ObjectShape& object = *scene.index.object.shape;
  check_graspable(object, scene.index.object.nominal, cfg.grasp);  // skipped for grasp: none
  const bool grasping = cfg.grasp.mode != GraspMode::none;
  robot.set_early_stop_force(cfg.world.stop_force);  // the world model is the robot's too
  const PandaScene model = with_timestep(scene, cfg.world.time.planning_dt);
  // The yaw scale's default: the largest half size of the object's body-frame bound.
  const auto& half = scene.index.object.bound_half;
  RolloutPool pool(model.model, threads);
  PlannerConfig pc = cfg.planner;
  if (!(pc.gain.yaw_scale > 0)) pc.gain.yaw_scale = std::max({half[0], half[1], half[2]});
  Planner planner(model, pool, pc, cfg.world);
  ParticleFilter filter(model, pool, cfg.filter, cfg.world);

  // The prior: fixed in the world (the scenario's modes, or the nominal box -+ the offset), or
  // one mode at the truth and the other on a random side of it.
  Rng prior_rng = rng.split(RngPurpose::prior);
  PriorConfig prior;
  if (cfg.scenario.prior == PriorPlacement::fixed) {
    prior = scenario_prior(scene, cfg.scenario, cfg.prior, cfg.sigma_pos, cfg.sigma_yaw);
  } else {
    const double side = prior_rng.uniform() < 0.5 ? 1.0 : -1.0;
    Pose centre = true_pose;
    for (int k = 0; k < 2; ++k) centre.pos[k] -= side * cfg.prior.offset[k];
    PriorModes modes;
    modes.offset = {side * cfg.prior.offset[0], side * cfg.prior.offset[1]};
    prior = bimodal_prior(centre, modes, cfg.sigma_pos, cfg.sigma_yaw);
  }
  Belief b = sample_prior(prior, cfg.particles, prior_rng.split(1));
  if (prior.sigma_pos > 0 && prior.sigma_yaw > 0) filter.set_prior(prior);

  EpisodeResult res;
  res.true_pose = true_pose;
  res.initial_belief = b;
  ExecutionConfig ec;
  ec.measurement_period = cfg.world.time.measurement_period;
  ec.contact_threshold = cfg.contact_threshold;
  ec.sensing_joints = scene.index.robot.sensing_joints;
  ec.aggregation = ContactAggregation::any;
  const auto settle_cycles = static_cast<std::uint64_t>(
      TimeGrid::steps(cfg.world.time.settle_time, robot.backend().cycle_period()));
  const std::size_t P = filter.measurement().period_steps;
  // Scratch for the inverse kinematics of the withdrawals and the grasp.
  const DataPtr d = make_data(*model.model);

  GraspEstimate grasp = grasp_estimate(b, object, cfg.grasp);  // where to grasp, P(success)
  for (std::size_t it = 1;
       it <= cfg.max_iterations && (!grasping || grasp.probability < cfg.grasp_threshold); ++it) {
    const Rng it_rng = rng.split(it);
    IterationRecord rec;
    rec.iteration = it;
    rec.belief_before = b;
    const JointState start = joint_state_of(robot.read_state());
    rec.start = start;
    const auto t0 = std::chrono::steady_clock::now();
    rec.plan = planner.plan(b, start, it_rng.split(1));
    rec.planning_latency_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    res.planning_latency_s.push_back(rec.planning_latency_s);
    rec.expected_gain = rec.plan.expected_gain();
    rec.chosen = rec.plan.chosen;
    rec.prune_step = rec.plan.prune_step;

    const ExecutionResult ex = execute_trajectory(robot, rec.plan.trajectory, ec);
    settle(robot, settle_cycles);
    rec.motion_end = ex.outcome.reason;
    rec.executed_steps = ex.executed_steps;
    ExecutedMotion motion = executed_motion(start, rec.plan.trajectory, ex, P);
    rec.z = motion.z;
    // One row per filter measurement (an early stop's last one is on the final state).
    rec.q_meas = ex.q_meas;
    rec.q_meas.resize(std::min(rec.q_meas.size(), rec.z.size() * kMaxArmDof));
    while (rec.q_meas.size() < rec.z.size() * kMaxArmDof) {
      rec.q_meas.insert(rec.q_meas.end(), ex.final_state.q.begin(), ex.final_state.q.end());
    }
    rec.contacts = static_cast<std::size_t>(std::count(rec.z.begin(), rec.z.end(), 1));
    rec.contact = rec.contacts > 0;
    rec.resample = filter_step(filter, b, motion, it_rng.split(2), rec.moves_accepted);

    // After a touch the hand is withdrawn straight up before the next plan, so that the next
    // motion does not start in (or pressed against) the box: a start in contact would read as
    // "no contact" on every particle touching there, since a resting touch moves no torque.
    // The withdrawal is an executed motion like any other: the filter steps through it too.
    if (rec.contact && cfg.retreat_height > 0) {
      const JointState from = joint_state_of(robot.read_state());
      const std::optional<JointTrajectory> up = retreat_motion(
          model, *d, from.q, cfg.retreat_height, cfg.world.time.planning_dt,
          rec.plan.trajectory.finger_width, rng.split(RngPurpose::ik_restart).split(2000 + it));
      if (up) {
        const ExecutionResult rx = execute_trajectory(robot, *up, ec);
        settle(robot, settle_cycles);
        ExecutedMotion back = executed_motion(from, *up, rx, P);
        rec.retreat_contacts =
            static_cast<std::size_t>(std::count(back.z.begin(), back.z.end(), 1));
        rec.retreat = true;
        filter_step(filter, b, back, it_rng.split(3), rec.moves_accepted);
      }
    }
    grasp = grasp_estimate(b, object, cfg.grasp);
    rec.grasp_probability = grasp.probability;
    rec.spread = weighted_spread(b);
    rec.ess = b.effective_sample_size();
    rec.h_w = kernels::weight_entropy(b.log_w);
    rec.h_omega = density_term(b, pc.gain.rho, pc.gain.yaw_scale);
    rec.belief = b;
    res.iterations = it;
    if (on_iteration) on_iteration(rec);
  }
  res.grasp_probability = grasp.probability;
  res.confident = grasp.probability >= cfg.grasp_threshold;

  // The open-loop grasp on the estimate.
  res.estimate = grasp.pose;
  if (!grasping) return res;  // localisation only: no grasp, no success
  res.grasp_end = execute_grasp(model, robot, res.estimate, cfg, rng, *d);
  res.success = !res.grasp_end.ik_failed && judge && judge();
  return res;
}

}  // namespace tbe
