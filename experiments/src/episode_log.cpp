#include "tbe/experiments/episode_log.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <utility>

#include "tbe/engine/core/object_geometry.hpp"
#include "tbe/engine/kinematics/inverse_kinematics.hpp"

namespace tbe {

nlohmann::json belief_json(const Belief& b) {
  nlohmann::json ps = nlohmann::json::array();
  const auto w = b.weights();
  for (std::size_t i = 0; i < b.size(); ++i) {
    ps.push_back({b.x[i], b.y[i], b.z[i], b.yaw(i), w[i]});
  }
  return ps;  // rows: x y z yaw weight
}

namespace {

// The scene's object as the log names it: its body, its collision geoms (name and MuJoCo type)
// and the plane it rests on.
nlohmann::json object_json(const mjModel& m, const SceneObject& o) {
  nlohmann::json geoms = nlohmann::json::array();
  for (std::size_t i = 0; i < o.geoms.size(); ++i) {
    const char* type = "?";
    switch (m.geom_type[o.geoms[i]]) {
      case mjGEOM_BOX:
        type = "box";
        break;
      case mjGEOM_SPHERE:
        type = "sphere";
        break;
      case mjGEOM_CAPSULE:
        type = "capsule";
        break;
      case mjGEOM_CYLINDER:
        type = "cylinder";
        break;
      case mjGEOM_ELLIPSOID:
        type = "ellipsoid";
        break;
      case mjGEOM_MESH:
        type = "mesh";
        break;
      default:
        break;
    }
    geoms.push_back({{"name", o.geom_names[i]}, {"type", type}});
  }
  // The outline the 2D pictures draw: the footprint in the body's planar frame.
  nlohmann::json outline = nlohmann::json::array();
  for (const Point2& p : planar_footprint(*o.shape, o.nominal.quat)) outline.push_back(p);
  return {
      {"body", o.body_name}, {"geoms", geoms}, {"support", o.support_name}, {"footprint", outline}};
}

// The robot as the log names it: its description (the config's robot: section, every key).
nlohmann::json robot_json(const RobotDescription& r) {
  nlohmann::json j;
  for (const auto& k : kRobotNamesKeys) j[k.key] = r.*k.field;
  for (const auto& k : kRobotNameKeys) j[k.key] = r.*k.field;
  j[kRobotSensingKey] = r.sensing_joints;
  for (const auto& k : kRobotNumbersKeys) j[k.key] = r.*k.field;
  return j;
}

}  // namespace

EpisodeLog::EpisodeLog(const PandaScene& scene, const Pose& truth, const EpisodeConfig& cfg)
    : scene_(scene),
      truth_(truth),
      grasp_threshold_(cfg.grasp_threshold),
      candidate_family_(to_string(cfg.planner.candidates.family)),
      measurement_period_(cfg.world.time.measurement_period),
      scene_id_(
          {{"file",
            std::filesystem::weakly_canonical(std::filesystem::absolute(scene.path)).string()},
           {"fingerprint", scene_fingerprint(*scene.model)},
           {"object", object_json(*scene.model, scene.index.object)},
           {"robot", robot_json(scene.index.robot)}}),
      d_(make_data(*scene.model, "EpisodeLog")) {
  trace_.every_cycles = 20;  // 50 Hz
}

nlohmann::json EpisodeLog::tcp_path(const std::vector<double>& q, std::size_t stride) {
  nlohmann::json path = nlohmann::json::array();
  const std::size_t n = q.size() / kMaxArmDof;
  for (std::size_t k = 0; k < n; ++k) {
    if (k % stride != 0 && k + 1 != n) continue;
    ArmConfig a{};
    std::copy_n(q.begin() + static_cast<long>(k * kMaxArmDof), kMaxArmDof, a.begin());
    const TcpPose p = tcp_pose(*scene_.model, *d_, scene_.index, a);
    path.push_back({p.position[0], p.position[1], p.position[2]});
  }
  return path;
}

// The truth world's samples since the last call (TruthTrace rows), rounded to 1e-6 (s, rad, m).
nlohmann::json EpisodeLog::take_replay() {
  nlohmann::json rows = nlohmann::json::array();
  const std::size_t w = TruthTrace::kTraceWidth;
  for (std::size_t i = 0; i + w <= trace_.rows.size(); i += w) {
    nlohmann::json row = nlohmann::json::array();
    for (std::size_t k = 0; k < w; ++k) row.push_back(std::round(trace_.rows[i + k] * 1e6) / 1e6);
    rows.push_back(std::move(row));
  }
  trace_.rows.clear();
  return {{"every_s", 0.001 * static_cast<double>(trace_.every_cycles)},
          {"columns", "t q1 q2 q3 q4 q5 q6 q7 finger1 finger2 box_x box_y box_z qw qx qy qz"},
          {"rows", std::move(rows)}};
}

nlohmann::json EpisodeLog::iteration(const IterationRecord& r) {
  const std::optional<Pose>& now = r.true_box;
  nlohmann::json cands = nlohmann::json::array();
  for (std::size_t c = 0; c < r.plan.candidates.candidates.size(); ++c) {
    const auto& cd = r.plan.candidates.candidates[c];
    nlohmann::json j = {{"particle", cd.particle},
                        {"target", cd.target},
                        {"yaw", cd.yaw},
                        {"tcp_path", tcp_path(cd.trajectory.q, 10)}};
    if (c < r.plan.gains.size()) {
      j["expected_gain"] = r.plan.gains[c].best_gain;
      j["gain_curve"] = r.plan.gains[c].gain;
      j["expected_hw"] = r.plan.gains[c].expected_hw;
      j["h_omega"] = r.plan.gains[c].h_omega;
    }
    // With a screen (PlannerConfig::screen_particles) or a planning budget: a candidate not
    // predicted exactly has the screen's gains.
    if (c < r.plan.screened_out.size()) j["screened_out"] = r.plan.screened_out[c] != 0;
    cands.push_back(j);
  }
  nlohmann::json line = {
      {"iteration", r.iteration},
      {"chosen", r.chosen},
      {"prune_step", r.prune_step},
      {"expected_gain", r.expected_gain},
      {"chosen_trajectory", {{"dt", r.plan.trajectory.dt}, {"q", r.plan.trajectory.q}}},
      {"executed_steps", r.executed_steps},
      {"motion_end", std::string(to_string(r.motion_end))},
      {"z", r.z},
      {"contact", r.contact},
      {"grasp_probability", r.grasp_probability},
      {"grasp_threshold", grasp_threshold_},
      {"candidate_family", candidate_family_},
      {"spread", r.spread},
      {"ess", r.ess},
      {"resample", std::string(to_string(r.resample))},
      {"moves_accepted", r.moves_accepted},
      {"retreat", r.retreat},
      {"retreat_contacts", r.retreat_contacts},
      {"h_w", r.h_w},
      {"h_omega", r.h_omega},
      {"executed_tcp_path", tcp_path(r.q_meas, 1)},  // at the measurements, from measured q
      // Simulation only: the box's pose at the start and after this iteration.
      {"true_box", {truth_.pos[0], truth_.pos[1], yaw_of(truth_.quat)}},
      {"true_box_now",
       now ? nlohmann::json{now->pos[0], now->pos[1], yaw_of(now->quat)} : nlohmann::json(nullptr)},
      {"box_half_size", scene_.index.object.bound_half},
      {"candidates", cands},
      {"belief", belief_json(r.belief)},
      {"scene", scene_id_},
      {"measurement_period", measurement_period_},
      {"replay", take_replay()}};
  if (r.iteration == 1) line["initial_belief"] = belief_json(r.belief_before);
  // A budgeted plan (planning_budget_s, planning_budget_steps): how it ended.
  if (const PlanBudgetReport& pb = r.plan.budget; pb.end != PlanEnd::exact) {
    line["budget"] = {{"end", std::string(to_string(pb.end))},
                      {"cut", pb.cut()},
                      {"refined", pb.refined},
                      {"screened", pb.screened},
                      {"unranked", pb.unranked},
                      {"work_steps", pb.work}};
  }
  return line;
}

nlohmann::json EpisodeLog::grasp(const EpisodeResult& res) {
  const Pose& e = res.estimate;
  return {{"grasp",
           {{"estimate", {e.pos[0], e.pos[1], yaw_of(e.quat)}},
            {"end", std::string(to_string(res.grasp_end))},
            {"lifted", res.success},
            {"replay", take_replay()}}},
          {"scene", scene_id_}};
}

}  // namespace tbe
