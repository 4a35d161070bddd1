// Log-sum-exp and weight entropy: SIMD against the scalar reference, closed forms, zero weights.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "kernels/kernel_test_support.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tk = tbe::kernels;
using tk::Isa;
using tk::test::close;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEntropyAbs = 1e-14;  // absolute floor for entropies near 0, see close()

// Unnormalised log-weights over several orders of magnitude, a few exactly zero (-inf), shifted
// by an arbitrary offset (normalisation must not care).
std::vector<double> random_log_weights(std::mt19937_64& g, std::size_t n) {
  std::vector<double> lw(n);
  const double offset = tk::test::uniform(g, -800.0, 800.0);
  for (auto& v : lw) {
    v = tk::test::uniform(g, 0.0, 1.0) < 0.1 ? -kInf : offset + tk::test::uniform(g, -30.0, 5.0);
  }
  if (n > 0) {
    lw[tk::test::uniform_index(g, 0, n - 1)] = offset;  // at least one positive weight
  }
  return lw;
}

void check_against_scalar(Isa isa, const std::vector<double>& lw) {
  const double lse_ref = tk::log_sum_exp_scalar(lw);
  const double lse_got = tk::log_sum_exp(lw, isa);
  REQUIRE_MESSAGE(close(lse_got, lse_ref), "lse isa ", tk::test::name(isa), " n ", lw.size(),
                  " got ", lse_got, " ref ", lse_ref);
  if (lw.empty()) {
    return;
  }
  const double h_ref = tk::weight_entropy_scalar(lw);
  const double h_got = tk::weight_entropy(lw, isa);
  REQUIRE_MESSAGE(close(h_got, h_ref, 1e-12, kEntropyAbs), "H isa ", tk::test::name(isa), " n ",
                  lw.size(), " got ", h_got, " ref ", h_ref);
}

}  // namespace

TEST_CASE("weight entropy: SIMD equals scalar at every length 0 .. 2 width + 1") {
  auto g = tk::test::rng(21);
  for (const Isa isa : tk::test::simd_isas_here()) {
    const std::size_t w = tk::isa_lanes(isa);
    for (std::size_t n = 0; n <= 2 * w + 1; ++n) {
      for (int rep = 0; rep < 20; ++rep) {
        check_against_scalar(isa, random_log_weights(g, n));
      }
    }
  }
}

TEST_CASE("weight entropy: SIMD equals scalar on 10^4 random cases") {
  auto g = tk::test::rng(22);
  for (const Isa isa : tk::test::simd_isas_here()) {
    for (int c = 0; c < 10000; ++c) {
      check_against_scalar(isa, random_log_weights(g, tk::test::uniform_index(g, 1, 200)));
    }
  }
}

TEST_CASE("weight entropy: uniform weights give log N, whatever their scale") {
  for (const std::size_t n : {1u, 2u, 3u, 7u, 15u, 100u, 1000u, 4097u}) {
    for (const double level : {0.0, -700.0, 700.0}) {
      const std::vector<double> lw(n, level);
      for (const Isa isa : {Isa::scalar, Isa::best}) {
        CHECK(tk::weight_entropy(lw, isa) ==
              doctest::Approx(std::log(static_cast<double>(n))).epsilon(1e-13).scale(1.0));
        CHECK(tk::log_sum_exp(lw, isa) ==
              doctest::Approx(level + std::log(static_cast<double>(n))).epsilon(1e-14));
      }
    }
  }
}

TEST_CASE("weight entropy: -inf log-weights are weights of exactly zero (0 log 0 = 0)") {
  const std::vector<double> lw = {-kInf, 0.0, -kInf, 0.0, -kInf};
  const std::vector<double> one = {-kInf, -kInf, 3.0, -kInf};
  const std::vector<double> none = {-kInf, -kInf};
  for (const Isa isa : tk::test::simd_isas_here()) {
    CHECK(tk::weight_entropy(lw, isa) == doctest::Approx(std::log(2.0)).epsilon(1e-15));
    CHECK(tk::weight_entropy(one, isa) == 0.0);
    CHECK(tk::log_sum_exp(none, isa) == -kInf);
    CHECK(tk::log_sum_exp(std::vector<double>{}, isa) == -kInf);
    CHECK_THROWS_AS(tk::weight_entropy(none, isa), std::invalid_argument);
    CHECK_THROWS_AS(tk::weight_entropy(std::vector<double>{}, isa), std::invalid_argument);
  }
  CHECK(tk::weight_entropy_scalar(lw) == doctest::Approx(std::log(2.0)).epsilon(1e-15));
  CHECK_THROWS_AS(tk::weight_entropy_scalar(none), std::invalid_argument);
}

TEST_CASE("weight entropy: closed form of two weights, no overflow at large log-weights") {
  // w = (1/4, 3/4): H = -(1/4) log(1/4) - (3/4) log(3/4).
  const double expected = -0.25 * std::log(0.25) - 0.75 * std::log(0.75);
  const std::vector<double> lw = {1000.0 + std::log(1.0), 1000.0 + std::log(3.0)};
  for (const Isa isa : tk::test::simd_isas_here()) {
    CHECK(tk::weight_entropy(lw, isa) == doctest::Approx(expected).epsilon(1e-14));
    CHECK(tk::log_sum_exp(lw, isa) == doctest::Approx(1000.0 + std::log(4.0)).epsilon(1e-15));
  }
}

TEST_CASE("weight entropy: weights down to and below exp(-708) relative to the largest") {
  // The SIMD exp flushes exp(t) for t < -708 (below 3.3e-308) to 0; such weights change neither
  // the sum nor the entropy at double precision.
  const std::vector<double> lw = {0.0,    -1.0,   -300.0, -700.0, -707.9,
                                  -708.1, -745.0, -800.0, -1e300};
  const double ref_h = tk::weight_entropy_scalar(lw);
  const double ref_lse = tk::log_sum_exp_scalar(lw);
  for (const Isa isa : tk::test::simd_isas_here()) {
    CHECK(close(tk::weight_entropy(lw, isa), ref_h, 1e-14));
    CHECK(close(tk::log_sum_exp(lw, isa), ref_lse, 1e-15));
  }
  // Against a long-double evaluation of the same sum.
  long double s = 0.0L;
  long double t = 0.0L;
  for (const double v : lw) {
    const long double e = std::exp(static_cast<long double>(v));
    s += e;
    t += e > 0.0L ? e * static_cast<long double>(v) : 0.0L;
  }
  CHECK(close(ref_h, static_cast<double>(std::log(s) - t / s), 1e-14));
}

TEST_CASE("weight entropy: NaN log-weights propagate") {
  const std::vector<double> lw = {0.0, std::numeric_limits<double>::quiet_NaN(), 0.0};
  for (const Isa isa : {Isa::scalar, Isa::best}) {
    CHECK(std::isnan(tk::weight_entropy(lw, isa)));
    CHECK(std::isnan(tk::log_sum_exp(lw, isa)));
  }
}
