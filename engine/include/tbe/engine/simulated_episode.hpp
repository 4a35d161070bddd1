// One blind-grasp episode against the simulated Panda: the driver of `tbe_sim` and of the
// Table I experiment. The true box pose is drawn from the seed around the scene's nominal pose.
#pragma once

#include "tbe/engine/episode.hpp"
#include "tbe/engine/simulated_panda.hpp"

namespace tbe {

// The true box pose for a run: the scene's nominal pose shifted by up to +-3 cm in x and y and
// turned by up to +-0.3 rad, uniformly, from rng.split(RngPurpose::true_pose).
Pose random_true_pose(const PandaScene& scene, const Rng& rng);

struct SimulatedEpisodeConfig {
  EpisodeConfig episode{};
  SimulatedPandaConfig robot{};
};

// Places the box at random_true_pose(scene, rng), the arm at home, and runs the episode; success
// is judged on the ground truth (the box lifted by grasp.min_rise and held).
EpisodeResult run_simulated_episode(const PandaScene& scene, const SimulatedEpisodeConfig& cfg,
                                    const Rng& rng, int threads,
                                    const IterationCallback& on_iteration = {});

}  // namespace tbe
