// The SoA belief, the prior and the counter-based RNG.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/rng.hpp"

TEST_CASE("rng streams are pure functions of (seed, indices)") {
  tbe::Rng a = tbe::Rng(7).split(3).split(tbe::RngPurpose::prior);
  tbe::Rng b = tbe::Rng(7).split(3).split(tbe::RngPurpose::prior);
  for (int i = 0; i < 100; ++i) CHECK(a.next_u64() == b.next_u64());
  CHECK(tbe::Rng(7).split(3).key() != tbe::Rng(7).split(4).key());
  CHECK(tbe::Rng(7).split(1).split(2).key() != tbe::Rng(7).split(2).split(1).key());
  CHECK(tbe::Rng(7).key() != tbe::Rng(8).key());
}

TEST_CASE("rng draws have the right moments") {
  tbe::Rng r(11);
  const int n = 200000;
  double s = 0, s2 = 0, u = 0;
  std::set<std::uint64_t> below;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    s += x;
    s2 += x * x;
    const double v = r.uniform();
    REQUIRE(v >= 0.0);
    REQUIRE(v < 1.0);
    u += v;
    const auto k = r.below(5);
    REQUIRE(k < 5);
    below.insert(k);
  }
  CHECK(std::abs(s / n) < 0.01);
  CHECK(std::abs(s2 / n - 1.0) < 0.02);
  CHECK(std::abs(u / n - 0.5) < 0.005);
  CHECK(below.size() == 5);
}

TEST_CASE("yaw round trip") {
  for (double yaw : {-3.0, -1.0, 0.0, 0.5, 2.0, 3.1}) {
    CHECK(tbe::yaw_of(tbe::with_yaw(yaw)) == doctest::Approx(yaw).epsilon(1e-12));
  }
}

TEST_CASE("the prior is a two-mode mixture with the paper's spreads and uniform weights") {
  tbe::PriorConfig cfg;
  cfg.modes[0].pos = {0.5, -0.15, 0.02};
  cfg.modes[1].pos = {0.5, 0.15, 0.02};
  const std::size_t n = 20000;
  const tbe::Belief b = tbe::sample_prior(cfg, n, tbe::Rng(3));
  REQUIRE(b.size() == n);
  double n0 = 0, sx = 0, sx2 = 0, sy2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool first = b.y[i] < 0;
    n0 += first;
    const double dx = b.x[i] - 0.5;
    sx += dx;
    sx2 += dx * dx;
    const double yaw = b.yaw(i);
    sy2 += yaw * yaw;
    CHECK(b.z[i] == 0.02);
    CHECK(b.log_w[i] == doctest::Approx(-std::log(double(n))));
  }
  CHECK(n0 / n == doctest::Approx(0.5).epsilon(0.05));
  CHECK(std::sqrt(sx2 / n) == doctest::Approx(0.05).epsilon(0.03));
  CHECK(std::sqrt(sy2 / n) == doctest::Approx(0.4).epsilon(0.03));
  // Same seed, same set; particle i does not depend on n.
  const tbe::Belief c = tbe::sample_prior(cfg, 10, tbe::Rng(3));
  for (std::size_t i = 0; i < 10; ++i) CHECK(c.x[i] == b.x[i]);
  CHECK_THROWS_AS(tbe::sample_prior(cfg, 0, tbe::Rng(3)), tbe::InputError);
}

TEST_CASE("a weighted mixture prior: mode shares, means and spreads over many draws") {
  // Three modes, weights 1 : 2 : 1, far enough apart that each draw's mode is plain.
  tbe::PriorConfig cfg;
  cfg.modes.assign(3, tbe::Pose{});
  const double ys[3] = {-0.6, 0.0, 0.6}, yaws[3] = {0.3, -0.2, 1.0};
  for (int k = 0; k < 3; ++k) {
    cfg.modes[k].pos = {0.4 + 0.1 * k, ys[k], 0.03};
    cfg.modes[k].quat = tbe::with_yaw(yaws[k]);
  }
  cfg.weights = {1, 2, 1};
  cfg.sigma_pos = 0.04;
  cfg.sigma_yaw = 0.2;
  const std::size_t n = 40000;
  const tbe::Belief b = tbe::sample_prior(cfg, n, tbe::Rng(11));
  double count[3] = {}, mx[3] = {}, my[3] = {}, myaw[3] = {}, vx[3] = {}, vyaw[3] = {};
  for (std::size_t i = 0; i < n; ++i) {
    const int k = b.y[i] < -0.3 ? 0 : b.y[i] < 0.3 ? 1 : 2;
    count[k] += 1;
    const double dx = b.x[i] - (0.4 + 0.1 * k), dyaw = b.yaw(i) - yaws[k];
    mx[k] += dx;
    my[k] += b.y[i] - ys[k];
    myaw[k] += dyaw;
    vx[k] += dx * dx;
    vyaw[k] += dyaw * dyaw;
  }
  const double share[3] = {0.25, 0.5, 0.25};
  for (int k = 0; k < 3; ++k) {
    CAPTURE(k);
    // Binomial share within 4 standard errors; means within 4 standard errors of 0.
    CHECK(std::abs(count[k] / n - share[k]) < 4 * std::sqrt(share[k] * (1 - share[k]) / n));
    CHECK(std::abs(mx[k] / count[k]) < 4 * 0.04 / std::sqrt(count[k]));
    CHECK(std::abs(my[k] / count[k]) < 4 * 0.04 / std::sqrt(count[k]));
    CHECK(std::abs(myaw[k] / count[k]) < 4 * 0.2 / std::sqrt(count[k]));
    CHECK(std::sqrt(vx[k] / count[k]) == doctest::Approx(0.04).epsilon(0.03));
    CHECK(std::sqrt(vyaw[k] / count[k]) == doctest::Approx(0.2).epsilon(0.03));
  }
  // The log-density is the weighted mixture's: at mode 1's centre, against a sum by hand.
  const tbe::Pose at{{0.5, 0.0, 0.03}, tbe::with_yaw(-0.2)};
  double sum = 0;
  for (int k = 0; k < 3; ++k) {
    const double dx = (0.5 - (0.4 + 0.1 * k)) / 0.04, dy = (0.0 - ys[k]) / 0.04;
    const double dyaw = (-0.2 - yaws[k]) / 0.2;
    sum += cfg.weights[k] / 4.0 * std::exp(-0.5 * (dx * dx + dy * dy + dyaw * dyaw));
  }
  CHECK(tbe::prior_log_density(cfg, at) == doctest::Approx(std::log(sum)).epsilon(1e-12));
  // A zero weight draws nothing from its mode.
  cfg.weights = {1, 0, 1};
  const tbe::Belief z = tbe::sample_prior(cfg, 2000, tbe::Rng(12));
  for (std::size_t i = 0; i < z.size(); ++i) CHECK(std::abs(z.y[i]) > 0.3);
  // Bad weights are refused.
  for (const std::vector<double>& w :
       std::vector<std::vector<double>>{{1, 1}, {0, 0, 0}, {1, -1, 1}, {1, NAN, 1}}) {
    cfg.weights = w;
    CHECK_THROWS_AS(tbe::sample_prior(cfg, 5, tbe::Rng(1)), tbe::InputError);
  }
  cfg.modes.clear();
  cfg.weights.clear();
  CHECK_THROWS_AS(tbe::sample_prior(cfg, 5, tbe::Rng(1)), tbe::InputError);
}

TEST_CASE("normalise never leaves an all-zero or non-finite weight vector") {
  tbe::Belief b(4);
  const double inf = std::numeric_limits<double>::infinity();
  b.log_w = {-inf, std::nan(""), -inf, -inf};
  CHECK(b.normalise());
  for (double w : b.weights()) CHECK(w == doctest::Approx(0.25));
  b.log_w = {-1000, -1001, -inf, -1000};
  CHECK(!b.normalise());
  double s = 0;
  for (double w : b.weights()) s += w;
  CHECK(s == doctest::Approx(1.0));
  CHECK(b.effective_sample_size() >= 1.0);
  CHECK(b.effective_sample_size() <= 4.0);
}

TEST_CASE("entropy coordinates unwrap yaw around the circular mean") {
  tbe::Belief b(2);
  b.set_pose(0, {{0, 0, 0}, tbe::with_yaw(std::numbers::pi - 0.05)});
  b.set_pose(1, {{0, 0, 0}, tbe::with_yaw(-std::numbers::pi + 0.05)});
  double xs[2], ys[2], yaws[2];
  tbe::entropy_coordinates(b, 1.0, xs, ys, yaws);
  CHECK(std::abs(yaws[0] - yaws[1]) == doctest::Approx(0.1).epsilon(1e-9));
}
