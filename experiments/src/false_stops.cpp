#include "tbe/experiments/false_stops.hpp"

#include <algorithm>
#include <cmath>

#include "tbe/engine/planning/candidates.hpp"
#include "tbe/engine/task/scenario.hpp"
#include "tbe/sim/simulated_panda.hpp"

namespace tbe {
namespace {

// Forwards everything to the simulated Panda and keeps the peak and the mean square of the
// contact statistic over the fresh states it delivers (each cycle's state once).
class PeakBackend final : public RobotBackend {
 public:
  explicit PeakBackend(SimulatedPanda& panda) : panda_(panda) {}
  [[nodiscard]] RobotState read_state() override {
    RobotState s = panda_.read_state();
    if (s.fresh && (states_ == 0 || s.cycle != last_cycle_)) {
      last_cycle_ = s.cycle;
      ++states_;
      const double c = contact_torque_norm(s);
      peak_contact_ = std::max(peak_contact_, c);
      sum_sq_ += c * c;
    }
    return s;
  }
  void write_command(const JointImpedanceCommand& command) override {
    panda_.write_command(command);
  }
  CycleReport advance() override { return panda_.advance(); }
  [[nodiscard]] double cycle_period() const override { return panda_.cycle_period(); }
  [[nodiscard]] const PandaLimits& limits() const override { return panda_.limits(); }

  [[nodiscard]] double peak_contact() const { return peak_contact_; }
  // Per joint of 1-5: ||tau_ext[1-5]||^2 / 5 averaged over the states.
  [[nodiscard]] double rms() const {
    return states_ == 0 ? 0.0 : std::sqrt(sum_sq_ / (5.0 * static_cast<double>(states_)));
  }

 private:
  SimulatedPanda& panda_;
  std::uint64_t last_cycle_ = 0;
  std::size_t states_ = 0;
  double peak_contact_ = 0;
  double sum_sq_ = 0;
};

}  // namespace

std::vector<JointTrajectory> free_motion_candidates(const PandaScene& scene,
                                                    const SimulatedEpisodeConfig& cfg,
                                                    std::size_t plan, const Rng& rng) {
  const EpisodeConfig& e = cfg.episode;
  const PandaScene model = with_timestep(scene, e.world.time.planning_dt);
  const PriorConfig prior = scenario_prior(scene, e.scenario, e.prior, e.sigma_pos, e.sigma_yaw);
  const Rng plan_rng = rng.split(plan);
  const Belief b = sample_prior(prior, e.particles, plan_rng.split(RngPurpose::prior));
  CandidateConfig cc = e.planner.candidates;
  cc.timing.dt = model.model->opt.timestep;  // as the planner samples them
  const CandidateSet set = sample_candidates(model, b, home_state(scene).q, cc, plan_rng);
  std::vector<JointTrajectory> out;
  out.reserve(set.candidates.size());
  for (const Candidate& c : set.candidates) out.push_back(c.trajectory);
  return out;
}

FreeMotionTrial run_free_motion(const PandaScene& scene, const SimulatedEpisodeConfig& cfg,
                                const JointTrajectory& traj, std::size_t motion, const Rng& rng,
                                double stop_force) {
  FreeMotionTrial t;
  t.motion = motion;
  t.duration_s = traj.duration();
  SimulatedPanda panda(scene.model, cfg.robot, rng.split(1000000 + motion), scene.path.string(),
                       scene.index.object.selection(), scene.index.robot);
  Pose away = nominal_box_pose(scene);
  away.pos[0] += 3.0;  // on the table, 3 m beyond reach
  panda.reset(away, home_state(scene).q);
  PeakBackend peaks(panda);
  ControlLoop loop(peaks, cfg.episode.loop, cfg.episode.world);
  loop.set_early_stop_force(stop_force);
  ExecutionConfig ec;
  ec.measurement_period = cfg.episode.world.time.measurement_period;
  ec.contact_threshold = cfg.episode.contact_threshold;
  ec.sensing_joints = scene.index.robot.sensing_joints;
  ec.aggregation = ContactAggregation::any;  // as the episode reads contacts
  const ExecutionResult ex = execute_trajectory(loop, traj, ec);
  t.end = ex.outcome.reason;
  t.cycles = ex.outcome.cycles;
  t.peak_force = ex.outcome.max_force;
  t.peak_contact = peaks.peak_contact();
  t.rms_tau_ext = peaks.rms();
  t.readings = ex.measurements();
  t.contact_readings = static_cast<std::size_t>(std::count(ex.z.begin(), ex.z.end(), 1));
  return t;
}

std::size_t count_false_stops(const std::vector<FreeMotionTrial>& trials, double force) {
  return static_cast<std::size_t>(std::count_if(
      trials.begin(), trials.end(),
      [force](const FreeMotionTrial& t) { return !t.missing && t.peak_force > force; }));
}

}  // namespace tbe
