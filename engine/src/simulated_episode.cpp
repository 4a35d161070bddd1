#include "tbe/engine/simulated_episode.hpp"

namespace tbe {

Pose random_true_pose(const PandaScene& scene, const Rng& rng) {
  Rng truth = rng.split(RngPurpose::true_pose);
  Pose p = nominal_box_pose(scene);
  p.pos[0] += truth.uniform(-0.03, 0.03);
  p.pos[1] += truth.uniform(-0.03, 0.03);
  p.quat = with_yaw(truth.uniform(-0.3, 0.3), p.quat);
  return p;
}

EpisodeResult run_simulated_episode(const PandaScene& scene, const SimulatedEpisodeConfig& cfg,
                                    const Rng& rng, int threads,
                                    const IterationCallback& on_iteration) {
  const Pose true_pose = random_true_pose(scene, rng);
  SimulatedPanda panda(scene.model, cfg.robot, rng.split(RngPurpose::sensor_noise),
                       scene.path.string());
  panda.reset(true_pose, home_state(scene).q);
  ControlLoop loop(panda, cfg.episode.loop);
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

}  // namespace tbe
