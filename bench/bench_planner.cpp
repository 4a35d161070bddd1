// Planning latency per iteration (one Planner::plan from the paper's prior on panda_box.xml).
//
//   BM_Plan/<mode>/<particles>/<candidates>/<threads>
//
// lazy vs naive and 1 vs 2 threads are separate rows of the same run; compare their ratios, not
// absolute times. The cost sweep over N_p and N_cand runs in lazy mode.
//
// Counter allocations_per_plan: heap allocations (global operator new, all threads) during a
// steady planning iteration into a reused PlanResult, i.e. after three warm-up plan() calls that
// size the planner's buffers (tests/engine/test_allocations.cpp counts malloc too, on new seeds).
#include <benchmark/benchmark.h>

#include <atomic>
#include <chrono>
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

#include "tbe/engine/planning/planner.hpp"
#include "tbe/engine/task/scenario.hpp"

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
  // Warm-up: the first iterations size the buffers (the second gives every candidate slot room
  // for the longest trajectory of the first).
  const int warm_ups = mode == tbe::RolloutMode::lazy ? 3 : 1;
  for (int w = 0; w < warm_ups; ++w) planner.plan(belief, robot, rng.split(0), res);
  std::size_t steps = 0;
  const std::size_t alloc0 = g_allocations.load();
  for (auto _ : state) {
    planner.plan(belief, robot, rng.split(0), res);
    steps += res.stats.full_physics_steps + res.stats.arm_only_steps;
    benchmark::DoNotOptimize(res.chosen);
  }
  const std::size_t allocations = g_allocations.load() - alloc0;  // before the counters' own
  const auto per_plan = [&](std::size_t v) {
    return benchmark::Counter(static_cast<double>(v) / static_cast<double>(state.iterations()));
  };
  state.counters["physics_steps_per_plan"] = per_plan(steps);
  state.counters["allocations_per_plan"] = per_plan(allocations);
  state.SetLabel(std::string(tbe::to_string(mode)));
}

// The paper's size, two setups timed alternately in one loop so that machine drift cancels:
// which 0: lazy vs naive, both 2 threads (ratio = naive / lazy); which 1: lazy, 1 vs 2 threads
// (ratio = 1 thread / 2 threads).
void BM_PlanRatio(benchmark::State& state) {
  const bool threads_ratio = state.range(0) != 0;
  const auto& scene = planning_scene();
  tbe::RolloutPool pool_a(scene.model, threads_ratio ? 1 : 2), pool_b(scene.model, 2);
  tbe::PlannerConfig cfg_a, cfg_b;
  if (!threads_ratio) cfg_a.rollout = tbe::RolloutMode::naive;
  tbe::Planner a(scene, pool_a, cfg_a), b(scene, pool_b, cfg_b);
  const tbe::Rng rng(1);
  const tbe::Belief belief = tbe::sample_prior(tbe::bimodal_prior(tbe::nominal_box_pose(scene)),
                                               100, rng.split(tbe::RngPurpose::prior));
  const tbe::JointState robot = tbe::home_state(scene);
  tbe::PlanResult ra, rb;
  a.plan(belief, robot, rng.split(0), ra);
  b.plan(belief, robot, rng.split(0), rb);
  double ta = 0, tb = 0;
  using clock = std::chrono::steady_clock;
  for (auto _ : state) {
    const auto t0 = clock::now();
    a.plan(belief, robot, rng.split(0), ra);
    const auto t1 = clock::now();
    b.plan(belief, robot, rng.split(0), rb);
    const auto t2 = clock::now();
    ta += std::chrono::duration<double>(t1 - t0).count();
    tb += std::chrono::duration<double>(t2 - t1).count();
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["a_s"] = ta / n;
  state.counters["b_s"] = tb / n;
  state.counters["ratio"] = ta / tb;
  state.counters["same_choice"] = ra.chosen == rb.chosen ? 1 : 0;
  state.SetLabel(threads_ratio ? "lazy 1 thread / 2 threads" : "naive / lazy, 2 threads");
}
BENCHMARK(BM_PlanRatio)
    ->ArgName("threads")
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(5);
BENCHMARK(BM_PlanRatio)
    ->ArgName("threads")
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);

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
