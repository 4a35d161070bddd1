// Expected weight entropy (Eq. 9-10): pairwise SIMD against its scalar reference, pairwise against
// grouped, the history variant against pairwise and against an explicit multi-step posterior.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "kernels/kernel_test_support.hpp"
#include "tbe/kernels/expected_entropy.hpp"
#include "tbe/kernels/likelihood.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tk = tbe::kernels;
using tk::Isa;
using tk::test::close;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEntropyAbs = 1e-14;

struct Case {
  std::vector<double> log_w0;   // (n)
  std::vector<double> p;        // (n)
  std::vector<std::uint8_t> z;  // (n)
};

// A predicted step: unnormalised prior with some zero weights, contact probabilities from the
// smooth model's range (or anywhere in (0, 1)), and each hypothesis' contact flag.
Case random_case(std::mt19937_64& g, std::size_t n) {
  Case c;
  c.log_w0.resize(n);
  c.p.resize(n);
  c.z.resize(n);
  const double offset = tk::test::uniform(g, -300.0, 300.0);
  const bool wide_p = tk::test::uniform(g, 0.0, 1.0) < 0.5;
  for (std::size_t i = 0; i < n; ++i) {
    c.log_w0[i] =
        tk::test::uniform(g, 0.0, 1.0) < 0.1 ? -kInf : offset + tk::test::uniform(g, -8.0, 0.0);
    c.p[i] = wide_p ? tk::test::uniform(g, 1e-6, 1.0 - 1e-6) : tk::test::uniform(g, 0.1, 0.5);
    c.z[i] = tk::test::uniform(g, 0.0, 1.0) < 0.4 ? 1 : 0;
  }
  if (n > 0) {
    c.log_w0[tk::test::uniform_index(g, 0, n - 1)] = offset;
  }
  return c;
}

double pairwise(const Case& c, Isa isa) {
  std::vector<double> scratch(tk::pairwise_scratch_size(c.log_w0.size()));
  return tk::expected_weight_entropy_pairwise(c.log_w0, c.p, c.z, scratch, isa);
}

double grouped(const Case& c, Isa isa) {
  return tk::expected_weight_entropy_grouped(c.log_w0, c.p, c.z, isa);
}

// History matrix after one step from log_w0 with the case's probabilities.
std::vector<double> one_step_history(const Case& c, Isa isa) {
  const std::size_t n = c.log_w0.size();
  std::vector<double> hyp(n * n);
  std::vector<double> ll1(n), ll0(n);
  for (std::size_t i = 0; i < n; ++i) {
    ll1[i] = std::log(c.p[i]);
    ll0[i] = std::log1p(-c.p[i]);
  }
  tk::history_reset(hyp, c.log_w0);
  tk::history_update(hyp, ll1, ll0, c.z, isa);
  return hyp;
}

void check_all_forms(const Case& c, Isa isa) {
  const double ref = pairwise(c, Isa::scalar);
  const double got = pairwise(c, isa);
  REQUIRE_MESSAGE(close(got, ref, 1e-12, kEntropyAbs), "pairwise isa ", tk::test::name(isa), " n ",
                  c.log_w0.size(), " got ", got, " ref ", ref);
  const double g_ref = grouped(c, Isa::scalar);
  const double g_got = grouped(c, isa);
  REQUIRE_MESSAGE(close(g_got, g_ref, 1e-12, kEntropyAbs), "grouped isa ", tk::test::name(isa),
                  " got ", g_got, " ref ", g_ref);
  REQUIRE_MESSAGE(close(g_ref, ref, 1e-12, kEntropyAbs), "grouped vs pairwise ", g_ref, " ", ref);
  const auto hyp = one_step_history(c, isa);
  const double h_ref = tk::expected_weight_entropy_history_scalar(hyp, c.log_w0);
  const double h_got = tk::expected_weight_entropy_history(hyp, c.log_w0, isa);
  REQUIRE_MESSAGE(close(h_got, h_ref, 1e-12, kEntropyAbs), "history isa ", tk::test::name(isa),
                  " got ", h_got, " ref ", h_ref);
  REQUIRE_MESSAGE(close(h_ref, ref, 1e-12, kEntropyAbs), "history vs pairwise ", h_ref, " ", ref);
}

}  // namespace

TEST_CASE("expected entropy: every form, SIMD and scalar, agrees at every length 1 .. 2w + 1") {
  auto g = tk::test::rng(31);
  for (const Isa isa : tk::test::simd_isas_here()) {
    const std::size_t w = tk::isa_lanes(isa);
    for (std::size_t n = 1; n <= 2 * w + 1; ++n) {
      for (int rep = 0; rep < 20; ++rep) {
        check_all_forms(random_case(g, n), isa);
      }
    }
  }
}

TEST_CASE("expected entropy: every form agrees on 10^4 random cases") {
  auto g = tk::test::rng(32);
  for (const Isa isa : tk::test::simd_isas_here()) {
    for (int c = 0; c < 10000; ++c) {
      check_all_forms(random_case(g, tk::test::uniform_index(g, 1, 40)), isa);
    }
  }
}

TEST_CASE("expected entropy: pairwise equals grouped to 1e-12 at the planner's sizes") {
  auto g = tk::test::rng(33);
  for (const std::size_t n : {15u, 100u, 1000u}) {
    for (int rep = 0; rep < 5; ++rep) {
      const Case c = random_case(g, n);
      for (const Isa isa : {Isa::scalar, Isa::best}) {
        const double pw = pairwise(c, isa);
        const double gr = grouped(c, isa);
        CHECK_MESSAGE(close(pw, gr, 1e-12), "n ", n, " pairwise ", pw, " grouped ", gr);
      }
    }
  }
}

TEST_CASE("expected entropy: the history variant after one step from uniform equals pairwise") {
  auto g = tk::test::rng(34);
  for (const std::size_t n : {1u, 5u, 15u, 100u}) {
    Case c = random_case(g, n);
    c.log_w0.assign(n, -std::log(static_cast<double>(n)));
    for (const Isa isa : tk::test::simd_isas_here()) {
      const auto hyp = one_step_history(c, isa);
      CHECK(close(tk::expected_weight_entropy_history(hyp, c.log_w0, isa), pairwise(c, Isa::scalar),
                  1e-12, kEntropyAbs));
    }
  }
}

TEST_CASE("expected entropy: the history variant over several steps is the explicit posterior") {
  // Three steps with distances turned into log-likelihoods by the smooth model; the reference
  // builds every hypothesis' posterior from the product of its likelihoods directly.
  auto g = tk::test::rng(35);
  const std::size_t n = 23;
  const int steps = 3;
  const Case c0 = random_case(g, n);
  std::vector<std::vector<double>> dist(steps, std::vector<double>(n));
  std::vector<std::vector<std::uint8_t>> z(steps, std::vector<std::uint8_t>(n));
  for (int k = 0; k < steps; ++k) {
    for (std::size_t i = 0; i < n; ++i) {
      dist[k][i] = tk::test::uniform(g, -0.001, 0.004);
      z[k][i] = dist[k][i] <= 0.0 ? 1 : 0;
    }
  }
  const tk::ContactModelParams params;
  for (const Isa isa : tk::test::simd_isas_here()) {
    std::vector<double> hyp(n * n);
    std::vector<double> ll1(n), ll0(n);
    tk::history_reset(hyp, c0.log_w0);
    for (int k = 0; k < steps; ++k) {
      tk::contact_log_likelihood(tk::ContactModel::smooth, params, true, dist[k], ll1, isa);
      tk::contact_log_likelihood(tk::ContactModel::smooth, params, false, dist[k], ll0, isa);
      tk::history_update(hyp, ll1, ll0, z[k], isa);
    }
    // Reference: w_hat_ij ∝ w0_i prod_k P(z_jk | x_ik), entropy in the linear domain.
    std::vector<double> p1(n);
    const double lse0 = tk::log_sum_exp_scalar(c0.log_w0);
    double expected = 0.0;
    for (std::size_t j = 0; j < n; ++j) {
      const double w0j = std::exp(c0.log_w0[j] - lse0);
      if (w0j == 0.0) {
        continue;
      }
      std::vector<double> u(n);
      double s = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        u[i] = std::exp(c0.log_w0[i] - lse0);
        for (int k = 0; k < steps; ++k) {
          tk::contact_probability_scalar(tk::ContactModel::smooth, params,
                                         std::span<const double>(&dist[k][i], 1),
                                         std::span<double>(&p1[i], 1));
          u[i] *= z[k][j] != 0 ? p1[i] : 1.0 - p1[i];
        }
        s += u[i];
      }
      double h = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        const double wi = u[i] / s;
        h -= wi > 0.0 ? wi * std::log(wi) : 0.0;
      }
      expected += w0j * h;
    }
    CHECK(close(tk::expected_weight_entropy_history(hyp, c0.log_w0, isa), expected, 1e-12));
    CHECK(close(tk::expected_weight_entropy_history_scalar(hyp, c0.log_w0), expected, 1e-12));
  }
}

TEST_CASE("expected entropy: hand-computed two-particle value") {
  // w0 = (1/2, 1/2), p = (0.5, 0.1), particle 0 in contact, particle 1 not.
  // z=1 posterior ∝ (0.5, 0.1) -> (5/6, 1/6); z=0 posterior ∝ (0.5, 0.9) -> (5/14, 9/14).
  const auto h2 = [](double a) { return -a * std::log(a) - (1 - a) * std::log(1 - a); };
  const double expected = 0.5 * h2(5.0 / 6.0) + 0.5 * h2(5.0 / 14.0);
  const Case c{{0.0, 0.0}, {0.5, 0.1}, {1, 0}};
  for (const Isa isa : tk::test::simd_isas_here()) {
    CHECK(pairwise(c, isa) == doctest::Approx(expected).epsilon(1e-14));
    CHECK(grouped(c, isa) == doctest::Approx(expected).epsilon(1e-14));
  }
  CHECK(pairwise(c, Isa::scalar) == doctest::Approx(expected).epsilon(1e-14));
}

TEST_CASE("expected entropy: one particle, zero weights, certain measurements") {
  for (const Isa isa : {Isa::scalar, Isa::best}) {
    // One particle: every posterior is that particle, entropy 0.
    const Case one{{-3.0}, {0.3}, {1}};
    CHECK(pairwise(one, isa) == 0.0);
    CHECK(grouped(one, isa) == 0.0);

    // A zero prior weight (-inf) is a particle that is not there.
    const Case with_zero{{0.0, -kInf, 0.0}, {0.5, 0.2, 0.1}, {1, 1, 0}};
    const Case without{{0.0, 0.0}, {0.5, 0.1}, {1, 0}};
    CHECK(close(pairwise(with_zero, isa), pairwise(without, isa), 1e-14));
    CHECK(close(grouped(with_zero, isa), grouped(without, isa), 1e-14));

    // p exactly 0 or 1 is allowed as long as every hypothesis stays possible.
    const Case certain{{0.0, 0.0, 0.0}, {1.0, 0.0, 0.5}, {1, 0, 1}};
    CHECK(close(pairwise(certain, isa), grouped(certain, isa), 1e-14));
    CHECK(std::isfinite(pairwise(certain, isa)));

    // An impossible hypothesis (contact measured, no particle can produce it) is an error.
    const Case impossible{{0.0, 0.0}, {0.0, 0.0}, {1, 0}};
    CHECK_THROWS_AS(pairwise(impossible, isa), std::domain_error);
    CHECK_THROWS_AS(grouped(impossible, isa), std::domain_error);

    // Out-of-range and NaN probabilities.
    const Case out_of_range{{0.0, 0.0}, {1.5, 0.2}, {1, 0}};
    CHECK_THROWS_AS(pairwise(out_of_range, isa), std::domain_error);
    CHECK_THROWS_AS(grouped(out_of_range, isa), std::domain_error);
    const Case nan_p{{0.0, 0.0}, {std::nan(""), 0.2}, {1, 0}};
    CHECK_THROWS_AS(pairwise(nan_p, isa), std::domain_error);
    CHECK_THROWS_AS(grouped(nan_p, isa), std::domain_error);
  }
}

TEST_CASE("expected entropy: bad sizes and all-zero priors throw std::invalid_argument") {
  const Case zero{{-kInf, -kInf}, {0.5, 0.1}, {1, 0}};
  const Case empty{{}, {}, {}};
  const Case ragged{{0.0, 0.0}, {0.5}, {1, 0}};
  for (const Isa isa : {Isa::scalar, Isa::best}) {
    CHECK_THROWS_AS(pairwise(zero, isa), std::invalid_argument);
    CHECK_THROWS_AS(grouped(zero, isa), std::invalid_argument);
    CHECK_THROWS_AS(pairwise(empty, isa), std::invalid_argument);
    CHECK_THROWS_AS(grouped(empty, isa), std::invalid_argument);
    CHECK_THROWS_AS(pairwise(ragged, isa), std::invalid_argument);
    CHECK_THROWS_AS(grouped(ragged, isa), std::invalid_argument);
    std::vector<double> small_scratch(3);
    const Case ok{{0.0, 0.0}, {0.5, 0.1}, {1, 0}};
    CHECK_THROWS_AS(tk::expected_weight_entropy_pairwise(ok.log_w0, ok.p, ok.z, small_scratch, isa),
                    std::invalid_argument);
    std::vector<double> hyp(3);
    CHECK_THROWS_AS(tk::expected_weight_entropy_history(hyp, ok.log_w0, isa),
                    std::invalid_argument);
    CHECK_THROWS_AS(tk::history_update(hyp, ok.p, ok.p, ok.z, isa), std::invalid_argument);
    std::vector<double> dead(4, -kInf);
    CHECK_THROWS_AS(tk::expected_weight_entropy_history(dead, ok.log_w0, isa), std::domain_error);
  }
  std::vector<double> hyp(3);
  CHECK_THROWS_AS(tk::history_reset(hyp, std::vector<double>{0.0, 0.0}), std::invalid_argument);
}
