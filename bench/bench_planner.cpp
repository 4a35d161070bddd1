// Planning latency per iteration (one Planner::plan from the paper's prior on panda_box.xml).
//
//   BM_Plan/<mode>/<particles>/<candidates>/<threads>
//
// lazy vs naive and 1 vs 2 threads are separate rows of the same run; compare their ratios, not
// absolute times. The cost sweep over N_p and N_cand runs in lazy mode.
//
// In-episode latency: the same planner over the corpus of beliefs that simulated episodes
// planned on (bench/corpus/in_episode.txt, bench/support/corpus.hpp; $TBE_BENCH_CORPUS for
// another file), where the belief has concentrated and most pairs touch. One benchmark
// iteration is one pass over the corpus, every entry planned once from its robot state with the
// episode's Rng; the particles are the recorded 100, or the belief systematically resampled to
// `particles` (support/corpus.hpp, resample_to).
//
//   BM_Corpus/<mode>/<particles>/<candidates>/<threads>      latency over the corpus (manual
//       time: the mean per plan; counters mean_s median_s p95_s worst_s, physics steps per plan,
//       per phase). particles 100..2000 x 20 and 100 x 10..80 are the growth curves (lazy, 2
//       threads; 2000 particles take some minutes).
//   BM_CorpusCylinder/<particles>/<candidates>/<threads>     the standing cylinder beside the
//       box: the cylinder's corpus (bench/corpus/in_episode_cylinder.txt, episodes on
//       scenes/panda_cylinder.xml; $TBE_BENCH_CYLINDER_CORPUS for another file) and the box's,
//       entry k of each planned in turn (lazy, each on its own scene's planning model):
//       cylinder_over_box and each side's latency counters. 25 x 5 on 1 thread is
//       bench/regression.py's gate (in_episode_cylinder_over_box, a ceiling).
//   BM_CorpusRatio/<particles>/<candidates>/<threads>        naive and lazy on every entry,
//       alternately (drift cancels): naive_over_lazy, both latencies, and whether lazy chooses
//       what naive chooses (the tolerance of tests/engine/planning/test_planner.cpp). At 100 x 20
//       naive takes several minutes; 25 x 5 on 1 thread is bench/regression.py's gate.
//   BM_CorpusBreakdown/<particles>/<candidates>/<threads>    where lazy's time goes: its stages
//       replayed with the public pieces (arm-only rollouts, tbe::LazyPipeline's find and full
//       physics) and the full-physics pairs split by how they end (untouched at the window's
//       end, touched and force-stopped, touched and run to the candidate's end), each kind timed
//       alone, and what capping full physics 0.1 / 0.2 / 0.4 s after the first touch would
//       leave; per plan, the time of the full physics after the first touched sample
//       (after_touch_mean_s .. worst_s) and after the first touched step (after_touch_step_*:
//       what an exact prediction of the pushes cannot skip at this step cost; full_cpu_over_wall,
//       how busy the threads were) beside the plans' own (plan_mean_s .. plan_worst_s), and the
//       plans' mean over each (plan_over_after_touch, plan_over_after_touch_step).
//   BM_CorpusBudget/<budget_ms>/<by_steps>/<particles>/<candidates>/<threads>   the planning
//       budget (PlanStrategy::Kind::budget) in seconds or in steps, against the exact planner on
//       every entry alternately: latency, work, how the plans ended, and the regret of their
//       choices by the exact gains (the regret curve of docs/results.md); 25 x 5 on 1 thread in
//       steps is bench/regression.py's gate that no plan spends more than its steps.
//   BM_CorpusVariant/<variant>                               a changed planner (early stop at
//       5 N, pyramidal cones, 8 ms planning model, the solver's tolerance, iterations and kind,
//       every particle moved 1 nm, the candidates screened on a share of the particles, also at
//       1,000 particles) against the default,
//       alternately, with the default's gains judging its choices: what each lead could give,
//       and how far a change of the last bits moves the choice.
//
// Counter allocations_per_plan: heap allocations (global operator new, all threads) during a
// steady planning iteration into a reused PlanResult, i.e. after three warm-up plan() calls that
// size the planner's buffers (tests/engine/planning/test_allocations.cpp counts malloc too, on new
// seeds).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <functional>
#include <memory>
#include <new>
#include <string>
#include <vector>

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

#include "support/corpus.hpp"
#include "tbe/engine/planning/planner.hpp"
#include "tbe/engine/rollouts/lazy_prediction.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/engine/task/scenario.hpp"
#include "tbe/experiments/paired_statistics.hpp"
#include "tbe/sim/simulated_config.hpp"

namespace {

const tbe::PandaScene& world_scene() {
  static const tbe::PandaScene world =
      tbe::PandaScene::load(std::string(TBE_SCENE_DIR) + "/panda_box.xml");
  return world;
}

const tbe::PandaScene& planning_scene() {
  static const tbe::PandaScene scene = tbe::with_timestep(world_scene(), 0.004);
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

// ------------------------------------------------------------------------------------------------
// In-episode corpus

using clock_type = std::chrono::steady_clock;

double seconds_since(clock_type::time_point t0) {
  return std::chrono::duration<double>(clock_type::now() - t0).count();
}

// CPU seconds of the whole process, every thread (other work on the machine inflates wall time
// far more than this, so growth curves compare better on it).
double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The corpus's beliefs at `particles` (0 or the recorded size: as recorded; else resampled from
// the entry's own stream, so every size is a fixed set).
std::vector<tbe::Belief> corpus_beliefs(
    std::size_t particles,
    const std::vector<tbe::bench::CorpusEntry>& corpus = tbe::bench::in_episode_corpus()) {
  std::vector<tbe::Belief> out;
  for (const auto& e : corpus) {
    if (particles == 0 || particles == e.belief.size()) {
      out.push_back(e.belief);
    } else {
      out.push_back(
          tbe::bench::resample_to(e.belief, particles, tbe::bench::plan_rng(e).split(particles)));
    }
  }
  return out;
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

// mean_s median_s p95_s worst_s of per-plan latencies, under `prefix`.
void latency_counters(benchmark::State& state, const std::string& prefix,
                      const std::vector<double>& t) {
  state.counters[prefix + "mean_s"] = mean_of(t);
  state.counters[prefix + "median_s"] = tbe::sample_quantile(t, 0.5);
  state.counters[prefix + "p95_s"] = tbe::sample_quantile(t, 0.95);
  state.counters[prefix + "worst_s"] = t.empty() ? 0.0 : *std::max_element(t.begin(), t.end());
}

// A corpus's episode configuration: the defaults, or its config lines' keys.
tbe::EpisodeConfig episode_of(const std::string& yaml) {
  if (yaml.empty()) return tbe::EpisodeConfig{};
  try {
    return tbe::parse_simulated_config(yaml, "the corpus's config lines").episode;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tbe_bench_planner: %s\n", e.what());
    std::exit(1);
  }
}

// The episodes' configuration: the defaults, or their config's keys.
const tbe::EpisodeConfig& corpus_episode() {
  static const tbe::EpisodeConfig episode = episode_of(tbe::bench::in_episode_corpus_config());
  return episode;
}

// The episodes' world model (their early stop, contact model, margins, evaluation period).
const tbe::WorldModel& corpus_world() {
  return corpus_episode().world;
}

tbe::PlannerConfig corpus_config(tbe::RolloutMode mode, std::size_t candidates) {
  tbe::PlannerConfig cfg = corpus_episode().planner;
  cfg.rollout = mode;
  cfg.candidates.count = candidates;
  return cfg;
}

void BM_Corpus(benchmark::State& state) {
  const auto mode = state.range(0) == 0 ? tbe::RolloutMode::lazy : tbe::RolloutMode::naive;
  const auto particles = static_cast<std::size_t>(state.range(1));
  const auto candidates = static_cast<std::size_t>(state.range(2));
  const int threads = static_cast<int>(state.range(3));
  const auto& corpus = tbe::bench::in_episode_corpus();
  const std::vector<tbe::Belief> beliefs = corpus_beliefs(particles);
  const auto& scene = planning_scene();
  tbe::RolloutPool pool(scene.model, threads);
  tbe::Planner planner(scene, pool, corpus_config(mode, candidates), corpus_world());
  tbe::PlanResult res;
  planner.plan(beliefs[0], corpus[0].start, tbe::bench::plan_rng(corpus[0]), res);  // warm-up
  std::vector<double> t;
  double full = 0, arm = 0, pairs = 0, same = 0, cpu = 0;
  std::vector<double> phase_sum(3, 0.0), phase_n(3, 0.0);
  for (auto _ : state) {
    t.clear();
    full = arm = pairs = same = 0;
    const double cpu0 = process_cpu_s();
    std::fill(phase_sum.begin(), phase_sum.end(), 0.0);
    std::fill(phase_n.begin(), phase_n.end(), 0.0);
    for (std::size_t k = 0; k < corpus.size(); ++k) {
      const auto& e = corpus[k];
      const auto t0 = clock_type::now();
      planner.plan(beliefs[k], e.start, tbe::bench::plan_rng(e), res);
      t.push_back(seconds_since(t0));
      full += static_cast<double>(res.stats.full_physics_steps);
      arm += static_cast<double>(res.stats.arm_only_steps);
      pairs += static_cast<double>(res.stats.full_rollouts) /
               static_cast<double>(res.candidates.candidates.size() * beliefs[k].size());
      same += res.chosen == e.chosen ? 1 : 0;
      const std::size_t ph = e.phase == "early" ? 0 : e.phase == "middle" ? 1 : 2;
      phase_sum[ph] += t.back();
      phase_n[ph] += 1;
    }
    cpu = process_cpu_s() - cpu0;
    state.SetIterationTime(mean_of(t));
  }
  const double n = static_cast<double>(corpus.size());
  latency_counters(state, "", t);
  state.counters["plans"] = n;
  state.counters["cpu_mean_s"] = cpu / n;  // process CPU time per plan, all threads
  state.counters["full_steps_per_plan"] = full / n;
  state.counters["arm_steps_per_plan"] = arm / n;
  state.counters["full_pair_share"] = pairs / n;  // candidate x particle pairs given full physics
  const char* names[] = {"early_mean_s", "middle_mean_s", "late_mean_s"};
  for (int p = 0; p < 3; ++p) state.counters[names[p]] = phase_sum[p] / std::max(phase_n[p], 1.0);
  // Replays the episode's plan exactly only at its size (100 x 20, lazy; up to the corpus's
  // rounding of the particles to 1e-6).
  if (mode == tbe::RolloutMode::lazy && particles == corpus[0].belief.size() && candidates == 20) {
    state.counters["episode_choice_share"] = same / n;
  }
  state.SetLabel(std::string(tbe::to_string(mode)) + ", in-episode corpus");
}

// The standing cylinder (scenes/panda_cylinder.xml, its planning model at 4 ms) and its
// episodes' configuration (the cylinder corpus's).
const tbe::PandaScene& cylinder_planning_scene() {
  static const tbe::PandaScene scene = tbe::with_timestep(
      tbe::PandaScene::load(std::string(TBE_SCENE_DIR) + "/panda_cylinder.xml"), 0.004);
  return scene;
}

const tbe::EpisodeConfig& cylinder_episode() {
  static const tbe::EpisodeConfig episode = episode_of(tbe::bench::cylinder_corpus_config());
  return episode;
}

// The box's and the standing cylinder's in-episode latency in one run: each corpus's entry k
// planned in turn (lazy, each object on its own scene's planning model with its corpus's planner
// keys and world), so that machine drift cancels. Counters as BM_Corpus's under box_ and
// cylinder_, and cylinder_over_box (the ratio of the mean latencies; _cpu: of the process CPU
// time). choice_share: the plans that chose what their episode chose (at the corpus's size).
void BM_CorpusCylinder(benchmark::State& state) {
  const auto particles = static_cast<std::size_t>(state.range(0));
  const auto candidates = static_cast<std::size_t>(state.range(1));
  const int threads = static_cast<int>(state.range(2));
  struct Side {
    const std::vector<tbe::bench::CorpusEntry>* corpus;
    const tbe::PandaScene* scene;
    const tbe::EpisodeConfig* episode;
    std::vector<tbe::Belief> beliefs{};
    std::vector<double> t{};
    double cpu = 0, full = 0, pairs = 0, same = 0;
  };
  Side sides[2] = {
      {&tbe::bench::in_episode_corpus(), &planning_scene(), &corpus_episode()},
      {&tbe::bench::cylinder_corpus(), &cylinder_planning_scene(), &cylinder_episode()}};
  std::vector<std::unique_ptr<tbe::RolloutPool>> pools;
  std::vector<std::unique_ptr<tbe::Planner>> planners;
  for (Side& side : sides) {
    side.beliefs = corpus_beliefs(particles, *side.corpus);
    tbe::PlannerConfig cfg = side.episode->planner;
    cfg.rollout = tbe::RolloutMode::lazy;
    cfg.candidates.count = candidates;
    pools.push_back(std::make_unique<tbe::RolloutPool>(side.scene->model, threads));
    planners.push_back(
        std::make_unique<tbe::Planner>(*side.scene, *pools.back(), cfg, side.episode->world));
  }
  tbe::PlanResult res;
  for (std::size_t o = 0; o < 2; ++o) {  // warm-up
    const auto& e = (*sides[o].corpus)[0];
    planners[o]->plan(sides[o].beliefs[0], e.start, tbe::bench::plan_rng(e), res);
  }
  const std::size_t entries = std::max(sides[0].corpus->size(), sides[1].corpus->size());
  for (auto _ : state) {
    for (Side& side : sides) {
      side.t.clear();
      side.cpu = side.full = side.pairs = side.same = 0;
    }
    for (std::size_t k = 0; k < entries; ++k) {
      for (std::size_t o = 0; o < 2; ++o) {
        Side& side = sides[o];
        if (k >= side.corpus->size()) continue;
        const auto& e = (*side.corpus)[k];
        const double c0 = process_cpu_s();
        const auto t0 = clock_type::now();
        planners[o]->plan(side.beliefs[k], e.start, tbe::bench::plan_rng(e), res);
        side.t.push_back(seconds_since(t0));
        side.cpu += process_cpu_s() - c0;
        side.full += static_cast<double>(res.stats.full_physics_steps);
        side.pairs +=
            static_cast<double>(res.stats.full_rollouts) /
            static_cast<double>(res.candidates.candidates.size() * side.beliefs[k].size());
        side.same += res.chosen == e.chosen ? 1 : 0;
      }
    }
  }
  const char* names[2] = {"box_", "cylinder_"};
  for (std::size_t o = 0; o < 2; ++o) {
    const Side& side = sides[o];
    const double n = static_cast<double>(side.corpus->size());
    const std::string p = names[o];
    latency_counters(state, p, side.t);
    state.counters[p + "plans"] = n;
    state.counters[p + "cpu_mean_s"] = side.cpu / n;
    state.counters[p + "full_steps_per_plan"] = side.full / n;
    state.counters[p + "full_pair_share"] = side.pairs / n;
    if (particles == (*side.corpus)[0].belief.size() && candidates == 20) {
      state.counters[p + "choice_share"] = side.same / n;
    }
  }
  state.counters["cylinder_over_box"] = mean_of(sides[1].t) / mean_of(sides[0].t);
  state.counters["cylinder_over_box_cpu"] =
      (sides[1].cpu / static_cast<double>(sides[1].corpus->size())) /
      (sides[0].cpu / static_cast<double>(sides[0].corpus->size()));
  state.SetLabel("lazy, box and cylinder in-episode corpora");
}

void BM_CorpusRatio(benchmark::State& state) {
  const auto particles = static_cast<std::size_t>(state.range(0));
  const auto candidates = static_cast<std::size_t>(state.range(1));
  const int threads = static_cast<int>(state.range(2));
  const auto& corpus = tbe::bench::in_episode_corpus();
  const std::vector<tbe::Belief> beliefs = corpus_beliefs(particles);
  const auto& scene = planning_scene();
  tbe::RolloutPool pool(scene.model, threads);
  tbe::Planner naive(scene, pool, corpus_config(tbe::RolloutMode::naive, candidates),
                     corpus_world());
  tbe::Planner lazy(scene, pool, corpus_config(tbe::RolloutMode::lazy, candidates), corpus_world());
  tbe::PlanResult rn, rl;
  lazy.plan(beliefs[0], corpus[0].start, tbe::bench::plan_rng(corpus[0]), rl);  // warm-up
  std::vector<double> tn, tl;
  double lazy_full = 0, lazy_arm = 0, naive_full = 0, agree = 0, same = 0, cpu_n = 0, cpu_l = 0;
  double max_regret = 0, max_regret_rel = 0, max_gap = 0, max_gap_rel = 0, worst_curve = 0;
  constexpr double kCurveTolerance = 0.02;  // nats, or 2 % of the naive peak (test_planner.cpp)
  for (auto _ : state) {
    tn.clear();
    tl.clear();
    lazy_full = lazy_arm = naive_full = agree = same = cpu_n = cpu_l = 0;
    max_regret = max_regret_rel = max_gap = max_gap_rel = worst_curve = 0;
    for (std::size_t k = 0; k < corpus.size(); ++k) {
      const auto& e = corpus[k];
      const double c0 = process_cpu_s();
      const auto t0 = clock_type::now();
      naive.plan(beliefs[k], e.start, tbe::bench::plan_rng(e), rn);
      const auto t1 = clock_type::now();
      const double c1 = process_cpu_s();
      lazy.plan(beliefs[k], e.start, tbe::bench::plan_rng(e), rl);
      tl.push_back(seconds_since(t1));
      cpu_l += process_cpu_s() - c1;
      cpu_n += c1 - c0;
      tn.push_back(std::chrono::duration<double>(t1 - t0).count());
      lazy_full += static_cast<double>(rl.stats.full_physics_steps);
      lazy_arm += static_cast<double>(rl.stats.arm_only_steps);
      naive_full += static_cast<double>(rn.stats.full_physics_steps);
      // As tests/engine/planning/test_planner.cpp: lazy's choice agrees if it is naive's, or if
      // naive's gain of it is within 2 % of naive's best.
      const double best = rn.gains[rn.chosen].best_gain;
      const double of_lazy = rn.gains[rl.chosen].best_gain;
      same += rl.chosen == rn.chosen ? 1 : 0;
      agree += rl.chosen == rn.chosen || of_lazy >= best - 0.02 * std::abs(best) ? 1 : 0;
      const double regret = best - of_lazy;
      max_regret = std::max(max_regret, regret);
      if (std::abs(best) > 0) max_regret_rel = std::max(max_regret_rel, regret / std::abs(best));
      const double gap = std::abs(rl.expected_gain() - rn.expected_gain());
      max_gap = std::max(max_gap, gap);
      if (std::abs(rn.expected_gain()) > 0) {
        max_gap_rel = std::max(max_gap_rel, gap / std::abs(rn.expected_gain()));
      }
      for (std::size_t c = 0; c < rn.gains.size() && c < rl.gains.size(); ++c) {
        const auto& gn = rn.gains[c].gain;
        const auto& gl = rl.gains[c].gain;
        double peak = 0;
        for (double g : gn) peak = std::max(peak, std::abs(g));
        const double tol = std::max(kCurveTolerance, 0.02 * peak);
        for (std::size_t s = 0; s < gn.size() && s < gl.size(); ++s) {
          worst_curve = std::max(worst_curve, std::abs(gn[s] - gl[s]) / tol);
        }
      }
    }
  }
  const double n = static_cast<double>(corpus.size());
  state.counters["plans"] = n;
  state.counters["naive_over_lazy"] = mean_of(tn) / mean_of(tl);
  state.counters["naive_over_lazy_cpu"] = cpu_n / cpu_l;  // process CPU time, all threads
  latency_counters(state, "lazy_", tl);
  latency_counters(state, "naive_", tn);
  state.counters["lazy_full_steps_per_plan"] = lazy_full / n;
  state.counters["lazy_arm_steps_per_plan"] = lazy_arm / n;
  state.counters["naive_steps_per_plan"] = naive_full / n;
  state.counters["agree_share"] = agree / n;          // within the tolerance
  state.counters["same_choice_share"] = same / n;     // the very same candidate
  state.counters["max_regret"] = max_regret;          // nats: naive's best - naive's gain of lazy's
  state.counters["max_regret_rel"] = max_regret_rel;  // ... over |naive's best|
  state.counters["max_gain_gap"] = max_gap;  // nats: |lazy's chosen gain - naive's chosen gain|
  state.counters["max_gain_gap_rel"] = max_gap_rel;
  state.counters["worst_curve_gap"] = worst_curve;  // x the gain-curve tolerance
  state.SetLabel("naive / lazy, in-episode corpus");
}

// Lazy's stages over the corpus, replayed with the public pieces on the planner's candidates.
void BM_CorpusBreakdown(benchmark::State& state) {
  const auto particles = static_cast<std::size_t>(state.range(0));
  const auto candidates = static_cast<std::size_t>(state.range(1));
  const int threads = static_cast<int>(state.range(2));
  const auto& corpus = tbe::bench::in_episode_corpus();
  const std::vector<tbe::Belief> beliefs = corpus_beliefs(particles);
  const auto& scene = planning_scene();
  tbe::RolloutPool pool(scene.model, threads);
  const tbe::PlannerConfig cfg = corpus_config(tbe::RolloutMode::lazy, candidates);
  tbe::Planner planner(scene, pool, cfg, corpus_world());
  tbe::PandaRollouts ro(scene, pool);
  tbe::LazyPipeline lazy(
      ro, {corpus_world().near_contact_margin, tbe::LazyStart::near_step, cfg.touch_step_margin});
  const std::size_t every = planner.eval_every();
  tbe::PlanResult res;
  tbe::ArmOnlyBuffers arm;
  tbe::PandaRolloutBuffers part;
  std::vector<tbe::ArmOnlySpec> arm_specs;
  std::vector<tbe::PandaRolloutSpec> kind_specs[3];
  std::vector<std::vector<double>> dist(pool.slots());
  // Per entry: plan, arm, find, full (s); steps by kind; the kinds' times.
  enum Kind { untouched = 0, stopped = 1, pushed = 2 };
  struct Row {
    double plan = 0, arm = 0, find = 0, full = 0, full_cpu = 0, kind_t[3] = {0, 0, 0};
    double arm_steps = 0, full_steps = 0, pairs = 0, all_pairs = 0;
    double in_contact = 0;  // full steps from each touched pair's touch_step on
    double kind_pairs[3] = {0, 0, 0}, kind_steps[3] = {0, 0, 0}, after_contact[3] = {0, 0, 0};
    double capped[4] = {0, 0, 0, 0};  // full steps left if capped kCaps[j] after the touch
    bool matches = true;
  };
  std::vector<Row> rows;
  // 0 (at the first touched sample), 0.1, 0.2 and 0.4 s of planning-model steps (dt 4 ms).
  const double kCaps[4] = {0.0, 0.1 / scene.model->opt.timestep, 0.2 / scene.model->opt.timestep,
                           0.4 / scene.model->opt.timestep};
  for (auto _ : state) {
    rows.clear();
    for (std::size_t k = 0; k < corpus.size(); ++k) {
      const auto& e = corpus[k];
      const tbe::Belief& b = beliefs[k];
      Row row;
      auto t0 = clock_type::now();
      planner.plan(b, e.start, tbe::bench::plan_rng(e), res);
      row.plan = seconds_since(t0);
      const auto& set = res.candidates.candidates;
      const std::size_t C = set.size(), n = b.size();
      tbe::PandaRolloutOptions opt;
      opt.sample_every = every;
      opt.steps = 0;
      for (const auto& c : set) opt.steps = std::max(opt.steps, c.trajectory.steps());
      opt.stop_force = tbe::modelled_stop_force(corpus_world());
      arm_specs.resize(C);
      for (std::size_t c = 0; c < C; ++c) {
        arm_specs[c] = {&set[c].trajectory, 0, e.start, set[c].trajectory.steps() / every * every};
        row.arm_steps += static_cast<double>(arm_specs[c].end_at);
      }
      tbe::PandaRolloutOptions arm_opt = opt;
      arm_opt.record_steps = true;
      t0 = clock_type::now();
      ro.run_arm_only(arm_specs, arm_opt, arm);
      row.arm = seconds_since(t0);
      const tbe::kernels::BoxPoses boxes{b.x, b.y, b.z, b.qw, b.qx, b.qy, b.qz};
      lazy.reserve(C, pool.slots(), n);
      t0 = clock_type::now();
      pool.for_each(C, [&](std::size_t c, std::size_t slot, mjData& d) {
        if (!arm.status[c].valid()) return;
        const std::size_t S = set[c].trajectory.steps() / every;
        dist[slot].resize((S + 1) * n);
        lazy.find(c, slot, arm, c, S + 1, every, S * every, boxes, dist[slot], {}, &d);
      });
      row.find = seconds_since(t0);
      lazy.clear();
      for (std::size_t c = 0; c < C; ++c) {
        if (arm.status[c].valid()) lazy.add_found(c, set[c].trajectory, arm_specs[c].end_at, b);
      }
      const auto specs = lazy.specs();
      const tbe::PandaRolloutBuffers& full = lazy.full();
      row.pairs = static_cast<double>(specs.size());
      row.all_pairs = static_cast<double>(C * n);
      for (auto& v : kind_specs) v.clear();
      if (!specs.empty()) {
        t0 = clock_type::now();
        const double cpu0 = process_cpu_s();
        lazy.run(opt);
        row.full = seconds_since(t0);
        row.full_cpu = process_cpu_s() - cpu0;
        for (std::size_t r = 0; r < specs.size(); ++r) {
          const tbe::RolloutStatus& st = full.status[r];
          const double steps = static_cast<double>(st.end_step - specs[r].start_step);
          row.full_steps += steps;
          const Kind kind = !st.touched                     ? untouched
                            : st.end_step < specs[r].end_at ? stopped
                                                            : pushed;
          // The first sample at which the robot touches the box (40 ms samples).
          double after = 0;
          if (st.touched) {
            for (std::size_t s = (specs[r].start_step + every - 1) / every;
                 s * every <= st.end_step && s < full.samples; ++s) {
              if (full.contact_at(r, s)) {
                after = static_cast<double>(st.end_step) - static_cast<double>(s * every);
                break;
              }
            }
          }
          // touch_step >= the spec's start_step: touches are looked for from the start on.
          if (st.touched) row.in_contact += static_cast<double>(st.end_step - st.touch_step);
          row.kind_pairs[kind] += 1;
          row.kind_steps[kind] += steps;
          row.after_contact[kind] += std::max(after, 0.0);
          for (int j = 0; j < 4; ++j) row.capped[j] += steps - after + std::min(after, kCaps[j]);
          kind_specs[kind].push_back(specs[r]);
        }
        // Each kind alone, for its share of the full-physics time.
        for (int kind = 0; kind < 3; ++kind) {
          if (kind_specs[kind].empty()) continue;
          t0 = clock_type::now();
          ro.run(kind_specs[kind], opt, part);
          row.kind_t[kind] = seconds_since(t0);
        }
      }
      row.matches = row.full_steps == static_cast<double>(res.stats.full_physics_steps) &&
                    row.arm_steps == static_cast<double>(res.stats.arm_only_steps);
      rows.push_back(row);
    }
  }
  // Sums over all entries and over the slowest tenth (by plan time: the tail).
  std::vector<double> plan_t;
  for (const Row& r : rows) plan_t.push_back(r.plan);
  const double p90 = tbe::sample_quantile(plan_t, 0.9);
  const auto report = [&](const std::string& pre, bool tail_only) {
    Row s;
    double count = 0, matches = 0;
    // Per plan: its time, and the time of its full physics after the first touched sample (its
    // full-physics time shared out by steps): what a planner that predicts the robot's pushes
    // exactly, at this physics step's cost, cannot skip.
    // The same from the step of the first touch (RolloutStatus::touch_step), not the sample.
    std::vector<double> own_t, floor_t, floor_step_t;
    for (const Row& r : rows) {
      if (tail_only && r.plan < p90) continue;
      count += 1;
      matches += r.matches ? 1 : 0;
      own_t.push_back(r.plan);
      floor_t.push_back(r.full_steps > 0 ? r.full * (1 - r.capped[0] / r.full_steps) : 0.0);
      floor_step_t.push_back(r.full_steps > 0 ? r.full * r.in_contact / r.full_steps : 0.0);
      s.plan += r.plan;
      s.arm += r.arm;
      s.find += r.find;
      s.full += r.full;
      s.full_cpu += r.full_cpu;
      s.arm_steps += r.arm_steps;
      s.full_steps += r.full_steps;
      s.pairs += r.pairs;
      s.all_pairs += r.all_pairs;
      for (int j = 0; j < 4; ++j) s.capped[j] += r.capped[j];
      for (int kd = 0; kd < 3; ++kd) {
        s.kind_t[kd] += r.kind_t[kd];
        s.kind_pairs[kd] += r.kind_pairs[kd];
        s.kind_steps[kd] += r.kind_steps[kd];
        s.after_contact[kd] += r.after_contact[kd];
      }
    }
    auto& c = state.counters;
    c[pre + "plans"] = count;
    latency_counters(state, pre + "plan_", own_t);  // plan_mean_s .. plan_worst_s
    c[pre + "share_arm_only"] = s.arm / s.plan;     // of the plan's time
    c[pre + "share_find"] = s.find / s.plan;        // distances, touch windows, near steps
    c[pre + "share_full"] = s.full / s.plan;        // full physics
    c[pre + "share_rest"] = 1 - (s.arm + s.find + s.full) / s.plan;  // candidates, gains
    c[pre + "arm_steps_per_plan"] = s.arm_steps / count;
    c[pre + "full_steps_per_plan"] = s.full_steps / count;
    c[pre + "full_pair_share"] = s.pairs / s.all_pairs;
    // s per step, full over arm-only
    c[pre + "full_over_arm_step_cost"] = (s.full / s.full_steps) / (s.arm / s.arm_steps);
    const char* kinds[] = {"untouched", "stopped", "pushed"};
    const double kt = s.kind_t[0] + s.kind_t[1] + s.kind_t[2];
    for (int kd = 0; kd < 3; ++kd) {
      const std::string k = pre + kinds[kd];
      c[k + "_pair_share"] = s.kind_pairs[kd] / s.all_pairs;   // of all candidate x particle
      c[k + "_step_share"] = s.kind_steps[kd] / s.full_steps;  // of the full-physics steps
      c[k + "_time_share"] = s.kind_t[kd] / kt;                // of the kinds' times alone
      c[k + "_after_contact_share"] =
          s.kind_steps[kd] > 0 ? s.after_contact[kd] / s.kind_steps[kd] : 0.0;
    }
    // What capping each touched pair's full physics some time after its first touched sample
    // would leave of the full-physics steps (a lead, not what the planner does).
    const char* caps[] = {"_0ms", "_100ms", "_200ms", "_400ms"};
    for (int j = 0; j < 4; ++j)
      c[pre + "full_steps_left_if_capped" + caps[j]] = s.capped[j] / s.full_steps;
    // The plan time if full physics after the first touched sample cost nothing (its time taken
    // as proportional to its steps): a floor for any planner that simulates the touches.
    c[pre + "plan_mean_s_if_free_after_touch"] =
        s.plan / count * (1 - s.full / s.plan * (1 - s.capped[0] / s.full_steps));
    latency_counters(state, pre + "after_touch_", floor_t);
    latency_counters(state, pre + "after_touch_step_", floor_step_t);
    // The exact planner's mean over each floor's (the ratio, and the step-exact one).
    c[pre + "plan_over_after_touch"] = mean_of(own_t) / mean_of(floor_t);
    c[pre + "plan_over_after_touch_step"] = mean_of(own_t) / mean_of(floor_step_t);
    // CPU over wall time of the full physics, all threads: how far from the threads' count the
    // after_touch_ times are (after_touch_ x full_cpu_over_wall / threads: with perfect scaling).
    c[pre + "full_cpu_over_wall"] = s.full_cpu / s.full;
    if (!tail_only) c["replay_matches_planner"] = matches / count;
  };
  report("", false);
  report("tail_", true);
  // Per-entry rows for a closer look: $TBE_BENCH_BREAKDOWN_CSV.
  if (const char* path = std::getenv("TBE_BENCH_BREAKDOWN_CSV"); path != nullptr && *path) {
    std::ofstream f(path);
    f << "seed,iteration,phase,plan_s,arm_s,find_s,full_s,arm_steps,full_steps,pairs,all_pairs,"
         "untouched_pairs,stopped_pairs,pushed_pairs,untouched_steps,stopped_steps,pushed_steps,"
         "untouched_t,stopped_t,pushed_t,pushed_after_contact\n";
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const Row& r = rows[k];
      f << corpus[k].seed << ',' << corpus[k].iteration << ',' << corpus[k].phase << ',' << r.plan
        << ',' << r.arm << ',' << r.find << ',' << r.full << ',' << r.arm_steps << ','
        << r.full_steps << ',' << r.pairs << ',' << r.all_pairs;
      for (double v : r.kind_pairs) f << ',' << v;
      for (double v : r.kind_steps) f << ',' << v;
      for (double v : r.kind_t) f << ',' << v;
      f << ',' << r.after_contact[pushed] << '\n';
    }
  }
  state.SetLabel("lazy stages, in-episode corpus");
}

// Variants of the planner for the leads of docs/results.md ("In-episode planning"), each timed
// against the default on every entry alternately (drift cancels) and judged by the default's
// gains. A variant is one row of corpus_variants(): what it changes from the default (the
// planner's config, the planning model, the beliefs), registered by its index in the table.
// Measurements of what a change could give, not the engine's defaults. Both planners take the
// corpus's planner keys, but the reference and the rows without a screen are never screened.
struct CorpusVariant {
  const char* name;
  // Edits the variant's planner config (the corpus's, unscreened).
  std::function<void(tbe::PlannerConfig&)> planner = {};
  // Edits the variant's world model (the corpus's).
  std::function<void(tbe::WorldModel&)> world = {};
  // Edits the variant's own copy of the planning model (before any pool holds it).
  std::function<void(mjModel&)> model = {};
  // Edits every belief the variant plans on (not the reference's).
  std::function<void(tbe::Belief&)> belief = {};
  double timestep = 0.004;      // s, the variant's planning model
  std::size_t particles = 100;  // the corpus resampled to this many (both planners)
};

// A row that screens the candidates on `particles` particles passing on `keep`
// (tbe::CandidateScreen).
std::function<void(tbe::PlannerConfig&)> screen(std::size_t particles, std::size_t keep) {
  return [=](tbe::PlannerConfig& c) { c.strategy = tbe::PlanStrategy::screened(particles, keep); };
}
std::function<void(tbe::WorldModel&)> stop_at(double newtons) {
  return [=](tbe::WorldModel& w) { w.stop_force = newtons; };
}
std::function<void(tbe::PlannerConfig&)> step_margin(double m) {
  return [=](tbe::PlannerConfig& c) { c.touch_step_margin = m; };
}
void add_to_x(tbe::Belief& b, double dx) {
  for (double& x : b.x) x += dx;
}

// Row 0 is the default itself (not registered). The early stop's rows change the planner's world
// alone (the YAML key early_stop_force moves robot, planner and filter together, which a corpus
// of the 10 N robot's beliefs cannot show).
const std::vector<CorpusVariant>& corpus_variants() {
  static const std::vector<CorpusVariant> rows = {
      {.name = "default"},
      {.name = "stop at 5 N", .world = stop_at(5.0)},
      {.name = "pyramidal cones", .model = [](mjModel& m) { m.opt.cone = mjCONE_PYRAMIDAL; }},
      // Candidates sampled at 8 ms, evaluation every 5 steps.
      {.name = "planning dt 8 ms", .timestep = 0.008},
      // The Newton solver's tolerance (MuJoCo's default 1e-8) and iterations (100).
      {.name = "solver tolerance 1e-6", .model = [](mjModel& m) { m.opt.tolerance = 1e-6; }},
      {.name = "solver iterations 10", .model = [](mjModel& m) { m.opt.iterations = 10; }},
      // The planner unchanged: how far a change of the last bits moves the choice.
      {.name = "particles moved 1 nm", .belief = [](tbe::Belief& b) { add_to_x(b, 1e-9); }},
      {.name = "CG solver", .model = [](mjModel& m) { m.opt.solver = mjSOL_CG; }},
      {.name = "PGS solver", .model = [](mjModel& m) { m.opt.solver = mjSOL_PGS; }},
      // touch_step_margin (1 mm).
      {.name = "touch_step_margin 0.5 mm", .planner = step_margin(0.0005)},
      {.name = "touch_step_margin 0.25 mm", .planner = step_margin(0.00025)},
      // MuJoCo's broadphase instead of the scene's predefined contact pairs: the same contacts,
      // found the way panda_box.xml did before it listed them.
      {.name = "broadphase (mjCOL_DYNAMIC)",
       .model = [](mjModel& m) { m.opt.collision = mjCOL_DYNAMIC; }},
      {.name = "sparse Jacobian", .model = [](mjModel& m) { m.opt.jacobian = mjJAC_SPARSE; }},
      {.name = "stop at 3 N", .world = stop_at(3.0)},
      {.name = "stop at 2 N", .world = stop_at(2.0)},
      {.name = "screen 25 particles, keep 4", .planner = screen(25, 4)},
      {.name = "screen 25 particles, keep 2", .planner = screen(25, 2)},
      {.name = "screen 34 particles, keep 3", .planner = screen(34, 3)},
      {.name = "screen 50 particles, keep 4", .planner = screen(50, 4)},
      {.name = "1000 particles, screen 100, keep 4", .planner = screen(100, 4), .particles = 1000},
      {.name = "1000 particles, screen 200, keep 4", .planner = screen(200, 4), .particles = 1000},
      {.name = "1000 particles, screen 100, keep 8", .planner = screen(100, 8), .particles = 1000},
  };
  return rows;
}

void BM_CorpusVariant(benchmark::State& state) {
  const auto index = static_cast<std::size_t>(state.range(0));
  const CorpusVariant& row = corpus_variants().at(index);
  const auto& corpus = tbe::bench::in_episode_corpus();
  const auto& ref_scene = planning_scene();
  // A fresh copy that no pool holds yet, so its options may still change.
  static std::vector<tbe::PandaScene> scenes(corpus_variants().size());
  tbe::PandaScene& scene = scenes[index];
  if (!scene.model) {
    scene = tbe::with_timestep(world_scene(), row.timestep);
    if (row.model) row.model(*const_cast<mjModel*>(scene.model.get()));
  }
  // The reference is the exact planner, even for a corpus whose config screens.
  tbe::PlannerConfig ref_cfg = corpus_config(tbe::RolloutMode::lazy, 20);
  ref_cfg.strategy = tbe::PlanStrategy::exact();
  tbe::PlannerConfig cfg = ref_cfg;
  if (row.planner) row.planner(cfg);
  const std::vector<tbe::Belief> beliefs = corpus_beliefs(row.particles);
  std::vector<tbe::Belief> edited;
  if (row.belief) {
    edited = beliefs;
    for (tbe::Belief& b : edited) row.belief(b);
  }
  const std::vector<tbe::Belief>& var_beliefs = row.belief ? edited : beliefs;
  tbe::RolloutPool ref_pool(ref_scene.model, 2), pool(scene.model, 2);
  tbe::WorldModel world = corpus_world();
  if (row.world) row.world(world);
  tbe::Planner ref(ref_scene, ref_pool, ref_cfg, corpus_world());
  tbe::Planner var(scene, pool, cfg, world);
  tbe::PlanResult rr, rv;
  var.plan(var_beliefs[0], corpus[0].start, tbe::bench::plan_rng(corpus[0]), rv);  // warm-up
  std::vector<double> tr, tv;
  double full = 0, arm = 0, same = 0, agree = 0, max_regret = 0, kept_differ = 0;
  for (auto _ : state) {
    tr.clear();
    tv.clear();
    full = arm = same = agree = max_regret = kept_differ = 0;
    for (std::size_t k = 0; k < corpus.size(); ++k) {
      const auto& e = corpus[k];
      const auto t0 = clock_type::now();
      ref.plan(beliefs[k], e.start, tbe::bench::plan_rng(e), rr);
      const auto t1 = clock_type::now();
      var.plan(var_beliefs[k], e.start, tbe::bench::plan_rng(e), rv);
      tv.push_back(seconds_since(t1));
      tr.push_back(std::chrono::duration<double>(t1 - t0).count());
      full += static_cast<double>(rv.stats.full_physics_steps);
      arm += static_cast<double>(rv.stats.arm_only_steps);
      // Candidate c is the same motion in both (the same Rng draws its via-points).
      const double best = rr.gains[rr.chosen].best_gain;
      const double of_var = rv.chosen < rr.gains.size() ? rr.gains[rv.chosen].best_gain : 0.0;
      same += rv.chosen == rr.chosen ? 1 : 0;
      agree += rv.chosen == rr.chosen || of_var >= best - 0.02 * std::abs(best) ? 1 : 0;
      max_regret = std::max(max_regret, best - of_var);
      // A screened plan's kept candidates must carry the reference's gains, bit for bit.
      for (std::size_t c = 0; c < rv.screened_out.size(); ++c) {
        if (rv.screened_out[c] == 0 && !(rv.gains[c].gain == rr.gains[c].gain)) ++kept_differ;
      }
    }
  }
  const double n = static_cast<double>(corpus.size());
  latency_counters(state, "", tv);
  latency_counters(state, "default_", tr);
  state.counters["default_over_variant"] = mean_of(tr) / mean_of(tv);
  state.counters["default_over_variant_p95"] =
      tbe::sample_quantile(tr, 0.95) / tbe::sample_quantile(tv, 0.95);
  state.counters["full_steps_per_plan"] = full / n;
  state.counters["arm_steps_per_plan"] = arm / n;
  state.counters["same_choice_share"] = same / n;  // as the default's
  state.counters["agree_share"] = agree / n;       // within 2 % of the default's best gain
  state.counters["max_regret"] = max_regret;       // nats, by the default's gains
  // Screened variants: kept candidates whose gain curve is not the default's bit for bit (0).
  state.counters["kept_gain_differs"] = kept_differ;
  state.SetLabel(row.name);
}

// A budget in seconds as a budget in steps: the work (full-physics steps, arm-only steps at
// tbe::kArmOnlyStepCost) a 2-thread plan of 100 x 20 gets through per second of its latency on
// this project's machine, measured by BM_CorpusBudget's work_per_s on the corpus (docs/results.md,
// "The planning budget").
constexpr double kWorkPerSecond = 160000.0;

// The planning budget over the corpus, against the exact planner on every entry alternately
// (drift cancels), judged by the exact planner's gains: the budgeted plans' latency and work,
// how they ended, and the regret of their choices. budget_ms: the budget; by_steps 1: as steps
// (budget_ms x kWorkPerSecond / 1000, deterministic), 0: as wall time.
void BM_CorpusBudget(benchmark::State& state) {
  const double budget_s = static_cast<double>(state.range(0)) / 1000.0;
  const bool by_steps = state.range(1) != 0;
  const auto particles = static_cast<std::size_t>(state.range(2));
  const auto candidates = static_cast<std::size_t>(state.range(3));
  const int threads = static_cast<int>(state.range(4));
  const auto steps = static_cast<std::size_t>(budget_s * kWorkPerSecond *
                                              static_cast<double>(particles * candidates) / 2000.0);
  const auto& corpus = tbe::bench::in_episode_corpus();
  const std::vector<tbe::Belief> beliefs = corpus_beliefs(particles);
  const auto& scene = planning_scene();
  tbe::RolloutPool pool(scene.model, threads);
  tbe::PlannerConfig ref_cfg = corpus_config(tbe::RolloutMode::lazy, candidates);
  ref_cfg.strategy = tbe::PlanStrategy::exact();
  tbe::PlannerConfig cfg = ref_cfg;
  cfg.strategy = by_steps ? tbe::PlanStrategy::budgeted({0, steps})
                          : tbe::PlanStrategy::budgeted({budget_s, 0});
  tbe::Planner ref(scene, pool, ref_cfg, corpus_world());
  tbe::Planner var(scene, pool, cfg, corpus_world());
  tbe::PlanResult rr, rv;
  var.plan(beliefs[0], corpus[0].start, tbe::bench::plan_rng(corpus[0]), rv);  // warm-up
  std::vector<double> tr, tv, regret;
  double same = 0, agree = 0, refined = 0, work = 0, max_work = 0, cut = 0, exact_work = 0;
  double refined_differ = 0;
  for (auto _ : state) {
    tr.clear();
    tv.clear();
    regret.clear();
    same = agree = refined = work = max_work = cut = exact_work = refined_differ = 0;
    for (std::size_t k = 0; k < corpus.size(); ++k) {
      const auto& e = corpus[k];
      const auto t0 = clock_type::now();
      ref.plan(beliefs[k], e.start, tbe::bench::plan_rng(e), rr);
      const auto t1 = clock_type::now();
      var.plan(beliefs[k], e.start, tbe::bench::plan_rng(e), rv);
      tv.push_back(seconds_since(t1));
      tr.push_back(std::chrono::duration<double>(t1 - t0).count());
      const double best = rr.gains[rr.chosen].best_gain;
      const double of_var = rr.gains[rv.chosen].best_gain;
      same += rv.chosen == rr.chosen ? 1 : 0;
      agree += rv.chosen == rr.chosen || of_var >= best - 0.02 * std::abs(best) ? 1 : 0;
      regret.push_back(std::abs(best) > 0 ? (best - of_var) / std::abs(best) : 0.0);
      refined += static_cast<double>(rv.budget.refined);
      work += rv.budget.work;
      max_work = std::max(max_work, rv.budget.work);
      cut += rv.budget.cut() ? 1 : 0;
      exact_work += static_cast<double>(rr.stats.full_physics_steps) +
                    tbe::kArmOnlyStepCost * static_cast<double>(rr.stats.arm_only_steps);
      // A refined candidate must carry the exact planner's gains, bit for bit.
      for (std::size_t c = 0; c < rv.screened_out.size(); ++c) {
        if (rv.screened_out[c] == 0 && !(rv.gains[c].gain == rr.gains[c].gain)) ++refined_differ;
      }
    }
  }
  const double n = static_cast<double>(corpus.size());
  latency_counters(state, "", tv);
  latency_counters(state, "exact_", tr);
  state.counters["budget_s"] = budget_s;
  state.counters["budget_steps"] = by_steps ? static_cast<double>(steps) : 0.0;
  state.counters["same_choice_share"] = same / n;
  state.counters["agree_share"] = agree / n;       // within 2 % of the exact planner's best gain
  latency_counters(state, "regret_rel_", regret);  // (best - chosen's) / |best|, exact gains
  state.counters["refined_per_plan"] = refined / n;
  state.counters["cut_share"] = cut / n;
  state.counters["work_per_plan"] = work / n;
  state.counters["exact_work_per_plan"] = exact_work / n;
  // The exact planner's work per second of its own latency (what kWorkPerSecond measures).
  state.counters["work_per_s"] = exact_work / (mean_of(tr) * n);
  // The most any plan spent over its budget's steps (<= 1: bench/regression.py gates it).
  state.counters["max_work_over_budget"] = by_steps ? max_work / static_cast<double>(steps) : 0.0;
  state.counters["refined_gain_differs"] = refined_differ;
  state.SetLabel(by_steps ? "budget in steps, in-episode corpus"
                          : "budget in seconds, in-episode corpus");
}

// The in-episode latency at the paper's size (lazy, 2 threads).
BENCHMARK(BM_Corpus)
    ->ArgNames({"naive", "particles", "candidates", "threads"})
    ->Args({0, 100, 20, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime()
    ->Iterations(1);
// The standing cylinder beside the box: the paper's size on 2 threads, and 25 x 5 on 1 thread.
BENCHMARK(BM_CorpusCylinder)
    ->ArgNames({"particles", "candidates", "threads"})
    ->Args({100, 20, 2})
    ->Args({25, 5, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
// Naive and lazy on the corpus in one run: the paper's size (several minutes), and the
// regression gate's 25 x 5 on 1 thread (bench/regression.py: in_episode_lazy_over_naive).
BENCHMARK(BM_CorpusRatio)
    ->ArgNames({"particles", "candidates", "threads"})
    ->Args({25, 5, 1})
    ->Args({100, 20, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
// Where lazy's in-episode time goes (1000 particles: some minutes).
BENCHMARK(BM_CorpusBreakdown)
    ->ArgNames({"particles", "candidates", "threads"})
    ->Args({100, 20, 2})
    ->Args({1000, 20, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
// The in-episode growth curves in N_p (the corpus resampled) and N_cand (lazy, 2 threads);
// 1000 x 20 is the large-belief row.
BENCHMARK(BM_Corpus)
    ->ArgNames({"naive", "particles", "candidates", "threads"})
    ->ArgsProduct({{0}, {250, 500, 1000, 2000}, {20}, {2}})
    ->ArgsProduct({{0}, {100}, {10, 40, 80}, {2}})
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime()
    ->Iterations(1);
// The planning budget at 100 x 20 on 2 threads, in seconds and in steps, beside the exact
// planner (the regret curve of docs/results.md), 1 s at 1,000 particles, and the regression gate's
// 25 x 5 on 1 thread in steps (bench/regression.py: budget_work_over_steps).
BENCHMARK(BM_CorpusBudget)
    ->ArgNames({"budget_ms", "by_steps", "particles", "candidates", "threads"})
    ->ArgsProduct({{100, 150, 250, 500}, {0, 1}, {100}, {20}, {2}})
    ->Args({1000, 0, 1000, 20, 2})
    ->Args({150, 1, 25, 5, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
// The leads' variants (lazy, 100 x 20, 2 threads, each with the default alongside).
BENCHMARK(BM_CorpusVariant)
    ->ArgName("variant")
    ->DenseRange(1, static_cast<int>(corpus_variants().size()) - 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

}  // namespace
