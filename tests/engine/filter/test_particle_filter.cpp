// The particle filter: weight invariants under adversarial likelihoods, the measurement sequence
// against the formula, systematic and contact-aware resampling, and the Panda filter's predict
// (a pushed box moves), lazy against naive prediction, and an update that concentrates the weight
// on the particles consistent with a contact at a known place.
#include <doctest/doctest.h>

#include "support/panda_paths.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/filter/particle_filter.hpp"
#include "tbe/engine/kinematics/inverse_kinematics.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"

using tbe::test::cartesian_path;
using tbe::test::panda_scene;
using tbe::test::push_trajectory;

namespace {

using namespace tbe;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The filter tests' world: readings every 10 ms of the 1 ms scene, no settle hold after a motion.
WorldModel test_world(double stop_force = WorldModel{}.stop_force, double settle_s = 0.0) {
  WorldModel w;
  w.time.measurement_period = 0.010;
  w.time.planning_dt = 0.001;
  w.time.settle_time = settle_s;
  w.stop_force = stop_force;
  return w;
}
const WorldModel kWorld = test_world();
constexpr std::size_t kPeriod = 10;  // kWorld's measurement period in steps of the 1 ms scene

void check_invariants(const Belief& b) {
  const auto w = b.weights();
  double sum = 0;
  for (double v : w) {
    CHECK(std::isfinite(v));
    CHECK(v >= 0.0);
    CHECK(v <= 1.0);
    sum += v;
  }
  CHECK(sum == doctest::Approx(1.0).epsilon(1e-12));
  for (double l : b.log_w) CHECK_FALSE(std::isnan(l));
  const double ess = b.effective_sample_size();
  CHECK(ess >= 1.0);
  CHECK(ess <= static_cast<double>(b.size()));
}

Belief line_belief(std::size_t n) {
  Belief b(n);
  for (std::size_t i = 0; i < n; ++i) {
    b.set_pose(i, {{0.4 + 0.01 * static_cast<double>(i), 0.0, 0.03},
                   with_yaw(0.01 * static_cast<double>(i))});
  }
  return b;
}

// Two boxes 12 cm apart in y, 3 cm / 0.3 rad spread: n particles from seed.
Belief two_box_prior(std::size_t n, std::uint64_t seed) {
  return sample_prior(
      {{Pose{{0.5, 0.0, 0.03}, {1, 0, 0, 0}}, Pose{{0.5, 0.12, 0.03}, {1, 0, 0, 0}}},
       0.03,
       0.3,
       {}},
      n, Rng(seed));
}

// The whole of `tr` from `start` with every reading z = 0 (10 planning steps per reading).
ExecutedMotion unmeasured_motion(const JointTrajectory& tr, const JointState& start) {
  ExecutedMotion mo;
  mo.start = start;
  mo.commands = tr;
  mo.z.assign(tr.steps() / 10, 0);
  return mo;
}

// The measurements a robot pushing the true box would see: z_j = true contact at t_j.
ExecutedMotion measured_motion(PandaRollouts& ro, const JointTrajectory& tr,
                               const JointState& start, const Pose& truth) {
  ExecutedMotion mo;
  mo.start = start;
  mo.commands = tr;
  PandaRolloutBuffers out;
  const PandaRolloutSpec spec{&tr, 0, start, truth};
  PandaRolloutOptions opt;
  ro.run({&spec, 1}, opt, out);
  REQUIRE(out.status[0].valid());
  for (std::size_t j = 1; j < out.samples; ++j) mo.z.push_back(out.contact_at(0, j) ? 1 : 0);
  return mo;
}

// The push of push_trajectory from its start with every reading z = 1: a motion that pushes
// through whatever lies in its way and reads a contact throughout.
ExecutedMotion contact_throughout() {
  JointState start;
  const JointTrajectory& push = push_trajectory(start);
  ExecutedMotion mo;
  mo.start = start;
  mo.commands = push;
  mo.z.assign(push.steps() / kPeriod, 1);
  return mo;
}

// The push of push_trajectory against the true box as a robot that stops at its first contact
// reports it: the commands and measurements up to that measurement.
ExecutedMotion push_to_first_contact(PandaRollouts& ro, const Pose& truth) {
  JointState start;
  const JointTrajectory& push = push_trajectory(start);
  const ExecutedMotion full = measured_motion(ro, push, start, truth);
  const auto first =
      static_cast<std::size_t>(std::find(full.z.begin(), full.z.end(), 1) - full.z.begin());
  REQUIRE(first < full.z.size());
  const std::size_t period = kPeriod;
  ExecutedMotion mo;
  mo.start = start;
  mo.commands = push.prefix((first + 1) * period);
  mo.z.assign(full.z.begin(), full.z.begin() + static_cast<long>(first) + 1);
  return mo;
}

// Closed fingers poking down at (0.47, 0.045), 2 cm beside a true box at (0.5, 0): no contact.
ExecutedMotion poke_beside(PandaRollouts& ro, const Pose& truth) {
  JointState start;
  const JointTrajectory poke =
      cartesian_path({{0.47, 0.045, 0.12}, {0.47, 0.045, 0.035}}, 1.0, 0.0, start);
  const ExecutedMotion mo = measured_motion(ro, poke, start, truth);
  REQUIRE(std::count(mo.z.begin(), mo.z.end(), 1) == 0);
  return mo;
}

// Mean sequence log-likelihood of motion m's measurements over b's particles, at uniform
// weights: how well the set explains the motion.
double mean_log_likelihood(RolloutPool& pool, const Belief& b, const ExecutedMotion& m) {
  ParticleFilterConfig ec;
  ec.resample_enabled = false;
  ParticleFilter eval(panda_scene(), pool, ec, kWorld);
  Belief u = b;
  for (double& lw : u.log_w) lw = 0;
  eval.predict(u, m);
  const std::size_t n = b.size();
  std::vector<double> ll(n);
  const auto d = eval.predicted_distances();
  sequence_log_likelihood(eval.measurement(), m.z, d.subspan(n, m.z.size() * n), ll);
  double mean = 0;
  for (double v : ll) mean += v / static_cast<double>(n);
  return mean;
}

}  // namespace

TEST_CASE("update_weights: invariants hold under adversarial likelihoods") {
  const std::size_t n = 16;
  SUBCASE("all zero likelihood (every log-likelihood -inf): weights kept") {
    Belief b = line_belief(n);
    std::vector<double> ll(n, -kInf);
    const WeightUpdate u = update_weights(b, ll);
    CHECK(u.all_rejected);
    CHECK(u.dropped == n);
    check_invariants(b);
    CHECK(u.ess_after == doctest::Approx(static_cast<double>(n)));
  }
  SUBCASE("all tiny likelihoods (log -1e5 and below)") {
    Belief b = line_belief(n);
    std::vector<double> ll(n);
    for (std::size_t i = 0; i < n; ++i) ll[i] = -1e5 - static_cast<double>(i);
    const WeightUpdate u = update_weights(b, ll);
    CHECK_FALSE(u.all_rejected);
    check_invariants(b);
    CHECK(b.weights()[0] == doctest::Approx((1.0 - std::exp(-1.0)) / (1.0 - std::exp(-16.0))));
  }
  SUBCASE("NaN from a diverged rollout, +inf, and a mix") {
    Belief b = line_belief(n);
    std::vector<double> ll(n, std::log(0.3));
    ll[2] = kNaN;
    ll[5] = kInf;
    ll[7] = -kInf;
    const WeightUpdate u = update_weights(b, ll);
    CHECK(u.dropped == 3);
    check_invariants(b);
    const auto w = b.weights();
    CHECK(w[2] == 0.0);
    CHECK(w[5] == 0.0);
    CHECK(w[7] == 0.0);
    CHECK(w[0] == doctest::Approx(1.0 / 13.0));
    CHECK(u.ess_after == doctest::Approx(13.0));
  }
  SUBCASE("all NaN") {
    Belief b = line_belief(n);
    std::vector<double> ll(n, kNaN);
    CHECK(update_weights(b, ll).all_rejected);
    check_invariants(b);
  }
  SUBCASE("one survivor") {
    Belief b = line_belief(n);
    std::vector<double> ll(n, -kInf);
    ll[9] = -800.0;
    const WeightUpdate u = update_weights(b, ll);
    check_invariants(b);
    CHECK(b.weights()[9] == 1.0);
    CHECK(u.ess_after == 1.0);
  }
  SUBCASE("wrong sizes") {
    Belief b = line_belief(n);
    std::vector<double> ll(n - 1, 0.0);
    CHECK_THROWS_AS(update_weights(b, ll), InputError);
  }
}

TEST_CASE("sequence_log_likelihood, each: sums Eq. 21 over the readings, NaN distances drop") {
  MeasurementConfig cfg;
  cfg.grouping = ReadingGrouping::each;
  const std::vector<std::uint8_t> z{0, 1, 1, 0};
  const std::size_t n = 3;
  // (K x n)
  const std::vector<double> d{0.1,  0.002, -0.01,  //
                              0.05, 0.0,   kNaN,   //
                              0.02, 0.001, 0.3,    //
                              0.01, 0.004, 0.3};
  std::vector<double> ll(n);
  sequence_log_likelihood(cfg, z, d, ll);
  auto p1 = [&](double dist) { return 0.1 + 0.4 * std::exp(-1000.0 * std::max(dist, 0.0)); };
  for (std::size_t i = 0; i < 2; ++i) {
    double expect = 0;
    for (std::size_t j = 0; j < z.size(); ++j) {
      const double p = p1(d[j * n + i]);
      expect += std::log(z[j] ? p : 1 - p);
    }
    CHECK(ll[i] == doctest::Approx(expect).epsilon(1e-12));
  }
  CHECK(ll[2] == -kInf);
  cfg.model = kernels::ContactModel::binary;
  sequence_log_likelihood(cfg, z, std::vector<double>(z.size() * n, 0.5), ll);
  CHECK(ll[0] == doctest::Approx(2 * std::log(0.9) + 2 * std::log(0.1)));
  std::vector<double> short_d(5);
  CHECK_THROWS_AS(sequence_log_likelihood(cfg, z, short_d, ll), InputError);
}

TEST_CASE("sequence_log_likelihood, runs: one factor per no-contact run, the lagging reading out") {
  MeasurementConfig cfg;
  cfg.grouping = ReadingGrouping::runs;
  auto log_p = [](bool z, double dist) {
    const double p = 0.1 + 0.4 * std::exp(-1000.0 * std::max(dist, 0.0));
    return std::log(z ? p : 1 - p);
  };
  // Readings 0-1 a run (reading 2 lags the touch of reading 3), 3 a contact, 4-5 a run.
  const std::vector<std::uint8_t> z{0, 0, 0, 1, 0, 0};
  const std::size_t n = 2;
  const std::vector<double> d{0.004,  0.01,   //
                              0.0005, 0.02,   //
                              -0.001, 0.03,   //
                              -0.002, 0.001,  //
                              0.003,  0.002,  //
                              0.001,  kNaN};
  std::vector<double> ll(n);
  sequence_log_likelihood(cfg, z, d, ll);
  CHECK(ll[0] == doctest::Approx(log_p(false, 0.0005) + log_p(true, -0.002) + log_p(false, 0.001))
                     .epsilon(1e-12));
  CHECK(ll[1] == -kInf);  // a NaN anywhere in a run drops the particle
  // A contact right after the readings: the trailing run loses its last reading.
  sequence_log_likelihood(cfg, std::span(z).first(5), std::span(d).first(5 * n), ll, true);
  CHECK(ll[0] == doctest::Approx(log_p(false, 0.0005) + log_p(true, -0.002)).epsilon(1e-12));
  CHECK(ll[1] == doctest::Approx(log_p(false, 0.01) + log_p(true, 0.001)).epsilon(1e-12));
  // A lone no-contact reading before a contact is no factor; every reading a contact: as each.
  const std::vector<std::uint8_t> ones{1, 1, 0, 1};
  std::vector<double> each(n);
  sequence_log_likelihood(cfg, ones, std::span(d).first(4 * n), ll);
  MeasurementConfig independent;
  independent.grouping = ReadingGrouping::each;
  const std::vector<std::uint8_t> three{1, 1, 1};
  const std::vector<double> d3{0.004, 0.01, 0.0005, 0.02, -0.002, 0.001};
  sequence_log_likelihood(independent, three, d3, each);
  CHECK(ll[0] == doctest::Approx(each[0]).epsilon(1e-12));
  CHECK(ll[1] == doctest::Approx(each[1]).epsilon(1e-12));
}

TEST_CASE(
    "sequence_log_likelihood, runs: equals the readings' minimum per run, on random sequences") {
  // The second way: cut z into runs here, take each run's minimum distance by hand, and score
  // the shortened sequence reading by reading (ReadingGrouping::each).
  const MeasurementConfig runs;  // the default
  REQUIRE(runs.grouping == ReadingGrouping::runs);
  MeasurementConfig each;
  each.grouping = ReadingGrouping::each;
  Rng rng(41);
  const std::size_t n = 5;
  for (int trial = 0; trial < 200; ++trial) {
    const auto k = static_cast<std::size_t>(1 + rng.uniform() * 30);
    const bool contact_follows = rng.uniform() < 0.5;
    std::vector<std::uint8_t> z(k);
    for (auto& v : z) v = rng.uniform() < 0.3 ? 1 : 0;
    std::vector<double> d(k * n);
    for (double& v : d) v = 0.006 * rng.uniform() - 0.002;
    std::vector<double> ll(n);
    sequence_log_likelihood(runs, z, d, ll, contact_follows);

    std::vector<std::uint8_t> z_short;
    std::vector<double> d_short;
    for (std::size_t j = 0; j < k;) {
      std::size_t end = j + 1;  // readings j..end-1: one contact, or a no-contact run
      if (z[j] == 0) {
        while (end < k && z[end] == 0) ++end;
        if (end < k || contact_follows) --end;  // the lagging reading
      }
      if (end > j) {
        z_short.push_back(z[j]);
        for (std::size_t i = 0; i < n; ++i) {
          double m = d[j * n + i];
          for (std::size_t r = j + 1; r < end; ++r) m = std::min(m, d[r * n + i]);
          d_short.push_back(m);
        }
      }
      j = std::max(end, j + 1);
    }
    std::vector<double> expect(n);
    sequence_log_likelihood(each, z_short, d_short, expect);
    for (std::size_t i = 0; i < n; ++i) {
      REQUIRE(ll[i] == doctest::Approx(expect[i]).epsilon(1e-12));
    }
  }
}

TEST_CASE("systematic resampling: uniform weights, proportional copies, never a zero weight") {
  const std::size_t n = 10;
  Belief b = line_belief(n);
  std::vector<double> ll(n, -kInf);
  ll[1] = std::log(0.5);
  ll[4] = std::log(0.3);
  ll[8] = std::log(0.2);
  update_weights(b, ll);
  CHECK(needs_resampling(b, 1e-3));
  Belief a = b;
  systematic_resample(a, Rng(3).split(0));
  check_invariants(a);
  CHECK(a.effective_sample_size() == doctest::Approx(10.0));
  std::array<int, 3> counts{};
  for (std::size_t i = 0; i < n; ++i) {
    const double x = a.x[i];
    if (x == b.x[1])
      ++counts[0];
    else if (x == b.x[4])
      ++counts[1];
    else if (x == b.x[8])
      ++counts[2];
    else
      FAIL("a zero-weight particle was drawn");
  }
  CHECK(counts == std::array<int, 3>{5, 3, 2});
  CHECK_FALSE(needs_resampling(a, 1e-3));
  // Deterministic for one stream, and jitter perturbs the duplicates only.
  Belief again = b;
  systematic_resample(again, Rng(3).split(0));
  CHECK(std::equal(a.x.begin(), a.x.end(), again.x.begin()));
  Belief j = b;
  systematic_resample(j, Rng(3).split(0), {0.01, 0.01, 0.1});
  std::size_t exact = 0;
  for (std::size_t i = 0; i < n; ++i) exact += (j.x[i] == a.x[i] && j.y[i] == a.y[i]);
  CHECK(exact == 3);  // the first copy of each of the three ancestors
  check_invariants(j);
}

TEST_CASE("contact-aware resampling: low-weight particles replaced by the best-scoring samples") {
  const std::size_t n = 20;
  Belief b = line_belief(n);
  // Most of the weight on particles 10..12; the rest below the floor.
  std::vector<double> ll(n, -50.0);
  ll[10] = ll[11] = ll[12] = 0.0;
  update_weights(b, ll);
  const double target_x = b.x[11] + 0.004;
  // Score: a narrow "contact" likelihood around x = target_x.
  const ScoreFn score = [&](const Belief& c, std::span<double> out) {
    for (std::size_t m = 0; m < c.size(); ++m) out[m] = -std::abs(c.x[m] - target_x) * 1000.0;
  };
  Belief a = b;
  const ContactResampleReport r =
      contact_aware_resample(a, score, 40, {0.01, 0.01, 0.1}, Rng(11), 1e-3);
  CHECK(r.samples == 40);
  CHECK(r.replaced == 17);
  check_invariants(a);
  CHECK_FALSE(needs_resampling(a, 1e-3));
  // The kept particles are unchanged, the replacements are near the scored target.
  for (std::size_t i : {10u, 11u, 12u}) CHECK(a.x[i] == b.x[i]);
  double worst = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (i >= 10 && i <= 12) continue;
    worst = std::max(worst, std::abs(a.x[i] - target_x));
  }
  CHECK(worst < 0.01);
  // Deterministic.
  Belief again = b;
  contact_aware_resample(again, score, 40, {0.01, 0.01, 0.1}, Rng(11), 1e-3);
  CHECK(std::equal(a.x.begin(), a.x.end(), again.x.begin()));
  CHECK(std::equal(a.log_w.begin(), a.log_w.end(), again.log_w.begin()));
  // NaN scores rank last and never break the invariants.
  Belief c = b;
  const ScoreFn nan_score = [](const Belief&, std::span<double> out) {
    std::fill(out.begin(), out.end(), kNaN);
  };
  contact_aware_resample(c, nan_score, 5, {0.01, 0.01, 0.1}, Rng(1), 1e-3);
  check_invariants(c);
  CHECK_THROWS_AS(contact_aware_resample(c, score, 0, {}, Rng(1), 1e-3), InputError);
}

TEST_CASE("particle filter: predict moves a pushed box and leaves an untouched one") {
  RolloutPool pool(panda_scene().model, 2);
  ParticleFilterConfig cfg;
  // This push is meant to go through: no modelled early stop.
  ParticleFilter pf(panda_scene(), pool, cfg, test_world(kInf));
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  Belief b(2);
  b.set_pose(0, {{0.5, 0.0, 0.03}, {1, 0, 0, 0}});
  b.set_pose(1, {{0.5, 0.25, 0.03}, {1, 0, 0, 0}});
  const ExecutedMotion mo = unmeasured_motion(tr, start);
  const PredictReport r = pf.predict(b, mo);
  CHECK(r.invalid == 0);
  CHECK(r.full_physics == 1);  // lazy: only the particle in the way
  CHECK(b.x[0] > 0.55);
  CHECK(b.x[1] == 0.5);
  CHECK(b.y[1] == 0.25);
  CHECK(pf.predicted_samples() == tr.steps() / 10 + 1);
}

// How far two filters' predictions of the same belief lie apart: the largest difference of the
// predicted box positions (x, y), of the predicted distances where both have one, and how many
// distances only one of them has.
struct PredictionGap {
  double pos = 0, dist = 0;
  std::size_t nan_differs = 0;
};

PredictionGap prediction_gap(const Belief& a, const ParticleFilter& fa, const Belief& b,
                             const ParticleFilter& fb) {
  PredictionGap g;
  for (std::size_t i = 0; i < a.size(); ++i) {
    g.pos = std::max({g.pos, std::abs(a.x[i] - b.x[i]), std::abs(a.y[i] - b.y[i])});
  }
  const auto da = fa.predicted_distances(), db = fb.predicted_distances();
  REQUIRE(da.size() == db.size());
  for (std::size_t k = 0; k < da.size(); ++k) {
    g.nan_differs += std::isnan(da[k]) != std::isnan(db[k]) ? 1 : 0;
    if (!std::isnan(da[k]) && !std::isnan(db[k]))
      g.dist = std::max(g.dist, std::abs(da[k] - db[k]));
  }
  return g;
}

TEST_CASE("particle filter: lazy prediction, from the window or step-exact, agrees with naive") {
  RolloutPool pool(panda_scene().model, 2);
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  const Belief prior = two_box_prior(24, 5);
  const ExecutedMotion mo = unmeasured_motion(tr, start);
  ParticleFilterConfig lazy_cfg, exact_cfg, naive_cfg;
  exact_cfg.touch_step_margin = 0.001;
  naive_cfg.mode = PredictMode::naive;
  ParticleFilter lazy(panda_scene(), pool, lazy_cfg, kWorld),
      exact(panda_scene(), pool, exact_cfg, kWorld);
  ParticleFilter naive(panda_scene(), pool, naive_cfg, kWorld);
  Belief bl = prior, be = prior, bn = prior;
  const PredictReport rl = lazy.predict(bl, mo);
  const PredictReport re = exact.predict(be, mo);
  const PredictReport rn = naive.predict(bn, mo);
  CHECK(rn.full_physics == 24);
  CHECK(rl.full_physics < 24);
  CHECK(rl.invalid == 0);
  // The step-exact start (the planner's) rolls no more particles and fewer steps; both count the
  // one arm-only rollout.
  CHECK(re.invalid == 0);
  CHECK(re.touched == rl.touched);
  CHECK(re.full_physics <= rl.full_physics);
  CHECK(re.full_physics > 0);
  CHECK(re.physics_steps < rl.physics_steps);
  const auto check_against_naive = [&](const Belief& b, const ParticleFilter& f, const char* name) {
    const std::string label = name;
    CAPTURE(label);
    const PredictionGap g = prediction_gap(b, f, bn, naive);
    MESSAGE(label, " vs naive: max |pose| diff ", g.pos, " m, max |distance| diff ", g.dist, " m");
    CHECK(g.nan_differs == 0);
    CHECK(g.pos < 5e-3);
    CHECK(g.dist < 5e-3);
  };
  check_against_naive(bl, lazy, "from the window");
  check_against_naive(be, exact, "step-exact");
  MESSAGE(rl.full_physics, " and ", re.full_physics, " of 24 particles with full physics; ",
          rl.physics_steps, " and ", re.physics_steps, " physics steps");
  // A hint without recorded steps cannot serve the step-exact start: the filter rolls its own
  // arm-only motion and predicts the same.
  PandaRollouts planner_rollouts(panda_scene(), pool);
  ArmOnlyBuffers planned;
  const ArmOnlySpec spec{&tr, 0, start};
  planner_rollouts.run_arm_only({&spec, 1}, {}, planned);
  Belief hinted = prior;
  const PredictReport rh = exact.predict(hinted, mo, {&planned, 0});
  CHECK(rh.physics_steps == re.physics_steps);
  CHECK(std::equal(be.x.begin(), be.x.end(), hinted.x.begin()));
  // A negative or non-finite margin is refused.
  for (const double bad : {-0.001, kNaN}) {
    ParticleFilterConfig c;
    c.touch_step_margin = bad;
    CHECK_THROWS_AS(ParticleFilter(panda_scene(), pool, c, kWorld), InputError);
  }
}

TEST_CASE("particle filter: settle_steps lets the boxes the motion touched come to rest") {
  RolloutPool pool(panda_scene().model, 2);
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  const Belief prior = two_box_prior(24, 5);
  const ExecutedMotion mo = unmeasured_motion(tr, start);
  constexpr std::size_t kSettle = 75;
  for (const PredictMode mode : {PredictMode::naive, PredictMode::lazy}) {
    CAPTURE(static_cast<int>(mode));
    ParticleFilterConfig cfg;
    cfg.mode = mode;
    ParticleFilter plain(panda_scene(), pool, cfg, kWorld);
    ParticleFilter settling(panda_scene(), pool, cfg,
                            test_world(kWorld.stop_force, 0.001 * static_cast<double>(kSettle)));
    Belief bp = prior, bs = prior;
    const PredictReport rp = plain.predict(bp, mo);
    const PredictReport rs = settling.predict(bs, mo);
    // The measurements' samples are the motion's: the likelihood does not change.
    const auto dp = plain.predicted_distances(), ds = settling.predicted_distances();
    CHECK(std::equal(dp.begin(), dp.end(), ds.begin(), ds.end()));
    CHECK(rs.touched == rp.touched);
    CHECK(rp.touched >= 4);
    CHECK(rs.physics_steps == rp.physics_steps + rs.touched * kSettle);
    // Each pose: the rollout of that particle through the motion with the settle after it
    // (naive: from the start; the untouched ones rest where they were).
    PandaRollouts ro(panda_scene(), pool);
    std::vector<PandaRolloutSpec> specs;
    for (std::size_t i = 0; i < prior.size(); ++i) specs.push_back({&tr, 0, start, prior.pose(i)});
    PandaRolloutOptions opt;
    opt.stop_force = kWorld.stop_force;
    opt.settle_steps = kSettle;
    PandaRolloutBuffers ref;
    ro.run(specs, opt, ref);
    std::size_t changed = 0;
    for (std::size_t i = 0; i < prior.size(); ++i) {
      CAPTURE(i);
      const double* f = ref.final_box_pose.data() + i * 7;
      if (mode == PredictMode::naive) {
        CHECK(bs.x[i] == f[0]);
        CHECK(bs.y[i] == f[1]);
        CHECK(bs.qz[i] == f[6]);
      } else {
        CHECK(std::abs(bs.x[i] - f[0]) < 5e-3);
        CHECK(std::abs(bs.y[i] - f[1]) < 5e-3);
      }
      if (!ref.status[i].touched && mode == PredictMode::lazy) {
        CHECK(bs.x[i] == prior.x[i]);
        CHECK(bs.y[i] == prior.y[i]);
      }
      changed += bs.x[i] != bp.x[i] || bs.y[i] != bp.y[i] || bs.qz[i] != bp.qz[i];
    }
    CHECK(changed >= 1);  // some box was still moving when the motion ended
  }
}

TEST_CASE("particle filter: a planner's arm-only rollout as a hint gives the same prediction") {
  RolloutPool pool(panda_scene().model, 2);
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  // The planner rolled a longer candidate; the robot executed its first 800 steps.
  ExecutedMotion mo;
  mo.start = start;
  mo.commands = tr.prefix(800);
  mo.z.assign(80, 0);
  PandaRollouts planner_rollouts(panda_scene(), pool);
  ArmOnlyBuffers planned;
  const ArmOnlySpec spec{&tr, 0, start};
  planner_rollouts.run_arm_only({&spec, 1}, {}, planned);
  const Belief prior = two_box_prior(16, 8);
  ParticleFilter pf(panda_scene(), pool, {}, kWorld);
  Belief own = prior, hinted = prior;
  const PredictReport a = pf.predict(own, mo);
  const std::vector<double> own_d(pf.predicted_distances().begin(), pf.predicted_distances().end());
  const PredictReport b = pf.predict(hinted, mo, {&planned, 0});
  CHECK(a.full_physics == b.full_physics);
  CHECK(b.physics_steps + 800 == a.physics_steps);
  CHECK(std::equal(own.x.begin(), own.x.end(), hinted.x.begin()));
  CHECK(std::equal(own_d.begin(), own_d.end(), pf.predicted_distances().begin(),
                   [](double u, double v) { return u == v || (std::isnan(u) && std::isnan(v)); }));
  ArmOnlyBuffers tiny;
  CHECK_THROWS_AS(pf.predict(hinted, mo, {&tiny, 0}), InputError);
}

TEST_CASE("particle filter: a contact at a known place concentrates the weight") {
  RolloutPool pool(panda_scene().model, 2);
  ParticleFilterConfig cfg;
  ParticleFilter pf(panda_scene(), pool, cfg, kWorld);
  PandaRollouts truth_ro(panda_scene(), pool);
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  const Pose truth{{0.5, 0.0, 0.03}, {1, 0, 0, 0}};
  const ExecutedMotion mo = measured_motion(truth_ro, tr, start, truth);
  REQUIRE(std::count(mo.z.begin(), mo.z.end(), 1) > 5);
  // Half the particles in the way of the push (consistent), half beside it (never touched).
  const std::size_t n = 20;
  Belief b(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double c = static_cast<double>(i % 10);
    const double y = i < 10 ? 0.0 + 0.002 * (c - 4.5) : 0.2 + 0.01 * c;
    b.set_pose(i, {{0.495 + 0.001 * c, y, 0.03}, with_yaw(0.02 * (c - 4.5))});
  }
  const FilterReport r = pf.step(b, mo, Rng(99).split(0));
  CHECK(r.predict.invalid == 0);
  CHECK_FALSE(r.update.all_rejected);
  check_invariants(b);
  const auto w = b.weights();
  double consistent = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (std::abs(b.y[i]) < 0.1) consistent += w[i];
  }
  MESSAGE("weight on the consistent particles: ", consistent, ", ESS ", r.update.ess_before, " -> ",
          r.update.ess_after, " -> ", r.resample.ess_after, " (resample kind ",
          static_cast<int>(r.resample.kind), ", replaced ", r.resample.replaced, ")");
  CHECK(consistent > 0.99);
  CHECK(r.update.ess_after < r.update.ess_before);
}

TEST_CASE("particle filter: a contact no particle explains moves particles onto it") {
  RolloutPool pool(panda_scene().model, 2);
  PandaRollouts truth_ro(panda_scene(), pool);
  const Pose truth{{0.5, 0.0, 0.03}, {1, 0, 0, 0}};
  const ExecutedMotion mo = push_to_first_contact(truth_ro, truth);
  // Every particle 6 to 8 cm beside the truth: none explains the contact.
  const std::size_t n = 40;
  Belief far(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double c = static_cast<double>(i % 10);
    far.set_pose(i, {{0.49 + 0.002 * c, 0.06 + 0.002 * c, 0.03}, with_yaw(0.03 * (c - 4.5))});
  }
  const auto mean_log_lik = [&](const Belief& b) { return mean_log_likelihood(pool, b, mo); };
  double score_last = 0, score_seq = 0;
  for (const bool sequence : {false, true}) {
    ParticleFilterConfig cfg;
    cfg.resample.score_sequence = sequence;
    ParticleFilter pf(panda_scene(), pool, cfg, kWorld);
    Belief b = far;
    const FilterReport r = pf.step(b, mo, Rng(5).split(0));
    CHECK(r.resample.kind == ResampleKind::contact_aware);
    CHECK(r.resample.replaced >= n / 2);
    check_invariants(b);
    (sequence ? score_seq : score_last) = mean_log_lik(b);
  }
  const double before = mean_log_lik(far);
  MESSAGE("mean log-likelihood of the motion: before ", before, ", after (last measurement) ",
          score_last, ", after (whole motion) ", score_seq);
  // Scored on the last measurement alone (the paper), the replacements touch the hand at the end
  // but often sit where it passed earlier without a contact: the set explains the whole motion
  // worse than before. Scored on every measurement, better.
  CHECK(score_seq > before);
  CHECK(score_seq > score_last);
  // Without the share, the paper's floor rule alone: no weight is low, nothing happens.
  ParticleFilterConfig paper;
  paper.resample.contact_replace_share = 0;
  paper.resample.weight_floor_factor = 1e-3;
  ParticleFilter pf(panda_scene(), pool, paper, kWorld);
  Belief b = far;
  CHECK(pf.step(b, mo, Rng(5).split(0)).resample.kind == ResampleKind::none);
}

TEST_CASE("particle filter: contact_resampling_trigger any resamples on a mid-motion contact") {
  RolloutPool pool(panda_scene().model, 2);
  PandaRollouts truth_ro(panda_scene(), pool);
  const Pose truth{{0.5, 0.0, 0.03}, {1, 0, 0, 0}};
  // The push up to its first contact reading j, and the same push five readings longer, the
  // readings after j negative: its positive reading is mid-motion.
  const ExecutedMotion at_contact = push_to_first_contact(truth_ro, truth);
  const std::size_t j = at_contact.z.size();
  JointState start;
  const JointTrajectory& push = push_trajectory(start);
  ExecutedMotion longer = at_contact;
  REQUIRE(push.steps() >= (j + 5) * kPeriod);
  longer.commands = push.prefix((j + 5) * kPeriod);
  longer.z.resize(j + 5, 0);
  REQUIRE(longer.z[j - 1] == 1);
  REQUIRE(longer.z.back() == 0);
  // Every particle 6 to 8 cm beside the truth, uniform weights: no weight is low, so only a
  // contact triggers resampling.
  const std::size_t n = 40;
  Belief far(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double c = static_cast<double>(i % 10);
    far.set_pose(i, {{0.49 + 0.002 * c, 0.06 + 0.002 * c, 0.03}, with_yaw(0.03 * (c - 4.5))});
  }
  const auto resampled = [&](ContactTrigger trigger, bool sequence, const ExecutedMotion& mo,
                             ResampleReport& report) {
    ParticleFilterConfig cfg;
    cfg.resample.contact_trigger = trigger;
    cfg.resample.score_sequence = sequence;
    ParticleFilter pf(panda_scene(), pool, cfg, kWorld);
    Belief predicted = far;
    pf.predict(predicted, mo);  // the arm-only path and end configuration
    Belief b = far;
    report = pf.resample(b, mo, Rng(5).split(0));
    return b;
  };
  const auto same = [](const Belief& a, const Belief& b) {
    return a.x == b.x && a.y == b.y && a.qz == b.qz && a.qw == b.qw && a.log_w == b.log_w;
  };
  for (const bool sequence : {true, false}) {
    CAPTURE(sequence);
    ResampleReport last, any, reference, any_at_end, last_at_end;
    // The default looks at the last reading alone: nothing happens.
    const Belief bl = resampled(ContactTrigger::last, sequence, longer, last);
    CHECK(last.kind == ResampleKind::none);
    CHECK(same(bl, far));
    // any: contact-aware, as if the motion had ended at its last positive reading (scored at the
    // arm-only configuration there, the readings before it for the sequence): the same
    // replacements, bit for bit, as the default on the motion cut there.
    const Belief ba = resampled(ContactTrigger::any, sequence, longer, any);
    const Belief br = resampled(ContactTrigger::last, sequence, at_contact, reference);
    CHECK(any.kind == ResampleKind::contact_aware);
    CHECK(reference.kind == ResampleKind::contact_aware);
    CHECK(any.replaced >= n / 2);
    CHECK(any.replaced == reference.replaced);
    CHECK(same(ba, br));
    // A motion that ends in its contact: any is last.
    const Belief bae = resampled(ContactTrigger::any, sequence, at_contact, any_at_end);
    CHECK(any_at_end.kind == ResampleKind::contact_aware);
    CHECK(same(bae, br));
  }
  // A motion with two positive readings scores at the later one: a contact added early in the
  // motion changes nothing when the sequence is not scored.
  ExecutedMotion two = longer;
  two.z[2] = 1;
  ResampleReport r_two, r_one;
  const Belief b_two = resampled(ContactTrigger::any, false, two, r_two);
  const Belief b_one = resampled(ContactTrigger::any, false, longer, r_one);
  CHECK(r_two.kind == ResampleKind::contact_aware);
  CHECK(same(b_two, b_one));
}

TEST_CASE("particle filter: early_stop_likelihood scales the stopped-early particles alone") {
  RolloutPool pool(panda_scene().model, 2);
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  const Belief prior = two_box_prior(24, 5);
  // The executed push went through with no contact reading, while the modelled early stop at 2 N
  // ends the rollouts of the particles in its way.
  const WorldModel world = test_world(2.0);
  const ExecutedMotion mo = unmeasured_motion(tr, start);
  // Which particles stop more than one reading before the motion's end, by full rollouts.
  PandaRollouts ro(panda_scene(), pool);
  std::vector<PandaRolloutSpec> specs;
  for (std::size_t i = 0; i < prior.size(); ++i) specs.push_back({&tr, 0, start, prior.pose(i)});
  PandaRolloutOptions opt;
  opt.sample_every = kPeriod;
  opt.stop_force = world.stop_force;
  PandaRolloutBuffers ref;
  ro.run(specs, opt, ref);
  std::vector<int> stopped(prior.size(), 0);
  for (std::size_t i = 0; i < prior.size(); ++i) {
    const RolloutStatus& st = ref.status[i];
    REQUIRE(st.valid());
    stopped[i] = st.touched && st.end_step + kPeriod < tr.steps() ? 1 : 0;
  }
  const int n_stopped = std::accumulate(stopped.begin(), stopped.end(), 0);
  MESSAGE(n_stopped, " of 24 particles stop early");
  REQUIRE(n_stopped >= 2);
  REQUIRE(n_stopped < 24);
  const auto updated = [&](double factor, std::vector<double>* ll) {
    ParticleFilterConfig cfg;
    cfg.mode = PredictMode::naive;
    cfg.early_stop_likelihood = factor;
    ParticleFilter pf(panda_scene(), pool, cfg, world);
    Belief b = prior;
    for (double& lw : b.log_w) lw = 0;
    pf.predict(b, mo);
    if (ll) {
      ll->assign(b.size(), 0.0);
      sequence_log_likelihood(pf.measurement(), mo.z,
                              pf.predicted_distances().subspan(b.size(), mo.z.size() * b.size()),
                              *ll);
    }
    pf.update(b, mo);
    return std::vector<double>(b.log_w.begin(), b.log_w.end());
  };
  std::vector<double> ll;
  const std::vector<double> none = updated(1.0, &ll);
  // 1: the weights are the readings' likelihood alone, stopped or not.
  for (std::size_t i = 1; i < none.size(); ++i) {
    CHECK(none[i] - none[0] == doctest::Approx(ll[i] - ll[0]).epsilon(1e-12));
  }
  // Otherwise a stopped particle's weight, against an unstopped one's, moves by log(factor).
  const auto free =
      static_cast<std::size_t>(std::find(stopped.begin(), stopped.end(), 0) - stopped.begin());
  for (const double factor : {1e-3, 0.25}) {
    CAPTURE(factor);
    const std::vector<double> lw = updated(factor, nullptr);
    for (std::size_t i = 0; i < lw.size(); ++i) {
      CAPTURE(i);
      const double shift = (lw[i] - lw[free]) - (none[i] - none[free]);
      CHECK(shift == doctest::Approx(stopped[i] ? std::log(factor) : 0.0).epsilon(1e-9));
    }
  }
  // (0, 1] only.
  for (const double bad : {0.0, -0.5, 1.5, kNaN}) {
    ParticleFilterConfig c;
    c.early_stop_likelihood = bad;
    CHECK_THROWS_AS(ParticleFilter(panda_scene(), pool, c, world), InputError);
  }
}

TEST_CASE("particle filter: the moves' target is the recorded motions' likelihood plus the prior") {
  RolloutPool pool(panda_scene().model, 2);
  PandaRollouts truth_ro(panda_scene(), pool);
  const Pose truth{{0.5, 0.0, 0.03}, {1, 0, 0, 0}};
  const ExecutedMotion earlier = poke_beside(truth_ro, truth);
  PriorConfig prior;
  prior.modes[0] = truth;
  prior.modes[1] = {{0.5, 0.2, 0.03}, with_yaw(0.3)};
  for (const ReadingGrouping grouping : {ReadingGrouping::each, ReadingGrouping::runs}) {
    ParticleFilterConfig cfg;
    cfg.resample.move_steps = 1;
    cfg.grouping = grouping;
    ParticleFilter pf(panda_scene(), pool, cfg, kWorld);
    pf.set_prior(prior);
    // Probes in front of the poke, their near ends 0 to 8.7 cm from it.
    const std::size_t n = 30;
    Belief probe(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double c = static_cast<double>(i);
      probe.set_pose(i, {{0.47 + 0.05 + 0.003 * c, 0.045, 0.03}, with_yaw(0.01 * (c - 15))});
    }
    std::vector<double> target(n);
    pf.move_target(probe, target);
    for (std::size_t i = 0; i < n; ++i) {
      CHECK(target[i] == doctest::Approx(prior_log_density(prior, probe.pose(i))).epsilon(1e-12));
    }
    Belief b = probe;
    pf.step(b, earlier, Rng(3).split(0));
    REQUIRE(pf.history_size() == 1);
    REQUIRE(pf.prior_active());
    // The second way: the poke's sequence log-likelihood from a separate filter's prediction.
    ParticleFilterConfig ec;
    ec.resample_enabled = false;
    ec.grouping = grouping;
    ParticleFilter eval(panda_scene(), pool, ec, kWorld);
    Belief u = probe;
    const PredictReport pr = eval.predict(u, earlier);
    CHECK(pr.touched < n / 2);
    std::vector<double> ll(n);
    sequence_log_likelihood(eval.measurement(), earlier.z,
                            eval.predicted_distances().subspan(n, earlier.z.size() * n), ll);
    pf.move_target(probe, target);
    // On the probes the poke left where they were (the target assumes a resting box). The target
    // measures along the arm-only path; the prediction rolls a probe near the hand out with full
    // physics, where a graze changes the arm's path a little: 0.2 % apart at most.
    std::size_t compared = 0;
    double lo = 0, hi = -kInf;
    for (std::size_t i = 0; i < n; ++i) {
      if (u.x[i] != probe.x[i] || u.y[i] != probe.y[i] || u.qz[i] != probe.qz[i]) continue;
      const double expected = ll[i] + prior_log_density(prior, probe.pose(i));
      CHECK(target[i] == doctest::Approx(expected).epsilon(2.5e-3));
      lo = std::min(lo, ll[i]);
      hi = std::max(hi, ll[i]);
      ++compared;
    }
    CHECK(compared >= n / 2);
    // The poke tells them apart (runs: its no-contact readings are one factor, at each probe's
    // closest approach to the hand, 0.05 nats apart here; each: more than 1).
    CHECK(hi - lo > (grouping == ReadingGrouping::each ? 1.0 : 0.02));
    // Without the recorded motion the target is the prior again.
    pf.clear_history();
    CHECK(pf.history_size() == 0);
    pf.move_target(probe, target);
    for (std::size_t i = 0; i < n; ++i) {
      CHECK(target[i] == doctest::Approx(prior_log_density(prior, probe.pose(i))).epsilon(1e-12));
    }
    CHECK_THROWS_AS(pf.set_prior(PriorConfig{{}, 0.0, 0.4, {}}), InputError);
    CHECK_THROWS_AS(pf.move_target(probe, std::span<double>(target).first(3)), InputError);
  }
}

TEST_CASE("particle filter: after a push the moves' target is the pushed belief's kernel density") {
  RolloutPool pool(panda_scene().model, 2);
  PandaRollouts truth_ro(panda_scene(), pool);
  const Pose truth{{0.5, 0.0, 0.03}, {1, 0, 0, 0}};
  const ExecutedMotion mo = contact_throughout();
  // Every particle in the way of the push: all are pushed.
  const std::size_t n = 20;
  Belief b(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double c = static_cast<double>(i);
    b.set_pose(i, {{0.5 + 0.0005 * c, 0.001 * (c - 10), 0.03}, with_yaw(0.005 * (c - 10))});
  }
  ParticleFilterConfig cfg;
  cfg.resample.move_steps = 1;
  ParticleFilter pf(panda_scene(), pool, cfg, test_world(kInf));  // the push goes through
  const PriorConfig prior{{truth, truth}, 0.05, 0.4, {}};
  pf.set_prior(prior);
  pf.step(b, mo, Rng(4).split(0));
  CHECK_FALSE(pf.prior_active());
  CHECK(pf.history_size() == 1);
  const Belief& a = pf.move_anchor();
  REQUIRE(a.size() == n);
  CHECK(a.x[0] > 0.55);  // where the push left the boxes
  const PoseNoise h = pf.move_anchor_bandwidth();
  CHECK(h.x >= cfg.resample.systematic_jitter.x);
  CHECK(h.yaw >= cfg.resample.systematic_jitter.yaw);
  // Probes 30 cm beside the push, where the motion's likelihood is the same for all: target
  // differences are the kernel density's, computed here from the anchor.
  const std::size_t m = 8;
  Belief probe(m);
  for (std::size_t k = 0; k < m; ++k) {
    const double c = static_cast<double>(k);
    probe.set_pose(k, {{0.56 + 0.004 * c, 0.30, 0.03}, with_yaw(0.05 * c)});
  }
  std::vector<double> target(m);
  pf.move_target(probe, target);
  const auto w = a.weights();
  const auto kde = [&](const Pose& p) {  // log sum_i w_i N(p; anchor_i, h), by log-sum-exp
    std::vector<double> e(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double dx = (p.pos[0] - a.x[i]) / h.x, dy = (p.pos[1] - a.y[i]) / h.y;
      const double dyaw = std::remainder(yaw_of(p.quat) - a.yaw(i), 2 * 3.141592653589793) / h.yaw;
      e[i] = std::log(w[i]) - 0.5 * (dx * dx + dy * dy + dyaw * dyaw);
    }
    const double top = *std::max_element(e.begin(), e.end());
    double sum = 0;
    for (double v : e) sum += std::exp(v - top);
    return top + std::log(sum);
  };
  for (std::size_t k = 1; k < m; ++k) {
    CHECK(target[k] - target[0] ==
          doctest::Approx(kde(probe.pose(k)) - kde(probe.pose(0))).epsilon(1e-6));
  }
  // A later set_prior drops the anchor.
  pf.set_prior(prior);
  CHECK(pf.move_anchor().size() == 0);
}

TEST_CASE("particle filter: the moves keep a sample of the prior a sample of the prior") {
  // Metropolis-Hastings against the prior alone (no motion recorded): 20 sweeps with steps of
  // half the spread leave the sample's spread where it was. Accepting every step instead would
  // inflate the standard deviation by sqrt(1 + 20 / 4) = 2.4.
  RolloutPool pool(panda_scene().model, 1);
  PriorConfig prior;
  prior.modes[0] = {{0.5, 0.0, 0.03}, {1, 0, 0, 0}};
  prior.modes[1] = {{0.5, 0.2, 0.03}, {1, 0, 0, 0}};
  ParticleFilterConfig cfg;
  cfg.resample.move_steps = 20;
  ParticleFilter pf(panda_scene(), pool, cfg, kWorld);
  const std::size_t n = 4000;
  Belief b = sample_prior(prior, n, Rng(11));
  const auto moments = [&](const AlignedVector& v) {
    double m = 0, m2 = 0;
    for (double x : v) m += x / static_cast<double>(n);
    for (double x : v) m2 += (x - m) * (x - m) / static_cast<double>(n - 1);
    return std::array<double, 2>{m, std::sqrt(m2)};
  };
  const auto x0 = moments(b.x), y0 = moments(b.y);
  CHECK(pf.move(b, Rng(12)) == std::pair<std::size_t, std::size_t>{0, 0});  // no prior yet
  pf.set_prior(prior);
  const auto [proposed, accepted] = pf.move(b, Rng(12));
  CHECK(proposed == 20 * n);
  const double rate = static_cast<double>(accepted) / static_cast<double>(proposed);
  MESSAGE("acceptance ", rate);
  CHECK(rate > 0.3);
  const auto x1 = moments(b.x), y1 = moments(b.y);
  CHECK(x1[0] == doctest::Approx(x0[0]).epsilon(0.01));
  CHECK(x1[1] == doctest::Approx(x0[1]).epsilon(0.08));
  CHECK(y1[0] == doctest::Approx(y0[0]).epsilon(0.05));
  CHECK(y1[1] == doctest::Approx(y0[1]).epsilon(0.08));
  check_invariants(b);
}

TEST_CASE("particle filter: a diverged particle rollout is dropped, the filter stays valid") {
  RolloutPool pool(panda_scene().model, 2);
  ParticleFilterConfig cfg;
  cfg.mode = PredictMode::naive;
  ParticleFilter pf(panda_scene(), pool, cfg, kWorld);
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  Belief b(6);
  for (std::size_t i = 0; i < b.size(); ++i) {
    b.set_pose(i, {{0.5 + 0.01 * static_cast<double>(i), 0.3, 0.03}, {1, 0, 0, 0}});
  }
  b.x[3] = kNaN;  // a corrupted particle: its rollout is invalid
  const ExecutedMotion mo = unmeasured_motion(tr, start);
  const FilterReport r = pf.step(b, mo, Rng(1).split(0));
  CHECK(r.predict.invalid == 1);
  CHECK(r.update.dropped == 1);
  CHECK(r.resample.kind == ResampleKind::systematic);
  check_invariants(b);
  for (std::size_t i = 0; i < b.size(); ++i) CHECK(std::isfinite(b.x[i]));
  ExecutedMotion wrong = mo;
  wrong.z.pop_back();
  CHECK_THROWS_AS(pf.predict(b, wrong), InputError);
}

TEST_CASE("particle filter: the same belief for 1 and 2 threads, bit for bit") {
  JointState start;
  const JointTrajectory& tr = push_trajectory(start);
  RolloutPool p1(panda_scene().model, 1), p2(panda_scene().model, 2);
  PandaRollouts truth_ro(panda_scene(), p1);
  const ExecutedMotion mo = measured_motion(truth_ro, tr, start, {{0.5, 0.0, 0.03}, {1, 0, 0, 0}});
  const Belief prior = two_box_prior(20, 21);
  ParticleFilter f1(panda_scene(), p1, {}, kWorld), f2(panda_scene(), p2, {}, kWorld);
  Belief a = prior, b = prior;
  const FilterReport ra = f1.step(a, mo, Rng(4).split(0));
  const FilterReport rb = f2.step(b, mo, Rng(4).split(0));
  CHECK(ra.predict.full_physics == rb.predict.full_physics);
  CHECK(ra.resample.kind == rb.resample.kind);
  auto same = [](const AlignedVector& u, const AlignedVector& v) {
    return std::memcmp(u.data(), v.data(), u.size() * sizeof(double)) == 0;
  };
  CHECK(same(a.x, b.x));
  CHECK(same(a.y, b.y));
  CHECK(same(a.qz, b.qz));
  CHECK(same(a.log_w, b.log_w));
  check_invariants(a);
}
