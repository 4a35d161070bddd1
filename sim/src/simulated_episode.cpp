#include "tbe/sim/simulated_episode.hpp"

#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>

#include "tbe/engine/core/errors.hpp"

namespace tbe {
namespace {

// Forwards everything to the simulated Panda and samples its truth world after every
// trace.every_cycles-th cycle.
class TracingBackend final : public RobotBackend {
 public:
  TracingBackend(SimulatedPanda& panda, TruthTrace& trace) : panda_(panda), trace_(trace) {
    if (trace.every_cycles == 0) throw InputError("TruthTrace: every_cycles must be > 0");
  }
  [[nodiscard]] RobotState read_state() override { return panda_.read_state(); }
  void write_command(const JointImpedanceCommand& command) override {
    panda_.write_command(command);
  }
  CycleReport advance() override {
    const CycleReport r = panda_.advance();
    if (++cycles_ % trace_.every_cycles == 0) sample();
    return r;
  }
  [[nodiscard]] double cycle_period() const override { return panda_.cycle_period(); }
  [[nodiscard]] const PandaLimits& limits() const override { return panda_.limits(); }

 private:
  void sample() {
    const mjData& d = panda_.truth_data();
    const PandaIndex& ix = panda_.index();
    trace_.rows.push_back(d.time);
    for (const int a : ix.arm_qpos) trace_.rows.push_back(a >= 0 ? d.qpos[a] : 0.0);
    for (const int f : ix.finger_qpos) trace_.rows.push_back(d.qpos[f]);
    for (int k = 0; k < 7; ++k) trace_.rows.push_back(d.qpos[ix.object.qpos + k]);
  }

  SimulatedPanda& panda_;
  TruthTrace& trace_;
  std::uint64_t cycles_ = 0;
};
static_assert(TruthTrace::kTraceWidth == 1 + kMaxArmDof + 2 + 7);

}  // namespace

Pose random_true_pose(const PandaScene& scene, const EpisodeConfig& cfg, const Rng& rng) {
  Rng truth = rng.split(RngPurpose::true_pose);
  const ScenarioConfig& s = cfg.scenario;
  if (s.truth != TruthDraw::nominal_uniform) {
    PriorConfig prior = scenario_prior(scene, s, cfg.prior, cfg.sigma_pos, cfg.sigma_yaw);
    if (s.truth == TruthDraw::mode_centre) prior.sigma_pos = prior.sigma_yaw = 0;
    return sample_prior(prior, 1, truth).pose(0);
  }
  Pose p = nominal_box_pose(scene);
  p.pos[0] += truth.uniform(-0.03, 0.03);
  p.pos[1] += truth.uniform(-0.03, 0.03);
  p.quat = with_yaw(truth.uniform(-0.3, 0.3), p.quat);
  return p;
}

EpisodeResult run_simulated_episode(const PandaScene& scene, const SimulatedEpisodeConfig& cfg,
                                    const Pose& true_pose, const Rng& rng, int threads,
                                    const IterationCallback& on_iteration, TruthTrace* trace) {
  SimulatedPanda panda(scene.model, cfg.robot, rng.split(RngPurpose::sensor_noise),
                       scene.path.string(), scene.index.object.selection(), scene.index.robot);
  panda.reset(true_pose, home_state(scene).q);
  std::optional<TracingBackend> tracing;
  if (trace != nullptr) tracing.emplace(panda, *trace);
  ControlLoop loop(tracing ? static_cast<RobotBackend&>(*tracing) : panda, cfg.episode.loop,
                   cfg.episode.world);
  Pose before_grasp = true_pose;  // where the box is when the grasp starts
  EpisodeResult res = run_episode(
      scene, loop, true_pose, cfg.episode, rng.split(RngPurpose::experiment), threads,
      [&] { return panda.box_lifted(cfg.episode.grasp.min_rise); },
      [&](const IterationRecord& r) {
        before_grasp = panda.true_box_pose();
        if (!on_iteration) return;
        IterationRecord with_truth = r;
        with_truth.true_box = before_grasp;
        on_iteration(with_truth);
      });
  res.true_pose_at_grasp = before_grasp;
  return res;
}

GraspTrial simulate_grasp_trial(const PandaScene& scene, const SimulatedEpisodeConfig& cfg,
                                double along, double across, double yaw, const Rng& rng) {
  if (!std::isfinite(along) || !std::isfinite(across) || !std::isfinite(yaw)) {
    throw InputError("simulate_grasp_trial: the offsets must be finite");
  }
  GraspTrial t;
  t.along = along;
  t.across = across;
  t.yaw = yaw;
  const Pose target = nominal_box_pose(scene);
  const double ye = yaw_of(target.quat);
  Pose box = target;
  box.pos[0] += std::cos(ye) * along - std::sin(ye) * across;
  box.pos[1] += std::sin(ye) * along + std::cos(ye) * across;
  box.quat = with_yaw(yaw, target.quat);  // turned by yaw about the vertical
  t.predicted = grasp_succeeds_on(target, box, *scene.index.object.shape, cfg.episode.grasp);

  SimulatedPanda panda(scene.model, cfg.robot, rng.split(RngPurpose::sensor_noise),
                       scene.path.string(), scene.index.object.selection(), scene.index.robot);
  panda.reset(box, home_state(scene).q);
  ControlLoop loop(panda, cfg.episode.loop, cfg.episode.world);
  const PandaScene model = with_timestep(scene, cfg.episode.world.time.planning_dt);
  const DataPtr d = make_data(*model.model, "simulate_grasp_trial");
  t.grasp_end = execute_grasp(model, loop, target, cfg.episode, rng, *d);
  t.lifted = panda.box_lifted(cfg.episode.grasp.min_rise);
  return t;
}

}  // namespace tbe
