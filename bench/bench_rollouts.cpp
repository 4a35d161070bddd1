// Rollout throughput on panda_box.xml with 1 and 2 threads (and their ratio, measured in one run).
// The filter update is in bench_filter.cpp.
//
//   tbe_bench_rollouts --benchmark_filter=Throughput   # steps/s, 1 and 2 threads
//   tbe_bench_rollouts --benchmark_filter=ThreadRatio  # t(1 thread) / t(2 threads), same run
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <ctime>
#include <numeric>
#include <string>
#include <thread>
#include <vector>

#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"

#include "support/panda_motions.hpp"
#include "support/panda_paths.hpp"

namespace {

using namespace tbe;

using bench::Motion;
using bench::motion;
using bench::paper_prior;
using bench::particle_specs;

const PandaScene& scene() {
  return test::panda_scene();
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
// ratio_2_over_1 is the wall-clock ratio of the rollout pool. What two threads can give depends on
// the machine: on a machine shared with other work Linux autogroup scheduling gives each session a
// fair share of the cores whatever its thread count, and two virtual CPUs that share a physical
// core (or its memory bandwidth) run MuJoCo well below twice as fast. So each repetition also
// times a reference of the same work without the pool's scheduling: the same rollouts, even ones
// and odd ones on two single-thread pools, on two plain threads at once or one after the other.
// machine_ratio_2_over_1 is that reference's ratio, the parallelism the machine gave this work
// during the run; efficiency = ratio_2_over_1 / machine_ratio_2_over_1 is the share of it the pool
// turned into speed-up. work_split = the rollouts of the pool's 2-thread runs / those its busiest
// slot ran (RolloutPool::tasks_per_slot): 2 when the threads share them evenly, 1 when one runs
// them all, however busy the other (a spinning worker counts nothing). cpu_split = the process's
// CPU time / the calling thread's during those runs, for comparison.
// register_ratio_2_over_1 is an arithmetic-only reference (no memory traffic) for comparison: it
// shows two cores where the rollouts' reference shows fewer when the CPUs share a core.
double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// A fixed amount of arithmetic on registers (a linear congruential walk): no memory traffic, no
// shared state, so two copies on two cores take exactly as long as one.
std::uint64_t reference_work(std::uint64_t rounds, std::uint64_t seed) {
  std::uint64_t x = seed;
  for (std::uint64_t i = 0; i < rounds; ++i)
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;
  return x;
}

// Wall seconds of 2 x `rounds` of reference work on one thread, or split over two.
double reference_seconds(std::uint64_t rounds, bool two_threads) {
  using clock = std::chrono::steady_clock;
  std::uint64_t r0 = 0, r1 = 0;
  const auto a = clock::now();
  if (two_threads) {
    std::thread other([&] { r1 = reference_work(rounds, 2); });
    r0 = reference_work(rounds, 1);
    other.join();
  } else {
    r0 = reference_work(rounds, 1);
    r1 = reference_work(rounds, 2);
  }
  const auto b = clock::now();
  benchmark::DoNotOptimize(r0 + r1);
  return std::chrono::duration<double>(b - a).count();
}

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void BM_ThreadRatio(benchmark::State& state) {
  RolloutPool pool1(scene().model, 1), pool2(scene().model, 2);
  RolloutPool pool_a(scene().model, 1), pool_b(scene().model, 1);
  PandaRollouts ro1(scene(), pool1), ro2(scene(), pool2);
  PandaRollouts ro_a(scene(), pool_a), ro_b(scene(), pool_b);
  const Motion& mo = motion(0);
  const auto specs = particle_specs(mo, paper_prior(32));
  std::vector<PandaRolloutSpec> even, odd;  // the reference's halves
  for (std::size_t i = 0; i < specs.size(); ++i) (i % 2 == 0 ? even : odd).push_back(specs[i]);
  PandaRolloutBuffers out, out_a, out_b;
  PandaRolloutOptions opt;
  using clock = std::chrono::steady_clock;
  const auto reference = [&](bool two_threads) {
    const auto a = clock::now();
    if (two_threads) {
      std::thread other([&] { ro_b.run(odd, opt, out_b); });
      ro_a.run(even, opt, out_a);
      other.join();
    } else {
      ro_a.run(even, opt, out_a);
      ro_b.run(odd, opt, out_b);
    }
    return std::chrono::duration<double>(clock::now() - a).count();
  };
  // The register reference's size: about as long as the 1-thread rollouts.
  const auto w = clock::now();
  ro1.run(specs, opt, out);
  const double one = std::chrono::duration<double>(clock::now() - w).count();
  constexpr std::uint64_t kProbe = 1 << 22;
  const double probe = reference_seconds(kProbe, false);
  const auto rounds = static_cast<std::uint64_t>(static_cast<double>(kProbe) * one / probe) + 1;
  double t1 = 0, t2 = 0, c1 = 0, c2 = 0, p2 = 0, m1 = 0, m2 = 0, r1 = 0, r2 = 0;
  double tasks = 0, busiest = 0;
  for (auto _ : state) {
    const double ca = thread_cpu_seconds();
    const auto a = clock::now();
    ro1.run(specs, opt, out);
    const auto b = clock::now();
    const double cb = thread_cpu_seconds();
    const double pb = process_cpu_seconds();
    ro2.run(specs, opt, out);
    const auto c = clock::now();
    const double cc = thread_cpu_seconds();
    const double pc = process_cpu_seconds();
    const auto per_slot = pool2.tasks_per_slot();
    tasks += static_cast<double>(std::accumulate(per_slot.begin(), per_slot.end(), 0.0));
    busiest += static_cast<double>(*std::max_element(per_slot.begin(), per_slot.end()));
    m1 += reference(false);
    m2 += reference(true);
    r1 += reference_seconds(rounds, false);
    r2 += reference_seconds(rounds, true);
    t1 += std::chrono::duration<double>(b - a).count();
    t2 += std::chrono::duration<double>(c - b).count();
    c1 += cb - ca;
    c2 += cc - cb;
    p2 += pc - pb;
  }
  const double steps = static_cast<double>(specs.size() * mo.tr.steps() * state.iterations());
  state.counters["steps_per_s_1"] = steps / t1;
  state.counters["steps_per_s_2"] = steps / t2;
  state.counters["ratio_2_over_1"] = t1 / t2;
  state.counters["cpu_steps_per_s_1"] = steps / c1;
  state.counters["cpu_ratio_2_over_1"] = c1 / c2;
  state.counters["work_split"] = tasks / busiest;
  state.counters["cpu_split"] = p2 / c2;
  state.counters["machine_ratio_2_over_1"] = m1 / m2;
  state.counters["register_ratio_2_over_1"] = r1 / r2;
  state.counters["efficiency"] = (t1 / t2) / (m1 / m2);
}
BENCHMARK(BM_ThreadRatio)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);

}  // namespace
