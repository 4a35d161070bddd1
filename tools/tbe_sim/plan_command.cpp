#include "plan_command.hpp"

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "errors.hpp"
#include "flags.hpp"
#include "knob_flags.hpp"
#include "tbe/engine/planning/planner.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/engine/task/scenario.hpp"

namespace tbe::cli {
namespace {

struct PlanOptions {
  std::string scene;
  std::unique_ptr<KnobFlags> knobs;  // --particles, --candidates, --rollout, --dt, --config
  int threads = 0;
  unsigned long long seed = 1;
  int repeat = 1;
  bool json = false;
};

void run_plan(const PlanOptions& o) {
  const auto path =
      o.scene.empty() ? default_scene_dir() / "panda_box.xml" : std::filesystem::path(o.scene);
  // The planner's keys from --config (an early-stop force, a screen, ...); the flags given win.
  const EpisodeConfig ec = o.knobs->config().episode;
  const PandaScene world = PandaScene::load(path, ec.object, ec.robot);
  const PandaScene scene = with_timestep(world, ec.world.time.planning_dt);
  PlannerConfig cfg = ec.planner;
  const std::size_t particles = ec.particles;
  const auto& half = scene.index.object.bound_half;
  cfg.gain.yaw_scale = std::max({half[0], half[1], half[2]});
  RolloutPool pool(scene.model, o.threads);
  Planner planner(scene, pool, cfg, ec.world);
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
    if (res.budget.end != PlanEnd::exact) {
      out["budget"] = {{"end", std::string(to_string(res.budget.end))},
                       {"cut", res.budget.cut()},
                       {"refined", res.budget.refined},
                       {"screened", res.budget.screened},
                       {"unranked", res.budget.unranked},
                       {"work_steps", res.budget.work}};
    }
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
  if (res.budget.end != PlanEnd::exact) {
    fmt::print(
        "budget: ended {}, {} candidates refined, {} screened only, {} unranked, "
        "work {:.0f} steps\n",
        to_string(res.budget.end), res.budget.refined, res.budget.screened, res.budget.unranked,
        res.budget.work);
  }
}

}  // namespace

CLI::App* add_plan_command(CLI::App& app) {
  auto o = std::make_shared<PlanOptions>();
  CLI::App* cmd = app.add_subcommand("plan", "one planning iteration from the prior (for timing)");
  cmd->add_option("--scene", o->scene, "MJCF scene (default: scenes/panda_box.xml)");
  o->knobs =
      std::make_unique<KnobFlags>(*cmd, std::vector<std::pair<std::string_view, std::string>>{
                                            {"particles", ""},
                                            {"candidates", ""},
                                            {"rollout", ""},
                                            {"planning_dt", "--dt"},
                                            {"planning_budget_s", "--planning-budget"}});
  cmd->add_option("--threads", o->threads, "worker threads (0: all cores)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--seed", o->seed, "random seed")->check(seed_check());
  cmd->add_option("--repeat", o->repeat, "planning iterations to time")->check(CLI::Range(1, 1000));
  cmd->add_flag("--json", o->json, "print one JSON object");
  cmd->callback([o] { run_plan(*o); });
  return cmd;
}

}  // namespace tbe::cli
