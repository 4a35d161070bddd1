// The paper's Fig. 4 experiment (engine/entropy_validation): the ground-truth entropies against
// Monte Carlo estimates, the Gamma sampler's moments, digamma against reference values, the
// mixture quadrature's convergence and limits, Spearman's rank correlation with ties, and the
// issue's requirement: Spearman(ground truth, H_upper) >= 0.95 on each family.
#include <doctest/doctest.h>

#include <algorithm>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <vector>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/experiments/entropy_validation.hpp"
#include "tbe/kernels/uniform_kernel.hpp"

namespace {

using tbe::EntropyFamily;
using tbe::EntropyFamilyParams;

struct MeanAndError {
  double mean = 0.0;
  double standard_error = 0.0;
};

MeanAndError mean_and_error(const std::vector<double>& v) {
  double s = 0.0, s2 = 0.0;
  for (const double x : v) {
    s += x;
    s2 += x * x;
  }
  const double n = static_cast<double>(v.size());
  const double mean = s / n;
  const double var = (s2 - n * mean * mean) / (n - 1.0);
  return {mean, std::sqrt(var / n)};
}

// -mean log p over n samples of family f at beta: a Monte Carlo estimate of its entropy.
MeanAndError monte_carlo_entropy(EntropyFamily f, const EntropyFamilyParams& p, double beta,
                                 std::size_t n, std::uint64_t seed) {
  tbe::Rng rng(seed);
  std::vector<double> xs(n), ys(n), neg_log_p(n);
  tbe::sample_family(f, p, beta, rng, xs, ys);
  for (std::size_t i = 0; i < n; ++i) {
    neg_log_p[i] = -tbe::log_density(f, p, beta, xs[i], ys[i]);
  }
  return mean_and_error(neg_log_p);
}

}  // namespace

TEST_CASE("digamma matches reference values and its recurrence") {
  // Reference values from mpmath at 30 digits.
  CHECK(tbe::digamma(1.0) == doctest::Approx(-0.57721566490153286061).epsilon(1e-14));
  CHECK(tbe::digamma(0.5) == doctest::Approx(-1.9635100260214234795).epsilon(1e-14));
  CHECK(tbe::digamma(0.001) == doctest::Approx(-1000.5755719318103005).epsilon(1e-14));
  CHECK(tbe::digamma(3.7) == doctest::Approx(1.1671535393615113859).epsilon(1e-14));
  CHECK(tbe::digamma(12.25) == doctest::Approx(2.4641546551853689558).epsilon(1e-14));
  CHECK(tbe::digamma(150.0) == doctest::Approx(5.00729825707567927).epsilon(1e-14));
  // psi(n) = -gamma + sum_{j < n} 1/j.
  double harmonic = 0.0;
  for (int n = 1; n <= 30; ++n) {
    CHECK(tbe::digamma(n) == doctest::Approx(harmonic - std::numbers::egamma).epsilon(1e-13));
    harmonic += 1.0 / n;
  }
  for (const double x : {0.013, 0.77, 2.5, 9.99, 10.0, 41.3}) {
    CHECK(tbe::digamma(x + 1.0) - tbe::digamma(x) == doctest::Approx(1.0 / x).epsilon(1e-12));
  }
  CHECK(std::isnan(tbe::digamma(0.0)));
  CHECK(std::isnan(tbe::digamma(-1.5)));
}

TEST_CASE("the Gamma sampler has mean k / rate and variance k / rate^2") {
  constexpr std::size_t n = 200000;
  std::uint64_t stream = 0;
  for (const double shape : {0.3, 1.0, 2.0, 7.5}) {
    for (const double rate : {0.25, 4.0}) {
      tbe::Rng rng = tbe::Rng(11).split(stream++);
      std::vector<double> draws(n);
      std::size_t non_positive = 0;
      for (double& d : draws) {
        d = tbe::sample_gamma(rng, shape, rate);
        non_positive += d > 0.0 ? 0 : 1;
      }
      CHECK(non_positive == 0);
      const double mean = shape / rate, var = shape / (rate * rate);
      const auto m = mean_and_error(draws);
      double s2 = 0.0;
      for (const double d : draws) s2 += (d - mean) * (d - mean);
      const double sample_var = s2 / static_cast<double>(n);
      // Standard error of the variance: var * sqrt((2 + excess kurtosis) / n), kurtosis 6 / k.
      const double var_error = var * std::sqrt((2.0 + 6.0 / shape) / static_cast<double>(n));
      INFO("shape ", shape, " rate ", rate);
      CHECK(std::abs(m.mean - mean) < 5.0 * std::sqrt(var / static_cast<double>(n)));
      CHECK(std::abs(sample_var - var) < 5.0 * var_error);
    }
  }
}

TEST_CASE("analytic and integrated entropies agree with Monte Carlo estimates") {
  constexpr std::size_t n = 200000;
  EntropyFamilyParams p;
  std::uint64_t seed = 100;
  for (const EntropyFamily f : tbe::kEntropyFamilies) {
    for (const double beta : {0.01, 0.7, 100.0}) {
      const double truth = tbe::ground_truth_entropy(f, p, beta);
      const auto mc = monte_carlo_entropy(f, p, beta, n, seed++);
      INFO(tbe::to_string(f), " beta ", beta, ": truth ", truth, ", MC ", mc.mean, " +- ",
           mc.standard_error);
      CHECK(std::abs(mc.mean - truth) < 5.0 * mc.standard_error);
    }
  }
  // Gamma shapes below 1 (the boosted branch of the sampler) and a large shape.
  for (const double shape : {0.4, 9.0}) {
    p.gamma_shape = shape;
    const double truth = tbe::ground_truth_entropy(EntropyFamily::gamma, p, 2.0);
    const auto mc = monte_carlo_entropy(EntropyFamily::gamma, p, 2.0, n, seed++);
    INFO("gamma shape ", shape, ": truth ", truth, ", MC ", mc.mean, " +- ", mc.standard_error);
    CHECK(std::abs(mc.mean - truth) < 5.0 * mc.standard_error);
  }
}

TEST_CASE("closed forms: Gaussian scales with log(beta), Gamma with -2 log(beta)") {
  const EntropyFamilyParams p;
  const double g1 = tbe::ground_truth_entropy(EntropyFamily::gaussian, p, 1.0);
  const double det = p.gaussian_cov[0] * p.gaussian_cov[2] - p.gaussian_cov[1] * p.gaussian_cov[1];
  CHECK(g1 == doctest::Approx(1.0 + std::log(2.0 * std::numbers::pi) + 0.5 * std::log(det)));
  CHECK(tbe::ground_truth_entropy(EntropyFamily::gaussian, p, 5.0) - g1 ==
        doctest::Approx(std::log(5.0)));
  // Exponential (k = 1, rate 1): entropy 1 per axis.
  CHECK(tbe::gamma_entropy(1.0, 1.0) == doctest::Approx(1.0).epsilon(1e-14));
  const double a1 = tbe::ground_truth_entropy(EntropyFamily::gamma, p, 1.0);
  CHECK(tbe::ground_truth_entropy(EntropyFamily::gamma, p, 5.0) - a1 ==
        doctest::Approx(-2.0 * std::log(5.0)));
}

TEST_CASE("mixture quadrature: converged, and exact in its two limits") {
  const EntropyFamilyParams p;
  for (const double beta : {0.01, 1.0, 100.0}) {
    const double h = tbe::mixture_entropy_by_quadrature(p, beta);
    CHECK(std::abs(h - tbe::mixture_entropy_by_quadrature(p, beta, 16.0, 14.0)) < 1e-9);
  }
  // Three identical components: one Gaussian.
  EntropyFamilyParams same;
  same.mixture_mean = {{{0.3, -0.2}, {0.3, -0.2}, {0.3, -0.2}}};
  same.mixture_sigma = {{{0.4, 0.9}, {0.4, 0.9}, {0.4, 0.9}}};
  CHECK(tbe::mixture_entropy_by_quadrature(same, 1.0) ==
        doctest::Approx(tbe::gaussian_entropy_2d({0.16, 0.0, 0.81})).epsilon(1e-12));
  // Far-apart components: sum_c w_c H_c + H(w).
  EntropyFamilyParams apart;
  apart.mixture_mean = {{{-20.0, 0.0}, {20.0, 15.0}, {20.0, -15.0}}};
  const double beta = 3.0;
  const std::array<double, 3> w{0.5, 0.25, 0.25};
  double expected = 0.0;
  for (std::size_t c = 0; c < 3; ++c) {
    const double sx = apart.mixture_sigma[c][0];
    const double sy = apart.mixture_sigma[c][1] * (c == 0 ? std::sqrt(beta) : 1.0);
    expected += w[c] * (tbe::gaussian_entropy_2d({sx * sx, 0.0, sy * sy}) - std::log(w[c]));
  }
  CHECK(tbe::mixture_entropy_by_quadrature(apart, beta) ==
        doctest::Approx(expected).epsilon(1e-12));
}

TEST_CASE("Spearman: average ranks for ties, +-1 for monotone relations, NaN when undefined") {
  const std::vector<double> tied{10.0, 20.0, 20.0, 30.0, 20.0};
  CHECK(tbe::average_ranks(tied) == std::vector<double>{1.0, 3.0, 3.0, 5.0, 3.0});
  const std::vector<double> a{1, 2, 3, 4, 5, 6};
  const std::vector<double> b{2, 1, 4, 4, 6, 5};
  // Hand computation: rank deviations give 15 / sqrt(17.5 * 17).
  CHECK(tbe::spearman_rank_correlation(a, b) == doctest::Approx(15.0 / std::sqrt(17.5 * 17.0)));
  const std::vector<double> exp_a{std::exp(1.0), std::exp(2.0), std::exp(3.0),
                                  std::exp(4.0), std::exp(5.0), std::exp(6.0)};
  CHECK(tbe::spearman_rank_correlation(a, exp_a) == doctest::Approx(1.0));
  const std::vector<double> reversed{6, 5, 4, 3, 2, 1};
  CHECK(tbe::spearman_rank_correlation(a, reversed) == doctest::Approx(-1.0));
  const std::vector<double> constant(6, 2.0);
  CHECK(std::isnan(tbe::spearman_rank_correlation(a, constant)));
  CHECK(std::isnan(
      tbe::spearman_rank_correlation(std::vector<double>{1.0}, std::vector<double>{1.0})));
  CHECK_THROWS_AS(tbe::spearman_rank_correlation(a, tied), tbe::InputError);
}

TEST_CASE("Fig. 4: H_upper ranks like the true entropy (Spearman >= 0.95 on each family)") {
  // The default configuration (12 betas over [0.01, 100], 10 seeds, 100 particles, rho 6) runs
  // in well under a second; three root seeds guard against a lucky one.
  for (const std::uint64_t seed : {1, 2, 3}) {
    tbe::EntropyValidationConfig c;
    c.seed = seed;
    const auto r = tbe::run_entropy_validation(c);
    REQUIRE(r.rows.size() == 3 * 12 * 10);
    for (const auto& s : r.summaries) {
      INFO("seed ", seed, " ", tbe::to_string(s.family), ": spearman ", s.spearman, ", of means ",
           s.spearman_of_means, ", H_w + H_Omega ", s.spearman_h_w_plus_h_omega);
      CHECK(s.rows == 120);
      CHECK(s.spearman >= 0.95);
      CHECK(s.spearman_of_means >= 0.95);
      // The bound's share, counted a second way from the rows.
      std::size_t holds = 0;
      std::vector<double> fails(c.betas.size(), 0.0);
      for (const auto& row : r.rows) {
        if (row.family != s.family) continue;
        const auto b = static_cast<std::size_t>(
            std::find(c.betas.begin(), c.betas.end(), row.beta) - c.betas.begin());
        if (row.h_upper >= row.ground_truth) {
          ++holds;
        } else {
          fails[b] += 0.1;
        }
      }
      CHECK(s.upper_bound_share == doctest::Approx(holds / 120.0));
      REQUIRE(s.bound_failure_share_by_beta.size() == fails.size());
      for (std::size_t b = 0; b < fails.size(); ++b) {
        CHECK(s.bound_failure_share_by_beta[b] == doctest::Approx(fails[b]));
      }
    }
  }
}

TEST_CASE("entropy validation rows: ordered, deterministic, each reproducible from its stream") {
  tbe::EntropyValidationConfig c;
  c.seeds = 3;
  c.particles = 40;
  c.betas = tbe::log_spaced(0.5, 2.0, 3);
  const auto r = tbe::run_entropy_validation(c);
  REQUIRE(r.rows.size() == 27);
  const auto again = tbe::run_entropy_validation(c);
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const auto& row = r.rows[i];
    CHECK(row.family == tbe::kEntropyFamilies[i / 9]);
    CHECK(row.beta == c.betas[(i / 3) % 3]);
    CHECK(row.seed == i % 3);
    CHECK(row.h_upper == again.rows[i].h_upper);
    CHECK(std::isfinite(row.h_upper));
    CHECK(row.ground_truth == tbe::ground_truth_entropy(row.family, c.params, row.beta));
  }
  // Row (gamma, beta index 2, seed 1) regenerated alone from the documented stream.
  const auto& row = r.rows[9 + 2 * 3 + 1];
  tbe::Rng rng = tbe::Rng(c.seed)
                     .split(tbe::RngPurpose::experiment)
                     .split(static_cast<std::uint64_t>(EntropyFamily::gamma))
                     .split(2)
                     .split(1);
  std::vector<double> xs(c.particles), ys(c.particles), log_w(c.particles, 0.0), omega(2);
  std::vector<double> scratch(tbe::kernels::uniform_kernel_scratch_size(c.particles, 2));
  tbe::sample_family(EntropyFamily::gamma, c.params, c.betas[2], rng, xs, ys);
  const std::array<const double*, 2> coords{xs.data(), ys.data()};
  const auto e = tbe::kernels::particle_entropy(coords, c.particles, log_w, c.rho, omega, scratch);
  CHECK(row.h_upper == e.h_upper);
  CHECK(row.h_w_plus_h_omega == e.h_w + e.h_omega);
  CHECK(e.h_w == doctest::Approx(std::log(40.0)));
}

TEST_CASE("entropy validation: the ends of the beta range give finite rows") {
  tbe::EntropyValidationConfig c;
  c.particles = 20;
  c.seeds = 1;
  c.rho = 20;
  c.betas = {tbe::kEntropyBetaMin, tbe::kEntropyBetaMax};
  const auto r = tbe::run_entropy_validation(c);
  REQUIRE(r.rows.size() == 6);
  for (const auto& row : r.rows) {
    INFO(tbe::to_string(row.family), " beta ", row.beta);
    CHECK(std::isfinite(row.ground_truth));
    CHECK(std::isfinite(row.h_upper));
    CHECK(std::isfinite(row.h_w_plus_h_omega));
  }
}

TEST_CASE("entropy validation rejects configurations outside the documented ranges") {
  const auto fails = [](auto&& edit) {
    tbe::EntropyValidationConfig c;
    c.seeds = 1;
    edit(c);
    CHECK_THROWS_AS(tbe::run_entropy_validation(c), tbe::InputError);
  };
  fails([](auto& c) { c.particles = 1; });
  fails([](auto& c) { c.seeds = 0; });
  fails([](auto& c) { c.rho = 1; });
  fails([](auto& c) { c.betas = {1.0}; });
  fails([](auto& c) { c.betas = {1.0, -2.0}; });
  fails([](auto& c) { c.betas = {1.0, std::nan("")}; });
  // Finite but beyond what the families hold: at 1e300 the Gaussian's entropies were NaN rows.
  fails([](auto& c) { c.betas = {1.0, 1e300}; });
  fails([](auto& c) { c.betas = {1e-300, 1.0}; });
  fails([](auto& c) { c.betas = {1.0, std::nextafter(tbe::kEntropyBetaMax, 1e300)}; });
  fails([](auto& c) { c.rho = c.particles + 1; });
  // The range is the check that says so (the mixture's grid cap stopped 1e300 only by chance,
  // after NaN rows for the Gaussian), and the families' own entry points keep to it.
  tbe::EntropyValidationConfig huge;
  huge.seeds = 1;
  huge.betas = {1.0, 1e300};
  try {
    tbe::run_entropy_validation(huge);
    FAIL("beta 1e300 was accepted");
  } catch (const tbe::InputError& e) {
    CHECK(std::string(e.what()) ==
          "entropy validation: beta must be in [1e-06, 1e+06], not 1e+300");
  }
  CHECK_THROWS_AS(tbe::ground_truth_entropy(EntropyFamily::gaussian, huge.params, 1e300),
                  tbe::InputError);
  // Parameters that pass their own checks but overflow: an error, never a NaN row.
  tbe::EntropyValidationConfig wide;
  wide.seeds = 1;
  wide.params.gaussian_cov = {1e300, 0.0, 1e300};  // its determinant overflows to inf
  CHECK_THROWS_AS(tbe::run_entropy_validation(wide), tbe::Error);
  fails([](auto& c) { c.params.gamma_shape = 0.0; });
  fails([](auto& c) { c.params.gaussian_cov = {1.0, 2.0, 1.0}; });
  fails([](auto& c) { c.params.mixture_sigma[1][0] = 0.0; });
  CHECK_THROWS_AS(tbe::log_spaced(2.0, 1.0, 4), tbe::InputError);
  CHECK_THROWS_AS(tbe::log_spaced(1.0, 2.0, 1), tbe::InputError);
}
