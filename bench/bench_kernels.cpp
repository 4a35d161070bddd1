// Google Benchmark suite of the numeric kernels: every kernel at N_p in {15, 100, 1000}, the
// scalar reference and the dispatched SIMD path as separate benchmarks of one run, so that ratios
// come from the same machine state. items/s counts the elements one call processes (particles;
// particle pairs for the O(N_p^2) kernels). The dispatched instruction set is in the context
// ("tbe_isa").
//
//   tbe_bench_kernels --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "tbe/kernels/expected_entropy.hpp"
#include "tbe/kernels/isa.hpp"
#include "tbe/kernels/likelihood.hpp"
#include "tbe/kernels/uniform_kernel.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace {

namespace tk = tbe::kernels;
using tk::Isa;

// A predicted step of the planner: distances around the smooth model's 1 mm scale, the
// resulting contact probabilities and flags, an unnormalised prior, entropy coordinates.
struct Inputs {
  std::vector<double> distance;             // (n) m
  std::vector<double> p_contact;            // (n)
  std::vector<std::uint8_t> z;              // (n)
  std::vector<double> log_w0;               // (n)
  std::vector<double> ll1, ll0;             // (n) log P(z=1 | x), log P(z=0 | x)
  std::vector<std::vector<double>> coords;  // (3) x (n): x, y, scaled yaw

  explicit Inputs(std::size_t n) : distance(n), p_contact(n), z(n), log_w0(n), ll1(n), ll0(n) {
    std::mt19937_64 g(42 + n);
    std::uniform_real_distribution<double> dist(-0.002, 0.01);
    std::uniform_real_distribution<double> lw(-4.0, 0.0);
    std::normal_distribution<double> pos(0.0, 0.05);
    for (std::size_t i = 0; i < n; ++i) {
      distance[i] = dist(g);
      z[i] = distance[i] <= 0.0 ? 1 : 0;
      log_w0[i] = lw(g);
    }
    const tk::ContactModelParams params;
    tk::contact_probability_scalar(tk::ContactModel::smooth, params, distance, p_contact);
    tk::contact_log_likelihood_scalar(tk::ContactModel::smooth, params, true, distance, ll1);
    tk::contact_log_likelihood_scalar(tk::ContactModel::smooth, params, false, distance, ll0);
    coords.assign(3, std::vector<double>(n));
    for (auto& c : coords) {
      for (auto& v : c) {
        v = pos(g) + (g() % 2 == 0 ? 0.0 : 0.2);  // two modes
      }
    }
  }
};

// Registered before main so that the run's context (printed first) names the dispatched set.
const bool kIsaInContext = [] {
  benchmark::AddCustomContext("tbe_isa", tk::dispatched_isa_name());
  return true;
}();

std::size_t n_of(const benchmark::State& state) {
  return static_cast<std::size_t>(state.range(0));
}

void items(benchmark::State& state, std::size_t per_call) {
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(per_call));
}

void BM_ContactProbabilitySmooth(benchmark::State& state, Isa isa) {
  const Inputs in(n_of(state));
  std::vector<double> out(in.distance.size());
  for (auto _ : state) {
    tk::contact_probability(tk::ContactModel::smooth, {}, in.distance, out, isa);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  items(state, in.distance.size());
}

void BM_ContactLogLikelihoodSmooth(benchmark::State& state, Isa isa) {
  const Inputs in(n_of(state));
  std::vector<double> out(in.distance.size());
  for (auto _ : state) {
    tk::contact_log_likelihood(tk::ContactModel::smooth, {}, true, in.distance, out, isa);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  items(state, in.distance.size());
}

void BM_ContactLogLikelihoodBinary(benchmark::State& state, Isa isa) {
  const Inputs in(n_of(state));
  std::vector<double> out(in.distance.size());
  for (auto _ : state) {
    tk::contact_log_likelihood(tk::ContactModel::binary, {}, true, in.distance, out, isa);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  items(state, in.distance.size());
}

void BM_LogSumExp(benchmark::State& state, Isa isa) {
  const Inputs in(n_of(state));
  for (auto _ : state) {
    benchmark::DoNotOptimize(tk::log_sum_exp(in.log_w0, isa));
  }
  items(state, in.log_w0.size());
}

void BM_WeightEntropy(benchmark::State& state, Isa isa) {
  const Inputs in(n_of(state));
  for (auto _ : state) {
    benchmark::DoNotOptimize(tk::weight_entropy(in.log_w0, isa));
  }
  items(state, in.log_w0.size());
}

void BM_ExpectedEntropyPairwise(benchmark::State& state, Isa isa) {
  const Inputs in(n_of(state));
  const std::size_t n = in.log_w0.size();
  std::vector<double> scratch(tk::pairwise_scratch_size(n));
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        tk::expected_weight_entropy_pairwise(in.log_w0, in.p_contact, in.z, scratch, isa));
  }
  items(state, n * n);
}

void BM_ExpectedEntropyGrouped(benchmark::State& state, Isa isa) {
  const Inputs in(n_of(state));
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        tk::expected_weight_entropy_grouped(in.log_w0, in.p_contact, in.z, isa));
  }
  items(state, in.log_w0.size());
}

void BM_HistoryUpdate(benchmark::State& state, Isa isa) {
  const Inputs in(n_of(state));
  const std::size_t n = in.log_w0.size();
  std::vector<double> hyp(n * n);
  tk::history_reset(hyp, in.log_w0);
  for (auto _ : state) {
    tk::history_update(hyp, in.ll1, in.ll0, in.z, isa);
    benchmark::DoNotOptimize(hyp.data());
    benchmark::ClobberMemory();
  }
  items(state, n * n);
}

void BM_ExpectedEntropyHistory(benchmark::State& state, Isa isa) {
  const Inputs in(n_of(state));
  const std::size_t n = in.log_w0.size();
  std::vector<double> hyp(n * n);
  tk::history_reset(hyp, in.log_w0);
  tk::history_update(hyp, in.ll1, in.ll0, in.z, Isa::scalar);
  for (auto _ : state) {
    benchmark::DoNotOptimize(tk::expected_weight_entropy_history(hyp, in.log_w0, isa));
  }
  items(state, n * n);
}

void BM_UniformKernel(benchmark::State& state, Isa isa) {
  const Inputs in(n_of(state));
  const std::size_t n = in.log_w0.size();
  const std::vector<const double*> cols = {in.coords[0].data(), in.coords[1].data(),
                                           in.coords[2].data()};
  std::vector<double> omega(3);
  std::vector<double> scratch(tk::uniform_kernel_scratch_size(n, 3));
  for (auto _ : state) {
    tk::uniform_kernel(cols, n, tk::kDefaultRho, omega, scratch, isa);
    benchmark::DoNotOptimize(omega.data());
    benchmark::ClobberMemory();
  }
  items(state, n * n);
}

#define TBE_BENCH_KERNEL(fn)                                                \
  BENCHMARK_CAPTURE(fn, scalar, Isa::scalar)->Arg(15)->Arg(100)->Arg(1000); \
  BENCHMARK_CAPTURE(fn, simd, Isa::best)->Arg(15)->Arg(100)->Arg(1000)

TBE_BENCH_KERNEL(BM_ContactProbabilitySmooth);
TBE_BENCH_KERNEL(BM_ContactLogLikelihoodSmooth);
TBE_BENCH_KERNEL(BM_ContactLogLikelihoodBinary);
TBE_BENCH_KERNEL(BM_LogSumExp);
TBE_BENCH_KERNEL(BM_WeightEntropy);
TBE_BENCH_KERNEL(BM_ExpectedEntropyPairwise);
TBE_BENCH_KERNEL(BM_ExpectedEntropyGrouped);
TBE_BENCH_KERNEL(BM_HistoryUpdate);
TBE_BENCH_KERNEL(BM_ExpectedEntropyHistory);
TBE_BENCH_KERNEL(BM_UniformKernel);

}  // namespace
