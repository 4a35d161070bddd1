// Planning latency per iteration (one Planner::plan from the paper's prior on panda_box.xml).
//
//   BM_Plan/<mode>/<particles>/<candidates>/<threads>
//
// lazy vs naive and 1 vs 2 threads are separate rows of the same run; compare their ratios, not
// absolute times. The cost sweep over N_p and N_cand runs in lazy mode.
//
// Counter allocations_per_plan: heap allocations (global operator new, all threads) during a
// steady planning iteration into a reused PlanResult, i.e. after one warm-up plan() that sizes
// the planner's buffers (tests/engine/test_allocations.cpp counts malloc too, on new seeds).
#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <new>
#include <string>

namespace {
std::atomic<std::size_t> g_allocations{0};
}  // namespace

// GCC cannot see that these replace the global pair and warns that free() meets operator new.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}

#include "tbe/engine/planner.hpp"
#include "tbe/engine/scenario.hpp"

namespace {

const tbe::PandaScene& planning_scene() {
  static const tbe::PandaScene world =
      tbe::PandaScene::load(std::string(TBE_SCENE_DIR) + "/panda_box.xml");
  static const tbe::PandaScene scene = tbe::with_timestep(world, 0.004);
  return scene;
}

void BM_Plan(benchmark::State& state) {
  const auto mode = state.range(0) == 0 ? tbe::RolloutMode::lazy : tbe::RolloutMode::naive;
  const auto particles = static_cast<std::size_t>(state.range(1));
  const auto candidates = static_cast<std::size_t>(state.range(2));
  const int threads = static_cast<int>(state.range(3));
  const auto& scene = planning_scene();
  tbe::RolloutPool pool(scene.model, threads);
  tbe::PlannerConfig cfg;
  cfg.rollout = mode;
  cfg.candidates.count = candidates;
  tbe::Planner planner(scene, pool, cfg);
  const tbe::Rng rng(1);
  const tbe::Belief belief = tbe::sample_prior(tbe::bimodal_prior(tbe::nominal_box_pose(scene)),
                                               particles, rng.split(tbe::RngPurpose::prior));
  const tbe::JointState robot = tbe::home_state(scene);
  tbe::PlanResult res;  // reused, as a host that plans again and again would
  planner.plan(belief, robot, rng.split(0), res);  // warm-up: sizes the buffers
  std::size_t steps = 0;
  const std::size_t alloc0 = g_allocations.load();
  for (auto _ : state) {
    planner.plan(belief, robot, rng.split(0), res);
    steps += res.stats.full_physics_steps + res.stats.arm_only_steps;
    benchmark::DoNotOptimize(res.chosen);
  }
  const auto per_plan = [&](std::size_t v) {
    return benchmark::Counter(static_cast<double>(v) / static_cast<double>(state.iterations()));
  };
  state.counters["physics_steps_per_plan"] = per_plan(steps);
  state.counters["allocations_per_plan"] = per_plan(g_allocations.load() - alloc0);
  state.SetLabel(std::string(tbe::to_string(mode)));
}

// Lazy vs naive at a size where naive is affordable, 1 and 2 threads.
BENCHMARK(BM_Plan)
    ->ArgNames({"naive", "particles", "candidates", "threads"})
    ->ArgsProduct({{0, 1}, {25}, {5}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
// The paper's size, lazy, 1 and 2 threads.
BENCHMARK(BM_Plan)
    ->ArgNames({"naive", "particles", "candidates", "threads"})
    ->ArgsProduct({{0}, {100}, {20}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);
// The paper's size, naive (the lazy / naive ratio at 100 x 20; about a minute).
BENCHMARK(BM_Plan)
    ->ArgNames({"naive", "particles", "candidates", "threads"})
    ->Args({1, 100, 20, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
// How the cost grows with N_p and N_cand (lazy, 2 threads).
BENCHMARK(BM_Plan)
    ->ArgNames({"naive", "particles", "candidates", "threads"})
    ->ArgsProduct({{0}, {25, 50, 100, 200, 400}, {20}, {2}})
    ->ArgsProduct({{0}, {100}, {5, 10, 40}, {2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

}  // namespace
