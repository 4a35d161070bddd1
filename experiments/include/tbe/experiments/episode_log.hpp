// The JSONL log of a simulated episode: what `tbe_sim --log` writes, line by line as the episode
// runs, and the records `import tbe` hands to an episode's callback (the same lines, one source).
//
// One JSON object per localising iteration: the plan (candidates and their family, gain curves,
// chosen trajectory), the motion and its readings, the filter's outcome, the belief after it, the
// true box, and what `tbe_sim render` replays: the scene's identity ("scene": file, fingerprint
// and "object": its body, its collision geoms {name, type} and the support plane; a name is ""
// where the scene gives none; "robot": its description, every key of the config's robot:
// section), the measurement period and "replay", the truth world sampled during
// the iteration. The first iteration's line also holds "initial_belief" (the prior). After the last
// iteration one more line holds "grasp" (the estimate, how the grasp ended, whether the box was
// lifted, and the grasp's own replay rows) and "scene", and no "iteration".
#pragma once

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/task/episode.hpp"
#include "tbe/sim/simulated_episode.hpp"

namespace tbe {

// The belief as rows x y z yaw weight.
nlohmann::json belief_json(const Belief& b);

// Builds the log's lines of one episode in `scene` whose box starts at `truth`. Not thread-safe;
// `scene` must outlive it.
class EpisodeLog {
 public:
  EpisodeLog(const PandaScene& scene, const Pose& truth, const EpisodeConfig& cfg);

  // The truth world's samples: hand it to run_simulated_episode, and each line replays the
  // motion sampled since the previous one (50 Hz).
  TruthTrace& trace() { return trace_; }

  // The line of iteration `r` (takes the trace's rows so far). No timings: a seed's log is the
  // same at any thread count.
  nlohmann::json iteration(const IterationRecord& r);

  // The last line: the grasp of `res` (takes the remaining rows).
  nlohmann::json grasp(const EpisodeResult& res);

 private:
  // tcp positions (m) of the rows of q (n x 7), every `stride`-th row and the last.
  nlohmann::json tcp_path(const std::vector<double>& q, std::size_t stride);
  nlohmann::json take_replay();

  const PandaScene& scene_;
  Pose truth_;
  double grasp_threshold_;
  std::string candidate_family_;  // "poke" | "paper"
  double measurement_period_;
  nlohmann::json scene_id_;
  DataPtr d_;  // forward kinematics of the tcp paths
  TruthTrace trace_;
};

}  // namespace tbe
