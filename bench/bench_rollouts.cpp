// Rollout throughput on panda_box.xml with 1 and 2 threads (and their ratio, measured in one run),
// and one particle-filter update (predict + update + resample) for N_p = 100 after 2 s of executed
// motion, lazy and naive prediction.
//
//   tbe_bench_rollouts --benchmark_filter=Throughput   # steps/s, 1 and 2 threads
//   tbe_bench_rollouts --benchmark_filter=ThreadRatio  # t(1 thread) / t(2 threads), same run
//   tbe_bench_rollouts --benchmark_filter=FilterStep   # ms per filter update
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <ctime>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/belief.hpp"
#include "tbe/engine/inverse_kinematics.hpp"
#include "tbe/engine/particle_filter.hpp"
#include "tbe/engine/rollout_pool.hpp"
#include "tbe/engine/scene.hpp"

namespace {

using namespace tbe;

const PandaScene& scene() {
  static const PandaScene s = PandaScene::load(std::string(TBE_SCENE_DIR) + "/panda_box.xml");
  return s;
}

// A fingers-down tcp path through `points` (IK every 5 mm, joint-linear in between), each segment
// timed with a smoothstep profile over `seconds`; closed fingers.
JointTrajectory cartesian_path(const std::vector<std::array<double, 3>>& points,
                               const std::vector<double>& seconds, JointState& start) {
  const mjModel& m = *scene().model;
  mjData* d = mj_makeData(&m);
  ArmConfig q{0, -0.785, 0, -2.356, 0, 1.571, 0.785};
  std::vector<ArmConfig> knots;
  std::vector<std::size_t> seg;
  auto solve = [&](const std::array<double, 3>& p) {
    IkTarget t;
    t.position = p;
    t.orientation = TcpOrientation::down_fixed_yaw;
    q = solve_ik(m, *d, scene().index, t, q, IkConfig{}, Rng(7)).q;
    return q;
  };
  knots.push_back(solve(points[0]));
  for (std::size_t s = 1; s < points.size(); ++s) {
    seg.push_back(knots.size() - 1);
    double len = 0;
    for (int a = 0; a < 3; ++a) len += std::pow(points[s][a] - points[s - 1][a], 2);
    const int n = std::max(1, static_cast<int>(std::sqrt(len) / 0.005));
    for (int k = 1; k <= n; ++k) {
      std::array<double, 3> p{};
      for (int a = 0; a < 3; ++a)
        p[a] = points[s - 1][a] + (points[s][a] - points[s - 1][a]) * k / n;
      knots.push_back(solve(p));
    }
  }
  seg.push_back(knots.size() - 1);
  mj_deleteData(d);
  JointTrajectory tr;
  tr.dt = m.opt.timestep;
  tr.finger_width = 0.0;
  for (std::size_t s = 0; s + 1 < seg.size(); ++s) {
    const double a = static_cast<double>(seg[s]), b = static_cast<double>(seg[s + 1]);
    const auto per_seg = static_cast<std::size_t>(std::lround(seconds[s] / tr.dt));
    for (std::size_t k = 0; k < per_seg; ++k) {
      const double t = static_cast<double>(k + 1) / static_cast<double>(per_seg);
      const double u = a + (b - a) * t * t * (3 - 2 * t);
      const std::size_t i0 = std::min(static_cast<std::size_t>(u), knots.size() - 2);
      const double f = u - static_cast<double>(i0);
      for (int j = 0; j < kArmDof; ++j)
        tr.q.push_back(knots[i0][j] * (1 - f) + knots[i0 + 1][j] * f);
    }
  }
  tr.dq.assign(tr.q.size(), 0.0);
  for (std::size_t k = 1; k + 1 < tr.steps(); ++k) {
    for (int j = 0; j < kArmDof; ++j) {
      tr.dq[k * kArmDof + j] =
          (tr.q[(k + 1) * kArmDof + j] - tr.q[(k - 1) * kArmDof + j]) / (2 * tr.dt);
    }
  }
  start = JointState{};
  start.q = knots.front();
  return tr;
}

// Executed motions: a path that comes down from above the robot's front to behind the box in
// 1.25 s and then pushes (rising) through the default box, the true box at (0.5, 0).
//  - push: the first 2 s, second segment 1.25 s: the hand meets the true box about 1.45 s in
//    and pushes it for the last 0.55 s (a worst case: most of one mode is pushed for long);
//  - touch: second segment 1.6 s, cut 50 ms after the first true contact (about 2 s in), as a
//    robot that stops on the contact signal would.
struct Motion {
  JointState start;
  JointTrajectory tr;
};

const Pose kTruth{{0.5, 0.0, 0.03}, {1, 0, 0, 0}};

// The contact signal of the true box at every measurement (10 ms): (K).
std::vector<std::uint8_t> truth_contacts(const Motion& mo) {
  RolloutPool pool(scene().model, 1);
  PandaRollouts ro(scene(), pool);
  PandaRolloutBuffers out;
  const PandaRolloutSpec truth{&mo.tr, 0, mo.start, kTruth};
  ro.run({&truth, 1}, {}, out);
  std::vector<std::uint8_t> z;
  for (std::size_t j = 1; j < out.samples; ++j) z.push_back(out.contact_at(0, j) ? 1 : 0);
  return z;
}

const Motion& motion(int which) {
  static const Motion push = [] {
    Motion r;
    r.tr = cartesian_path({{0.25, 0.0, 0.25}, {0.38, 0.0, 0.03}, {0.53, 0.0, 0.05}}, {1.25, 1.25},
                          r.start)
               .prefix(2000);
    return r;
  }();
  static const Motion touch = [] {
    Motion r;
    r.tr = cartesian_path({{0.25, 0.0, 0.25}, {0.38, 0.0, 0.03}, {0.53, 0.0, 0.05}}, {1.25, 1.6},
                          r.start);
    const auto z = truth_contacts(r);
    const auto first = static_cast<std::size_t>(std::find(z.begin(), z.end(), 1) - z.begin());
    r.tr = r.tr.prefix(std::min(r.tr.steps(), (first + 1 + 5) * 10));
    return r;
  }();
  return which == 0 ? push : touch;
}

// The paper's prior: two modes 0.15 m apart, sigma_pos 0.05 m, sigma_yaw 0.4 rad.
Belief paper_prior(std::size_t n) {
  PriorConfig cfg;
  cfg.modes = {Pose{{0.5, 0.0, 0.03}, {1, 0, 0, 0}}, Pose{{0.5, 0.15, 0.03}, {1, 0, 0, 0}}};
  return sample_prior(cfg, n, Rng(2024));
}

std::vector<PandaRolloutSpec> particle_specs(const Motion& mo, const Belief& b) {
  std::vector<PandaRolloutSpec> specs;
  for (std::size_t i = 0; i < b.size(); ++i) specs.push_back({&mo.tr, 0, mo.start, b.pose(i)});
  return specs;
}

// Full-physics rollouts of 32 particles of the prior over the 2 s motion (naive mode: no early
// stop), steps/s over the whole batch.
void BM_RolloutThroughput(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  RolloutPool pool(scene().model, threads);
  PandaRollouts ro(scene(), pool);
  const Motion& mo = motion(0);
  const auto specs = particle_specs(mo, paper_prior(32));
  PandaRolloutBuffers out;
  PandaRolloutOptions opt;
  for (auto _ : state) {
    ro.run(specs, opt, out);
    benchmark::DoNotOptimize(out.final_box_pose.data());
  }
  const double steps = static_cast<double>(specs.size() * mo.tr.steps());
  state.counters["steps_per_s"] = benchmark::Counter(
      steps * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RolloutThroughput)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The 2-thread speed-up, timed alternately in one run so that machine drift cancels.
// ratio_2_over_1 is the wall-clock ratio. On a machine shared with other work (Linux autogroup
// scheduling gives each session a fair share of the cores whatever its thread count) it cannot
// show the speed-up, so cpu_ratio_2_over_1 also reports 1-thread CPU time / the calling thread's
// CPU time with 2 threads: the speed-up on two dedicated cores if the two threads share the work
// evenly (work stealing over chunks of one rollout), including the pool's overhead.
double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void BM_ThreadRatio(benchmark::State& state) {
  RolloutPool pool1(scene().model, 1), pool2(scene().model, 2);
  PandaRollouts ro1(scene(), pool1), ro2(scene(), pool2);
  const Motion& mo = motion(0);
  const auto specs = particle_specs(mo, paper_prior(32));
  PandaRolloutBuffers out;
  PandaRolloutOptions opt;
  double t1 = 0, t2 = 0, c1 = 0, c2 = 0;
  using clock = std::chrono::steady_clock;
  for (auto _ : state) {
    const double ca = thread_cpu_seconds();
    const auto a = clock::now();
    ro1.run(specs, opt, out);
    const auto b = clock::now();
    const double cb = thread_cpu_seconds();
    ro2.run(specs, opt, out);
    const auto c = clock::now();
    const double cc = thread_cpu_seconds();
    t1 += std::chrono::duration<double>(b - a).count();
    t2 += std::chrono::duration<double>(c - b).count();
    c1 += cb - ca;
    c2 += cc - cb;
  }
  const double steps = static_cast<double>(specs.size() * mo.tr.steps() * state.iterations());
  state.counters["steps_per_s_1"] = steps / t1;
  state.counters["steps_per_s_2"] = steps / t2;
  state.counters["ratio_2_over_1"] = t1 / t2;
  state.counters["cpu_steps_per_s_1"] = steps / c1;
  state.counters["cpu_ratio_2_over_1"] = c1 / c2;
}
BENCHMARK(BM_ThreadRatio)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);

// One filter update (predict + update + resample) for N_p = 100 of the paper's prior after one of
// the motions, with the measurements of the true box.
void BM_FilterStep(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const bool naive = state.range(1) != 0;
  const Motion& mo = motion(static_cast<int>(state.range(2)));
  const bool hinted = state.range(3) != 0;
  RolloutPool pool(scene().model, threads);
  ParticleFilterConfig cfg;
  cfg.mode = naive ? PredictMode::naive : PredictMode::lazy;
  ParticleFilter pf(scene(), pool, cfg);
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
// planner's arm-only rollout).
BENCHMARK(BM_FilterStep)
    ->ArgNames({"threads", "naive", "motion", "hint"})
    ->Args({1, 0, 1, 0})
    ->Args({2, 0, 1, 0})
    ->Args({2, 0, 1, 1})
    ->Args({2, 1, 1, 0})
    ->Args({1, 0, 0, 0})
    ->Args({2, 0, 0, 0})
    ->Args({2, 0, 0, 1})
    ->Args({2, 1, 0, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(1.0);

}  // namespace
