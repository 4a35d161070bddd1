// Alg. 1's gain curve on synthetic predicted beliefs, checked against direct computations.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/planning/information_gain.hpp"

namespace {

// A belief of n particles on a line with random weights, and a static prediction in which the
// particles listed in `touch_from` are touched (distance 0, contact) from step `at` on.
struct World {
  tbe::Belief b;
  tbe::PredictedBelief pred;
};

World make_world(std::size_t n, std::size_t steps, std::size_t touched, std::size_t at,
                 std::uint64_t seed) {
  World w;
  w.b = tbe::Belief(n);
  tbe::Rng r(seed);
  for (std::size_t i = 0; i < n; ++i) {
    w.b.set_pose(
        i, {{0.4 + 0.01 * double(i), r.normal(0, 0.05), 0.02}, tbe::with_yaw(r.normal(0, 0.3))});
    w.b.log_w[i] = r.normal(0, 0.5);
  }
  w.b.normalise();
  w.pred.resize(n, steps);
  for (std::size_t k = 0; k < steps; ++k) {
    w.pred.moved[k] = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t o = k * n + i;
      w.pred.x[o] = w.b.x[i];
      w.pred.y[o] = w.b.y[i];
      w.pred.yaw[o] = w.b.yaw(i);
      const bool t = i < touched && k >= at;
      w.pred.distance[o] = t ? 0.0 : 0.05 + 0.001 * double(i);
      w.pred.contact[o] = t;
    }
  }
  for (std::size_t i = 0; i < n; ++i) w.pred.valid[i] = 1;
  return w;
}

// E[H_w] straight from Eq. 9-10 in the linear domain.
double direct_expected_hw(const tbe::Belief& b, const tbe::PredictedBelief& p, std::size_t k,
                          const tbe::ContactModelConfig& contact) {
  const std::size_t n = b.size();
  const auto w0 = b.weights();
  double e = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const bool zj = p.contact[k * n + j];
    std::vector<double> wh(n);
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double d = std::max(p.distance[k * n + i], 0.0);
      const tbe::kernels::ContactModelParams& pm = contact.params;  // Eq. 21
      const double p1 = pm.alpha_fp + (pm.alpha_tp - pm.alpha_fp) * std::exp(-pm.gamma * d);
      wh[i] = w0[i] * (zj ? p1 : 1 - p1);
      s += wh[i];
    }
    double h = 0;
    for (double v : wh) {
      const double q = v / s;
      if (q > 0) h -= q * std::log(q);
    }
    e += w0[j] * h;
  }
  return e;
}

}  // namespace

TEST_CASE(
    "grouped, pairwise and direct E[H_w] agree, and static particles give no density change") {
  World w = make_world(40, 6, 15, 3, 5);
  tbe::GainConfig cfg;
  tbe::GainWorkspace ws;
  const auto grouped = tbe::information_gain(w.b, w.pred, cfg, tbe::ContactModelConfig{}, ws);
  cfg.weight_term = tbe::WeightTerm::pairwise;
  const auto pairwise = tbe::information_gain(w.b, w.pred, cfg, tbe::ContactModelConfig{}, ws);
  for (std::size_t k = 0; k < 6; ++k) {
    CHECK(grouped.expected_hw[k] == doctest::Approx(pairwise.expected_hw[k]).epsilon(1e-12));
    CHECK(grouped.expected_hw[k] ==
          doctest::Approx(direct_expected_hw(w.b, w.pred, k, tbe::ContactModelConfig{}))
              .epsilon(1e-10));
    CHECK(grouped.h_omega[k] == grouped.h_omega0);
  }
  // Touching a third of the particles is informative; the best step is the first touch.
  CHECK(grouped.gain[0] < 1e-3);
  CHECK(grouped.best_step == 3);
  CHECK(grouped.best_gain > 0.05);
}

TEST_CASE("the history variant equals Eq. 10 at the first step and accumulates after") {
  World w = make_world(30, 4, 10, 0, 9);
  tbe::GainConfig cfg;
  tbe::GainWorkspace ws;
  const auto single = tbe::information_gain(w.b, w.pred, cfg, tbe::ContactModelConfig{}, ws);
  cfg.weight_term = tbe::WeightTerm::history;
  const auto hist = tbe::information_gain(w.b, w.pred, cfg, tbe::ContactModelConfig{}, ws);
  CHECK(hist.expected_hw[0] == doctest::Approx(single.expected_hw[0]).epsilon(1e-12));
  // Repeating the same informative measurement lowers the expected entropy further.
  CHECK(hist.expected_hw[3] < hist.expected_hw[0] - 1e-6);
}

TEST_CASE(
    "moving particles apart raises H_Omega and lowers the gain, and diverged ones are excluded") {
  World w = make_world(30, 3, 0, 0, 2);
  for (std::size_t i = 0; i < 30; ++i) w.pred.y[2 * 30 + i] *= 3.0;
  w.pred.moved[2] = 1;
  tbe::GainConfig cfg;
  tbe::GainWorkspace ws;
  auto c = tbe::information_gain(w.b, w.pred, cfg, tbe::ContactModelConfig{}, ws);
  CHECK(c.h_omega[1] == c.h_omega0);
  CHECK(c.h_omega[2] > c.h_omega0 + 0.1);
  CHECK(c.gain[2] < c.gain[1]);
  for (std::size_t i = 0; i < 30; ++i) w.pred.valid[i] = 0;
  c = tbe::information_gain(w.b, w.pred, cfg, tbe::ContactModelConfig{}, ws);
  CHECK(std::isinf(c.best_gain));
}
