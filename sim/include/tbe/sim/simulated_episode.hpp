// One blind-grasp episode against the simulated Panda: the driver of `tbe_sim` and of the
// Table I experiment, on the true box pose its caller gives (random_true_pose draws one from a
// seed as the experiments do).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "tbe/engine/task/config.hpp"
#include "tbe/engine/task/episode.hpp"
#include "tbe/sim/simulated_config.hpp"
#include "tbe/sim/simulated_panda.hpp"

namespace tbe {

// The true box pose for a run, drawn from rng.split(RngPurpose::true_pose) as cfg.scenario says:
// nominal_uniform, the scene's nominal pose shifted by up to +-3 cm in x and y and turned by up
// to +-0.3 rad, uniformly; mixture, one draw of the scenario's prior (scenario_prior with
// cfg.sigma_pos and cfg.sigma_yaw); mode_centre, the centre of a mode drawn by weight.
Pose random_true_pose(const PandaScene& scene, const EpisodeConfig& cfg, const Rng& rng);

// The truth world's state sampled every `every_cycles` 1 ms control cycles, for replaying an
// episode (tbe_sim render). Each sample is kTraceWidth numbers: t (s since the robot's reset, at
// the end of the cycle), the arm's joint positions q1..q7 (rad), the two finger joints (m), and
// the box pose x y z (m) qw qx qy qz.
struct TruthTrace {
  static constexpr std::size_t kTraceWidth = 17;
  std::size_t every_cycles = 20;  // > 0
  std::vector<double> rows;       // (samples x kTraceWidth), appended to; the caller may clear it
};

// Places the box at `true_pose`, the arm at home, and runs the episode; success
// is judged on the ground truth (the box lifted by grasp.min_rise and held). With a `trace`, every
// trace->every_cycles-th cycle of the truth world is appended to trace->rows (recording changes
// nothing in the episode); on_iteration runs after its iteration's last cycle, so a callback that
// takes and clears the rows gets each iteration's motion, and the rows left at the end are the
// final grasp and lift.
EpisodeResult run_simulated_episode(const PandaScene& scene, const SimulatedEpisodeConfig& cfg,
                                    const Pose& true_pose, const Rng& rng, int threads,
                                    const IterationCallback& on_iteration = {},
                                    TruthTrace* trace = nullptr);

// One open-loop grasp (execute_grasp) against the simulated Panda with the box off the grasp's
// target, for calibrating grasp_succeeds_on (tbe_sim experiment grasp-tolerance). The grasp is
// planned on the scene's nominal box pose; the true box lies `along` its long side and `across`
// it from there (m) and is turned by `yaw` (rad). The arm starts at home; the truth world's
// sensor noise comes from rng.split(RngPurpose::sensor_noise).
struct GraspTrial {
  double along = 0, across = 0, yaw = 0;  // where the box is, relative to the grasp's target
  bool lifted = false;                    // the box rose by grasp.min_rise and was held
  bool predicted = false;                 // grasp_succeeds_on(target, box)
  GraspOutcome grasp_end;                 // execute_grasp's answer
};
GraspTrial simulate_grasp_trial(const PandaScene& scene, const SimulatedEpisodeConfig& cfg,
                                double along, double across, double yaw, const Rng& rng);

}  // namespace tbe
