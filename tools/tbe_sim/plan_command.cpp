#include "plan_command.hpp"

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "errors.hpp"
#include "flags.hpp"
#include "tbe/engine/planning/planner.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/engine/task/scenario.hpp"

namespace tbe::cli {
namespace {

struct PlanOptions {
  std::string scene;
  int particles = 100;
  int candidates = 20;
  std::string rollout = "lazy";
  int threads = 0;
  unsigned long long seed = 1;
  int repeat = 1;
  bool json = false;
  double dt = 0.004;
  std::string config;
  bool particles_given = false, candidates_given = false, rollout_given = false, dt_given = false;
};

void run_plan(const PlanOptions& o) {
  const auto path =
      o.scene.empty() ? default_scene_dir() / "panda_box.xml" : std::filesystem::path(o.scene);
  // The planner's keys from --config (an early-stop force, a screen, ...); the flags given win.
  const bool from_file = !o.config.empty();
  const EpisodeConfig ec = from_file ? load_simulated_config(o.config).episode : EpisodeConfig{};
  const PandaScene world = PandaScene::load(path);
  const PandaScene scene = with_timestep(world, from_file && !o.dt_given ? ec.planning_dt : o.dt);
  PlannerConfig cfg = from_file ? ec.planner : PlannerConfig{};
  const std::size_t particles =
      from_file && !o.particles_given ? ec.particles : static_cast<std::size_t>(o.particles);
  if (!from_file || o.candidates_given) {
    cfg.candidates.count = static_cast<std::size_t>(o.candidates);
  }
  if (!from_file || o.rollout_given) {
    cfg.rollout = o.rollout == "naive" ? RolloutMode::naive : RolloutMode::lazy;
  }
  const auto& half = scene.index.box_half_size;
  cfg.gain.yaw_scale = std::max({half[0], half[1], half[2]});
  RolloutPool pool(scene.model, o.threads);
  Planner planner(scene, pool, cfg);
  const Rng rng(o.seed);
  const Belief belief =
      sample_prior(bimodal_prior(nominal_box_pose(scene)), particles, rng.split(RngPurpose::prior));
  const JointState robot = home_state(scene);

  nlohmann::json latency = nlohmann::json::array();
  PlanResult res;
  for (int r = 0; r < o.repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    res = planner.plan(belief, robot, rng.split(0));
    latency.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  nlohmann::json screened = nlohmann::json::array();
  for (const std::uint8_t v : res.screened_out) screened.push_back(v != 0);
  nlohmann::json gains = nlohmann::json::array();
  for (const auto& g : res.gains) gains.push_back(g.best_gain);
  if (o.json) {
    nlohmann::json out = {{"latency_s", latency},
                          {"chosen", res.chosen},
                          {"prune_step", res.prune_step},
                          {"expected_gain", gains},
                          {"rollout", std::string(to_string(cfg.rollout))},
                          {"threads", static_cast<int>(pool.slots())},
                          {"particles", particles},
                          {"candidates", res.candidates.candidates.size()},
                          {"screened_out", screened},
                          {"full_rollouts", res.stats.full_rollouts},
                          {"full_physics_steps", res.stats.full_physics_steps},
                          {"invalid_rollouts", res.stats.invalid_rollouts}};
    fmt::print("{}\n", out.dump());
    return;
  }
  fmt::print("plan: {} rollouts, {} threads, {} particles, {} candidates ({} attempted)\n",
             to_string(cfg.rollout), pool.slots(), particles, res.candidates.candidates.size(),
             res.candidates.counts.attempted);
  for (std::size_t r = 0; r < latency.size(); ++r) {
    fmt::print("  repeat {}: {:.3f} s\n", r, latency[r].get<double>());
  }
  fmt::print("chosen candidate {} (expected gain {:.4f}), pruned at evaluation step {}\n",
             res.chosen, res.expected_gain(), res.prune_step);
  fmt::print("full-physics rollouts {} ({} steps), arm-only {}, invalid {}\n",
             res.stats.full_rollouts, res.stats.full_physics_steps, res.stats.arm_only_rollouts,
             res.stats.invalid_rollouts);
}

}  // namespace

CLI::App* add_plan_command(CLI::App& app) {
  auto o = std::make_shared<PlanOptions>();
  CLI::App* cmd = app.add_subcommand("plan", "one planning iteration from the prior (for timing)");
  cmd->add_option("--scene", o->scene, "MJCF scene (default: scenes/panda_box.xml)");
  auto* particles =
      cmd->add_option("--particles", o->particles, "N_p (100)")->check(CLI::Range(1, 100000));
  auto* candidates =
      cmd->add_option("--candidates", o->candidates, "N_cand (20)")->check(CLI::Range(1, 10000));
  auto* rollout = cmd->add_option("--rollout", o->rollout, "lazy or naive")
                      ->check(CLI::IsMember({"lazy", "naive"}));
  cmd->add_option("--threads", o->threads, "worker threads (0: all cores)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--seed", o->seed, "random seed")->check(seed_check());
  cmd->add_option("--repeat", o->repeat, "planning iterations to time")->check(CLI::Range(1, 1000));
  auto* dt = cmd->add_option("--dt", o->dt, "planning model's physics step, s (0.004)")
                 ->check(CLI::Range(1e-4, 0.02));
  cmd->add_option("--config", o->config,
                  "YAML episode parameters (tools/example_config.yaml): the planner's keys, "
                  "particles and planning_dt; --particles, --candidates, --rollout and --dt given "
                  "here override it");
  cmd->add_flag("--json", o->json, "print one JSON object");
  cmd->callback([o, particles, candidates, rollout, dt] {
    o->particles_given = particles->count() > 0;
    o->candidates_given = candidates->count() > 0;
    o->rollout_given = rollout->count() > 0;
    o->dt_given = dt->count() > 0;
    run_plan(*o);
  });
  return cmd;
}

}  // namespace tbe::cli
