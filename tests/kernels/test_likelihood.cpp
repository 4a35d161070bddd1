// Contact likelihood kernels (Eq. 21 and the binary model): SIMD against the scalar reference,
// closed-form values, finiteness of the log forms, errors.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "kernels/kernel_test_support.hpp"
#include "tbe/kernels/likelihood.hpp"

namespace tk = tbe::kernels;
using tk::ContactModel;
using tk::ContactModelParams;
using tk::Isa;
using tk::test::close;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kLogAbs = 1e-14;  // absolute floor for log-likelihoods, see close()

// Distances around the smooth model's scale (1 / gamma = 1 mm), with contact and far values.
std::vector<double> random_distances(std::mt19937_64& g, std::size_t n) {
  std::vector<double> d(n);
  for (auto& v : d) {
    const double u = tk::test::uniform(g, 0.0, 1.0);
    if (u < 0.05) {
      v = 0.0;
    } else if (u < 0.1) {
      v = tk::test::uniform(g, 0.1, 10.0);
    } else {
      v = tk::test::uniform(g, -0.005, 0.01);
    }
  }
  return d;
}

ContactModelParams random_params(std::mt19937_64& g) {
  ContactModelParams p;
  p.alpha_tp = tk::test::uniform(g, 0.01, 0.99);
  p.alpha_fp = tk::test::uniform(g, 0.01, 0.99);
  p.gamma = tk::test::uniform(g, 0.0, 5000.0);
  return p;
}

// Every form of the kernel on `isa` against the scalar reference.
void check_against_scalar(Isa isa, ContactModel model, const ContactModelParams& params,
                          const std::vector<double>& d) {
  const std::size_t n = d.size();
  std::vector<double> ref(n), got(n);
  tk::contact_probability_scalar(model, params, d, ref);
  tk::contact_probability(model, params, d, got, isa);
  for (std::size_t i = 0; i < n; ++i) {
    REQUIRE_MESSAGE(close(got[i], ref[i]), "p isa ", tk::test::name(isa), " n ", n, " i ", i, " d ",
                    d[i], " got ", got[i], " ref ", ref[i]);
  }
  for (const bool z : {false, true}) {
    tk::contact_log_likelihood_scalar(model, params, z, d, ref);
    tk::contact_log_likelihood(model, params, z, d, got, isa);
    for (std::size_t i = 0; i < n; ++i) {
      REQUIRE_MESSAGE(close(got[i], ref[i], 1e-12, kLogAbs), "log isa ", tk::test::name(isa), " z ",
                      z, " n ", n, " i ", i, " d ", d[i], " got ", got[i], " ref ", ref[i]);
    }
    std::vector<double> acc_ref(n, -1.5), acc_got(n, -1.5);
    tk::accumulate_contact_log_likelihood_scalar(model, params, z, d, acc_ref);
    tk::accumulate_contact_log_likelihood(model, params, z, d, acc_got, isa);
    for (std::size_t i = 0; i < n; ++i) {
      REQUIRE_MESSAGE(close(acc_got[i], acc_ref[i], 1e-12, kLogAbs), "acc isa ",
                      tk::test::name(isa), " n ", n, " i ", i);
    }
  }
}

}  // namespace

TEST_CASE("likelihood: SIMD equals scalar at every length 0 .. 2 width + 1") {
  auto g = tk::test::rng(11);
  for (const Isa isa : tk::test::simd_isas_here()) {
    const std::size_t w = tk::isa_lanes(isa);
    for (std::size_t n = 0; n <= 2 * w + 1; ++n) {
      for (const auto model : {ContactModel::smooth, ContactModel::binary}) {
        check_against_scalar(isa, model, ContactModelParams{}, random_distances(g, n));
      }
    }
  }
}

TEST_CASE("likelihood: SIMD equals scalar on 10^4 random cases") {
  auto g = tk::test::rng(12);
  for (const Isa isa : tk::test::simd_isas_here()) {
    for (int c = 0; c < 10000; ++c) {
      const auto model = c % 2 == 0 ? ContactModel::smooth : ContactModel::binary;
      const auto params = random_params(g);
      check_against_scalar(isa, model, params,
                           random_distances(g, tk::test::uniform_index(g, 0, 40)));
    }
  }
}

TEST_CASE("likelihood: exp of the log-likelihood is the probability (10^4 random cases)") {
  // The log forms are evaluated without ever forming p; check them against p itself.
  auto g = tk::test::rng(13);
  std::vector<double> p(40), lik(40);
  for (int c = 0; c < 10000; ++c) {
    const auto params = random_params(g);
    const auto model = c % 3 == 0 ? ContactModel::binary : ContactModel::smooth;
    const auto d = random_distances(g, 40);
    tk::contact_probability_scalar(model, params, d, p);
    for (const Isa isa : {Isa::scalar, Isa::best}) {
      tk::contact_log_likelihood(model, params, true, d, lik, isa);
      for (std::size_t i = 0; i < d.size(); ++i) {
        REQUIRE(close(std::exp(lik[i]), p[i], 1e-13));
      }
      tk::contact_log_likelihood(model, params, false, d, lik, isa);
      for (std::size_t i = 0; i < d.size(); ++i) {
        REQUIRE(close(-std::expm1(lik[i]), p[i], 1e-13));
      }
    }
  }
}

TEST_CASE("likelihood: closed-form values of the smooth and binary models") {
  const ContactModelParams p;  // 0.5, 0.1, 1000 /m
  const std::vector<double> d = {-0.01, 0.0, 0.001, 0.002, 1.0, kInf};
  std::vector<double> out(d.size());
  for (const Isa isa : {Isa::scalar, Isa::best}) {
    tk::contact_probability(ContactModel::smooth, p, d, out, isa);
    CHECK(out[0] == doctest::Approx(0.5).epsilon(1e-15));  // penetration counts as d = 0
    CHECK(out[1] == doctest::Approx(0.5).epsilon(1e-15));
    CHECK(out[2] == doctest::Approx(0.1 + 0.4 * std::exp(-1.0)).epsilon(1e-14));
    CHECK(out[3] == doctest::Approx(0.1 + 0.4 * std::exp(-2.0)).epsilon(1e-14));
    CHECK(out[4] == doctest::Approx(0.1).epsilon(1e-15));
    CHECK(out[5] == doctest::Approx(0.1).epsilon(1e-15));

    tk::contact_probability(ContactModel::binary, p, d, out, isa);
    CHECK(out == std::vector<double>{0.5, 0.5, 0.1, 0.1, 0.1, 0.1});

    tk::contact_log_likelihood(ContactModel::smooth, p, true, d, out, isa);
    CHECK(out[1] == doctest::Approx(std::log(0.5)).epsilon(1e-14));
    CHECK(out[2] == doctest::Approx(std::log(0.1 + 0.4 * std::exp(-1.0))).epsilon(1e-14));
    CHECK(out[5] == doctest::Approx(std::log(0.1)).epsilon(1e-14));
    tk::contact_log_likelihood(ContactModel::smooth, p, false, d, out, isa);
    CHECK(out[1] == doctest::Approx(std::log(0.5)).epsilon(1e-14));
    CHECK(out[2] == doctest::Approx(std::log(0.9 - 0.4 * std::exp(-1.0))).epsilon(1e-14));
    CHECK(out[5] == doctest::Approx(std::log(0.9)).epsilon(1e-14));

    tk::contact_log_likelihood(ContactModel::binary, p, false, d, out, isa);
    CHECK(out[0] == doctest::Approx(std::log(0.5)).epsilon(1e-15));
    CHECK(out[4] == doctest::Approx(std::log(0.9)).epsilon(1e-15));
  }
}

TEST_CASE("likelihood: the log forms stay finite for extreme valid parameters and distances") {
  const std::vector<double> d = {-kInf, -1e300, -1e-300, 0.0, 1e-300, 1e-6, 1.0, 1e300, kInf};
  std::vector<double> out(d.size());
  const std::vector<ContactModelParams> extremes = {
      {1e-300, 1e-300, 1000.0},
      {1.0 - 1e-16, 1e-300, 1000.0},
      {1e-300, 1.0 - 1e-16, 1000.0},
      {1.0 - 1e-16, 1.0 - 1e-16, 1e9},
      {0.5, 0.1, 0.0},
  };
  for (const auto& p : extremes) {
    for (const Isa isa : {Isa::scalar, Isa::best}) {
      for (const auto model : {ContactModel::smooth, ContactModel::binary}) {
        for (const bool z : {false, true}) {
          tk::contact_log_likelihood(model, p, z, d, out, isa);
          for (std::size_t i = 0; i < d.size(); ++i) {
            if (p.gamma == 0.0 && std::isinf(d[i]) && d[i] > 0.0) {
              continue;  // 0 * inf: the one undefined combination
            }
            REQUIRE_MESSAGE(std::isfinite(out[i]), "alpha_tp ", p.alpha_tp, " alpha_fp ",
                            p.alpha_fp, " z ", z, " d ", d[i], " isa ", tk::test::name(isa));
          }
        }
      }
    }
  }
  // Far from contact with a tiny false-positive rate: log P(z=1) is log(alpha_fp), not -inf.
  const ContactModelParams tiny{0.5, 1e-300, 1000.0};
  std::vector<double> far = {10.0};
  std::vector<double> lik(1);
  tk::contact_log_likelihood(ContactModel::smooth, tiny, true, far, lik);
  CHECK(lik[0] == doctest::Approx(std::log(1e-300)).epsilon(1e-12));
}

TEST_CASE("likelihood: a NaN distance gives NaN in every form and path") {
  const std::vector<double> d = {std::numeric_limits<double>::quiet_NaN(), 0.0};
  std::vector<double> out(2);
  for (const Isa isa : tk::test::simd_isas_here()) {
    for (const auto model : {ContactModel::smooth, ContactModel::binary}) {
      tk::contact_probability(model, ContactModelParams{}, d, out, isa);
      CHECK(std::isnan(out[0]));
      CHECK(out[1] == 0.5);
      tk::contact_log_likelihood(model, ContactModelParams{}, true, d, out, isa);
      CHECK(std::isnan(out[0]));
    }
  }
}

TEST_CASE("likelihood: invalid parameters and mismatched lengths throw") {
  const std::vector<double> d = {0.0, 1.0};
  std::vector<double> out(2);
  std::vector<double> short_out(1);
  for (const auto& bad :
       {ContactModelParams{0.0, 0.1, 1000.0}, ContactModelParams{1.0, 0.1, 1.0},
        ContactModelParams{0.5, -0.1, 1.0}, ContactModelParams{0.5, 0.1, -1.0},
        ContactModelParams{0.5, 0.1, kInf}, ContactModelParams{std::nan(""), 0.1, 1.0}}) {
    CHECK_THROWS_AS(tk::validate(bad), std::invalid_argument);
    CHECK_THROWS_AS(tk::contact_probability(ContactModel::smooth, bad, d, out),
                    std::invalid_argument);
    CHECK_THROWS_AS(tk::contact_log_likelihood(ContactModel::binary, bad, true, d, out),
                    std::invalid_argument);
  }
  for (const Isa isa : {Isa::scalar, Isa::best}) {
    CHECK_THROWS_AS(
        tk::contact_probability(ContactModel::smooth, ContactModelParams{}, d, short_out, isa),
        std::invalid_argument);
    CHECK_THROWS_AS(tk::accumulate_contact_log_likelihood(
                        ContactModel::smooth, ContactModelParams{}, false, d, short_out, isa),
                    std::invalid_argument);
  }
}
