// The per-iteration record of a simulated episode as JSON: one line of `tbe_sim --log`, and the
// record `import tbe` hands to an episode's callback (the same fields, one source).
#pragma once

#include <array>
#include <vector>

#include <nlohmann/json.hpp>

#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/task/episode.hpp"

namespace tbe {

// Forward kinematics of the tcp for the log's paths.
class TcpPath {
 public:
  explicit TcpPath(const PandaScene& scene);

  // tcp positions (m) of the rows of q (n x 7), every `stride`-th row and the last.
  nlohmann::json of(const std::vector<double>& q, std::size_t stride);

 private:
  const PandaScene& scene_;
  DataPtr d_;
};

// The belief as rows x y z yaw weight.
nlohmann::json belief_json(const Belief& b);

// One iteration: the plan (candidates, gain curves, chosen trajectory), the motion and its
// readings, the filter's outcome, the belief after it, and the true box at the episode's start
// (`truth`) and now. No timings: a seed's log is the same at any thread count.
nlohmann::json iteration_json(const IterationRecord& r, const Pose& truth,
                              const std::array<double, 3>& half, double grasp_threshold,
                              TcpPath& fk);

}  // namespace tbe
