// One particle-filter update (predict + update + resample) for N_p = 100 of the paper's prior
// after 2 s of executed motion, lazy and naive prediction, with and without the planner's
// arm-only rollout as a hint, and lazy with the step-exact start (step_exact: 1, the planner's
// touch_step_margin of 1 mm as ParticleFilterConfig::touch_step_margin).
//
//   tbe_bench_filter --benchmark_filter=FilterStep   # ms per filter update
#include <benchmark/benchmark.h>

#include <string>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/filter/particle_filter.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"

#include "support/panda_motions.hpp"
#include "support/panda_paths.hpp"

namespace {

using namespace tbe;
using bench::Motion;
using bench::motion;
using bench::paper_prior;
using bench::truth_contacts;

const PandaScene& scene() {
  return test::panda_scene();
}

// The motions' world: readings every 10 ms of the 1 ms scene, no settle hold after the motion.
WorldModel bench_world() {
  WorldModel w;
  w.time.planning_dt = 0.001;
  w.time.measurement_period = 0.010;
  w.time.settle_time = 0.0;
  return w;
}

// One filter update after one of the motions, with the measurements of the true box.
void BM_FilterStep(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const bool naive = state.range(1) != 0;
  const Motion& mo = motion(static_cast<int>(state.range(2)));
  const bool hinted = state.range(3) != 0;
  const bool step_exact = state.range(4) != 0;
  RolloutPool pool(scene().model, threads);
  ParticleFilterConfig cfg;
  cfg.mode = naive ? PredictMode::naive : PredictMode::lazy;
  if (step_exact) cfg.touch_step_margin = 0.001;
  ParticleFilter pf(scene(), pool, cfg, bench_world());
  ExecutedMotion em;
  em.start = mo.start;
  em.commands = mo.tr;
  em.z = truth_contacts(mo);
  // The planner's arm-only rollout of the executed candidate, when the filter reuses it.
  ArmOnlyBuffers planned;
  if (hinted) {
    PandaRollouts ro(scene(), pool);
    const ArmOnlySpec spec{&mo.tr, 0, mo.start};
    ro.run_arm_only({&spec, 1}, {}, planned);
  }
  const ArmOnlyHint hint{hinted ? &planned : nullptr, 0};
  const Belief prior = paper_prior(100);
  FilterReport r;
  for (auto _ : state) {
    state.PauseTiming();
    Belief b = prior;
    state.ResumeTiming();
    r = pf.step(b, em, Rng(1).split(0), hint);
    benchmark::DoNotOptimize(b.log_w.data());
  }
  state.counters["full_physics"] = static_cast<double>(r.predict.full_physics);
  state.counters["touched"] = static_cast<double>(r.predict.touched);
  state.counters["physics_steps"] = static_cast<double>(r.predict.physics_steps);
  state.counters["invalid"] = static_cast<double>(r.predict.invalid);
  state.counters["ess_after_update"] = r.update.ess_after;
  state.counters["resample_kind"] = static_cast<double>(r.resample.kind);
  state.counters["motion_s"] = mo.tr.duration();
}
// Args: threads, naive (0 lazy, 1 naive), motion (0 push, 1 touch), hint (1: reuse the
// planner's arm-only rollout), step_exact (1: lazy from the first near step).
void filter_step_args(benchmark::internal::Benchmark* b) {
  for (const int motion : {1, 0}) {
    b->Args({1, 0, motion, 0, 0});
    b->Args({1, 0, motion, 0, 1});
    b->Args({2, 0, motion, 0, 0});
    b->Args({2, 0, motion, 1, 0});
    b->Args({2, 0, motion, 0, 1});
    b->Args({2, 1, motion, 0, 0});
  }
}
BENCHMARK(BM_FilterStep)
    ->ArgNames({"threads", "naive", "motion", "hint", "step_exact"})
    ->Apply(filter_step_args)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(1.0);

}  // namespace
