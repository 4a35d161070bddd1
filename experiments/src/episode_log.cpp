#include "tbe/experiments/episode_log.hpp"

#include <algorithm>
#include <string>

#include "tbe/engine/kinematics/inverse_kinematics.hpp"

namespace tbe {

TcpPath::TcpPath(const PandaScene& scene) : scene_(scene), d_(make_data(*scene.model)) {}

nlohmann::json TcpPath::of(const std::vector<double>& q, std::size_t stride) {
  nlohmann::json path = nlohmann::json::array();
  const std::size_t n = q.size() / kArmDof;
  for (std::size_t k = 0; k < n; ++k) {
    if (k % stride != 0 && k + 1 != n) continue;
    ArmConfig a{};
    std::copy_n(q.begin() + static_cast<long>(k * kArmDof), kArmDof, a.begin());
    const TcpPose p = tcp_pose(*scene_.model, *d_, scene_.index, a);
    path.push_back({p.position[0], p.position[1], p.position[2]});
  }
  return path;
}

nlohmann::json belief_json(const Belief& b) {
  nlohmann::json ps = nlohmann::json::array();
  const auto w = b.weights();
  for (std::size_t i = 0; i < b.size(); ++i) {
    ps.push_back({b.x[i], b.y[i], b.z[i], b.yaw(i), w[i]});
  }
  return ps;  // rows: x y z yaw weight
}

nlohmann::json iteration_json(const IterationRecord& r, const Pose& truth,
                              const std::array<double, 3>& half, double grasp_threshold,
                              TcpPath& fk) {
  const std::optional<Pose>& now = r.true_box;
  nlohmann::json cands = nlohmann::json::array();
  for (std::size_t c = 0; c < r.plan.candidates.candidates.size(); ++c) {
    const auto& cd = r.plan.candidates.candidates[c];
    nlohmann::json j = {{"particle", cd.particle},
                        {"target", cd.target},
                        {"yaw", cd.yaw},
                        {"tcp_path", fk.of(cd.trajectory.q, 10)}};
    if (c < r.plan.gains.size()) {
      j["expected_gain"] = r.plan.gains[c].best_gain;
      j["gain_curve"] = r.plan.gains[c].gain;
      j["expected_hw"] = r.plan.gains[c].expected_hw;
      j["h_omega"] = r.plan.gains[c].h_omega;
    }
    cands.push_back(j);
  }
  // No timings: the log of a seed is the same, byte for byte, at any thread count.
  return {{"iteration", r.iteration},
          {"chosen", r.chosen},
          {"prune_step", r.prune_step},
          {"expected_gain", r.expected_gain},
          {"chosen_trajectory", {{"dt", r.plan.trajectory.dt}, {"q", r.plan.trajectory.q}}},
          {"executed_steps", r.executed_steps},
          {"motion_end", std::string(to_string(r.motion_end))},
          {"z", r.z},
          {"contact", r.contact},
          {"grasp_probability", r.grasp_probability},
          {"grasp_threshold", grasp_threshold},
          {"spread", r.spread},
          {"ess", r.ess},
          {"resample", std::string(to_string(r.resample))},
          {"moves_accepted", r.moves_accepted},
          {"retreat", r.retreat},
          {"retreat_contacts", r.retreat_contacts},
          {"h_w", r.h_w},
          {"h_omega", r.h_omega},
          {"executed_tcp_path", fk.of(r.q_meas, 1)},  // at the measurements, from measured q
          // Simulation only: the box's pose at the start and after this iteration.
          {"true_box", {truth.pos[0], truth.pos[1], yaw_of(truth.quat)}},
          {"true_box_now", now ? nlohmann::json{now->pos[0], now->pos[1], yaw_of(now->quat)}
                               : nlohmann::json(nullptr)},
          {"box_half_size", half},
          {"candidates", cands},
          {"belief", belief_json(r.belief)}};
}

}  // namespace tbe
