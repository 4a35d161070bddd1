#include "main_job.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "output_files.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/task/episode.hpp"
#include "tbe/engine/task/grasp.hpp"
#include "tbe/experiments/episode_log.hpp"
#include "tbe/sim/simulated_episode.hpp"

namespace tbe::cli {

int run_main_job(const MainOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto path =
      o.scene.empty() ? default_scene_dir() / "panda_box.xml" : std::filesystem::path(o.scene);
  note_input(path);
  if (!o.knobs->config_file().empty()) note_input(o.knobs->config_file());
  if (!o.log.empty()) check_output_file(o.log);
  SimulatedEpisodeConfig sim = o.knobs->config();
  const PandaScene scene = PandaScene::load(path, sim.episode.object, sim.episode.robot);
  check_box_size_error(sim.robot.truth, scene.index.object, o.knobs->config_file());
  const EpisodeConfig& cfg = sim.episode;
  check_graspable(*scene.index.object.shape, scene.index.object.nominal, cfg.grasp);
  const std::string method(to_string(cfg.planner.method));
  const std::string rollout(to_string(cfg.planner.rollout));
  // What the text calls the object: its body's name (the box scene's "box"), else "object".
  const std::string object =
      scene.index.object.body_name.empty() ? "object" : scene.index.object.body_name;

  // experiment grasp runs episode e from Rng(seed).split(e).
  const Rng rng =
      o.episode >= 0 ? Rng(o.seed).split(static_cast<std::uint64_t>(o.episode)) : Rng(o.seed);
  const Pose true_pose = random_true_pose(scene, cfg, rng);

  // The log (tbe::EpisodeLog): one line per iteration, written as it finishes, then the grasp.
  // Opened after every input is checked, so that a bad one leaves an earlier log as it was.
  std::optional<EpisodeLog> log_lines;
  std::optional<LineFile> log;
  if (!o.log.empty()) {
    log_lines.emplace(scene, true_pose, cfg);
    log.emplace(o.log);
  }
  if (!o.json) {
    fmt::print("tbe_sim: {} particles, {} candidates, method {}, rollout {}, seed {}\n",
               cfg.particles, cfg.planner.candidates.count, method, rollout, o.seed);
    fmt::print("true {}: x {:.3f} y {:.3f} yaw {:.3f}\n", object, true_pose.pos[0],
               true_pose.pos[1], yaw_of(true_pose.quat));
    fmt::print("{:>4} {:>10} {:>9} {:>8} {:>8} {:>9} {:>8}\n", "iter", "latency_s", "gain",
               "contact", "P_grasp", "spread_m", "motion");
  }
  const auto on_iteration = [&](const IterationRecord& r) {
    if (!o.json) {
      fmt::print("{:>4} {:>10.3f} {:>9.4f} {:>8} {:>8.3f} {:>9.4f} {:>8}\n", r.iteration,
                 r.planning_latency_s, r.expected_gain, r.contact ? "yes" : "no",
                 r.grasp_probability, r.spread, to_string(r.motion_end));
      std::fflush(stdout);
    }
    if (log) log->write_line(log_lines->iteration(r).dump());
  };
  const EpisodeResult res =
      run_simulated_episode(scene, sim, true_pose, rng, o.threads, on_iteration,
                            log_lines ? &log_lines->trace() : nullptr);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (log) {
    log->write_line(log_lines->grasp(res).dump());
    log->close();
  }
  if (o.json) {
    const nlohmann::json out = {{"success", res.success},
                                {"iterations", res.iterations},
                                {"grasp_probability", res.grasp_probability},
                                {"planning_latency_s", res.planning_latency_s},
                                {"wall_s", wall},
                                {"method", method},
                                {"rollout", rollout},
                                {"seed", o.seed},
                                {"particles", cfg.particles},
                                {"candidates", cfg.planner.candidates.count},
                                {"threads", o.threads}};
    fmt::print("{}\n", out.dump());
  } else {
    // The error is against where the object was when the grasp started (it may have been
    // pushed).
    const Pose& truth = res.true_pose_at_grasp.value_or(true_pose);
    const double ex = res.estimate.pos[0] - truth.pos[0];
    const double ey = res.estimate.pos[1] - truth.pos[1];
    fmt::print("{} at grasp: x {:.3f} y {:.3f} yaw {:.3f}\n", object, truth.pos[0], truth.pos[1],
               yaw_of(truth.quat));
    if (cfg.grasp.mode == GraspMode::none) {
      fmt::print(
          "estimate x {:.3f} y {:.3f} yaw {:.3f} (error {:.1f} mm): no grasp (grasp: none)\n",
          res.estimate.pos[0], res.estimate.pos[1], yaw_of(res.estimate.quat),
          1000 * std::hypot(ex, ey));
    } else {
      fmt::print("grasp at x {:.3f} y {:.3f} yaw {:.3f} (error {:.1f} mm): {} [{}]\n",
                 res.estimate.pos[0], res.estimate.pos[1], yaw_of(res.estimate.quat),
                 1000 * std::hypot(ex, ey), res.success ? "lifted" : "failed",
                 to_string(res.grasp_end));
    }
    fmt::print("summary: success {}, {} iterations, P(grasp) {:.3f}, wall {:.1f} s\n",
               res.success ? "yes" : "no", res.iterations, res.grasp_probability, wall);
  }
  return res.success ? 0 : 1;
}

}  // namespace tbe::cli
