// Instruction counts of the small kernels under callgrind, for the benchmark regression check
// (bench/regression.py). Runs one kernel `reps` times on fixed inputs with N_p = 100, collecting
// only around those calls, so that callgrind's total is the kernel's own instruction count:
//   valgrind --tool=callgrind --collect-atstart=no tbe_bench_icount KERNEL ISA
// KERNEL: weight_entropy | pairwise | grouped | likelihood; ISA: scalar | sse2 (the x86-64
// baseline every machine has, so the counts do not depend on the CPU; valgrind does not run
// AVX-512). Outside callgrind it just runs.
#include <valgrind/callgrind.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "tbe/kernels/expected_entropy.hpp"
#include "tbe/kernels/likelihood.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tk = tbe::kernels;

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr,
                 "usage: tbe_bench_icount weight_entropy|pairwise|grouped|likelihood "
                 "scalar|sse2\n");
    return 2;
  }
  const std::string kernel = argv[1], isa_name = argv[2];
  if (isa_name != "scalar" && isa_name != "sse2") {
    std::fprintf(stderr, "tbe_bench_icount: ISA must be scalar or sse2\n");
    return 2;
  }
  const tk::Isa isa = isa_name == "scalar" ? tk::Isa::scalar : tk::Isa::sse2;
  constexpr std::size_t n = 100;
  constexpr int reps = 50;
  // Fixed inputs (no RNG: the same on every machine).
  std::vector<double> log_w(n), distance(n), p(n), out(n), scratch(tk::pairwise_scratch_size(n));
  std::vector<std::uint8_t> z(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i);
    log_w[i] = -std::fmod(t * 0.37, 4.0);
    distance[i] = -0.002 + std::fmod(t * 0.00123, 0.012);
    z[i] = distance[i] <= 0 ? 1 : 0;
  }
  const tk::ContactModelParams params;
  tk::contact_probability_scalar(tk::ContactModel::smooth, params, distance, p);
  if (kernel != "weight_entropy" && kernel != "pairwise" && kernel != "grouped" &&
      kernel != "likelihood") {
    std::fprintf(stderr, "tbe_bench_icount: unknown kernel '%s'\n", kernel.c_str());
    return 2;
  }
  double sink = 0;
  const auto call = [&] {
    if (kernel == "weight_entropy") {
      sink += tk::weight_entropy(log_w, isa);
    } else if (kernel == "pairwise") {
      sink += tk::expected_weight_entropy_pairwise(log_w, p, z, scratch, isa);
    } else if (kernel == "grouped") {
      sink += tk::expected_weight_entropy_grouped(log_w, p, z, isa);
    } else {
      tk::contact_log_likelihood(tk::ContactModel::smooth, params, true, distance, out, isa);
      sink += out[n / 2];
    }
  };
  call();  // outside the count: one-time dispatch set-up (CPU detection)
  CALLGRIND_TOGGLE_COLLECT;
  for (int r = 0; r < reps; ++r) call();
  CALLGRIND_TOGGLE_COLLECT;
  std::printf("%s %s %.17g\n", kernel.c_str(), isa_name.c_str(), sink);
  return 0;
}
