// One planning iteration from a host program: load the default scene, make the paper's bimodal
// belief about the box, plan with the information-gain planner in the host's own TBB arena, and
// print the chosen candidate.  Usage: plan_once [SCENE.xml]
#include <cstdio>
#include <exception>

#include <oneapi/tbb/task_arena.h>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/planning/planner.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"
#include "tbe/engine/task/scenario.hpp"

int main(int argc, char** argv) {
  try {
    const tbe::PandaScene scene =
        tbe::PandaScene::load(argc > 1 ? argv[1] : tbe::default_scene_dir() / "panda_box.xml");
    // The planner predicts with a coarser copy of the world (4 ms steps).
    const tbe::PandaScene model = tbe::with_timestep(scene, 0.004);

    // The host owns the threads: the pool runs its rollouts inside this arena.
    tbb::task_arena arena(2);
    tbe::RolloutPool pool(model.model, arena);

    tbe::PlannerConfig cfg;
    cfg.candidates.count = 10;
    cfg.gain.yaw_scale = 0.05;  // m per rad: half the box's longest side
    tbe::Planner planner(model, pool, cfg);

    const tbe::Rng rng(7);
    const tbe::Belief belief = tbe::sample_prior(tbe::bimodal_prior(tbe::nominal_box_pose(scene)),
                                                 50, rng.split(tbe::RngPurpose::prior));
    const tbe::PlanResult plan = planner.plan(belief, tbe::home_state(scene), rng.split(1));

    const auto& c = plan.candidates.candidates[plan.chosen];
    std::printf(
        "chosen candidate %zu of %zu: target (%.3f, %.3f, %.3f) m, expected gain %.4f, "
        "pruned at step %zu (%zu trajectory samples)\n",
        plan.chosen, plan.candidates.candidates.size(), c.target[0], c.target[1], c.target[2],
        plan.expected_gain(), plan.prune_step, plan.trajectory.steps());
    return 0;
  } catch (const tbe::Error& e) {
    std::fprintf(stderr, "plan_once: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "plan_once: %s\n", e.what());
    return 3;
  }
}
