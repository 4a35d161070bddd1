// The planar filter ablation (the paper's Table II): a short version of the experiment gives
// consistent statistics and the MSE criterion of issue 4; the contact signal is the truth's
// lagged, thresholded contact force (recomputed here from the recorded force trace), not the
// binary model; the guarded motion holds the servo target after the first positive reading and
// moves the box little; a run's outcome does not depend on the thread count, the batch size or
// the number of runs; lazy prediction agrees with full physics; bad configurations and scenes are
// rejected.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/experiments/filter_ablation.hpp"
#include "tbe/sim/simulated_config.hpp"

namespace {

using namespace tbe;

const PlanarScene& planar_scene() {
  static const PlanarScene s = PlanarScene::load(std::string(TBE_SCENE_DIR) + "/planar_box.xml");
  return s;
}

FilterAblationConfig config(std::size_t runs) {
  FilterAblationConfig c;
  c.runs = runs;
  c.particles = 15;
  c.seed = 1;
  return c;
}

// The 300-run experiment, made once for the test cases that read it.
const FilterAblationResult& short_experiment() {
  static const FilterAblationResult r = run_filter_ablation(planar_scene(), config(300), 2);
  return r;
}

const AblationStats& stats(const FilterAblationResult& r, AblationVariant v) {
  return r.stats[static_cast<std::size_t>(v)];
}

void check_same_stats(const AblationStats& a, const AblationStats& b) {
  CHECK(a.count == b.count);
  CHECK(a.mse_mean == b.mse_mean);
  CHECK(a.mse_std == b.mse_std);
  CHECK(a.prior_mse_mean == b.prior_mse_mean);
  CHECK(a.ap_floor_mean == b.ap_floor_mean);
  CHECK(a.ap_uniform_mean == b.ap_uniform_mean);
  CHECK(a.ess_over_n_mean == b.ess_over_n_mean);
  CHECK(a.ess_over_n_std == b.ess_over_n_std);
}

// Truth physics steps per measurement period.
std::size_t truth_steps_per_period(const FilterAblationResult& r) {
  return static_cast<std::size_t>(std::lround(r.config.period / r.config.truth_timestep));
}

void check_same_run(const AblationRun& a, const AblationRun& b) {
  CHECK(a.valid == b.valid);
  CHECK(a.contact_steps == b.contact_steps);
  CHECK(a.positives == b.positives);
  CHECK(a.physics_steps == b.physics_steps);
  CHECK(a.initial_mse == b.initial_mse);
  CHECK(a.stop_step == b.stop_step);
  CHECK(a.truth_shift_xy == b.truth_shift_xy);
  CHECK(a.truth_shift_yaw == b.truth_shift_yaw);
  for (std::size_t v = 0; v < kAblationVariants; ++v) {
    CHECK(a.outcome[v].mse == b.outcome[v].mse);
    CHECK(a.outcome[v].ap_floor == b.outcome[v].ap_floor);
    CHECK(a.outcome[v].ap_uniform == b.outcome[v].ap_uniform);
    CHECK(a.outcome[v].ess_over_n == b.outcome[v].ess_over_n);
    CHECK(a.outcome[v].resample_systematic == b.outcome[v].resample_systematic);
    CHECK(a.outcome[v].resample_contact == b.outcome[v].resample_contact);
    CHECK(a.outcome[v].dropped == b.outcome[v].dropped);
  }
}

}  // namespace

TEST_CASE(
    "filter ablation, 300 runs: consistent statistics, resampling keeps every particle "
    "active, MSE criterion" *
    doctest::test_suite("slow")) {
  const FilterAblationResult& r = short_experiment();
  REQUIRE(r.runs.size() == 300);
  CHECK(r.valid_runs == 300);
  CHECK(r.contact_runs > 150);  // the sweeps do reach the box in most runs
  CHECK(r.steps == 30);
  CHECK(r.active_threshold == doctest::Approx(0.1 / 15));
  CHECK(r.trigger_threshold == doctest::Approx(tbe::kPaperWeightFloorFactor / 15));
  CHECK(r.config.yaw_scale == doctest::Approx(0.05));

  const AblationStats& b = stats(r, AblationVariant::binary);
  const AblationStats& s = stats(r, AblationVariant::smooth);
  const AblationStats& rs = stats(r, AblationVariant::smooth_resampled);
  MESSAGE("AP floor ", b.ap_floor_mean, ", ", s.ap_floor_mean, ", ", rs.ap_floor_mean,
          "; MSE (m^2) ", b.mse_mean, " +- ", b.mse_std, ", ", s.mse_mean, ", ", rs.mse_mean,
          "; prior ", b.prior_mse_mean);
  CHECK(rs.ap_floor_mean > 0.99);  // resampling leaves (almost) no low-weight particle
  CHECK(b.ap_floor_mean < rs.ap_floor_mean);
  CHECK(s.ap_floor_mean < rs.ap_floor_mean);
  CHECK(rs.mse_mean <= b.mse_mean + b.mse_std);
  for (const AblationStats* st : {&b, &s, &rs}) {
    CHECK(st->count == 300);
    CHECK(st->prior_mse_mean == doctest::Approx(r.initial_mse_mean));
    CHECK(st->mse_over_prior == doctest::Approx(st->mse_mean / st->prior_mse_mean));
    CHECK(st->ap_uniform_mean <= st->ap_floor_mean);
    CHECK(st->ess_over_n_mean > 0.0);
    CHECK(st->ess_over_n_mean <= 1.0);
  }

  for (const AblationRun& run : r.runs) {
    for (const AblationOutcome& o : run.outcome) {
      CHECK(std::isfinite(o.mse));
      CHECK(o.mse >= 0.0);
      CHECK(o.ap_floor >= 0.0);
      CHECK(o.ap_floor <= 1.0);
      CHECK(o.ap_uniform <= o.ap);  // 1 / N > ap_threshold_factor / N
      CHECK(o.ap <= o.ap_floor);    // ap_threshold_factor > weight_floor_factor
      CHECK(o.ap_uniform > 0.0);    // the heaviest particle weighs >= 1 / N
      CHECK(o.ess_over_n >= 1.0 / 15.0 - 1e-9);
      CHECK(o.ess_over_n <= 1.0 + 1e-9);
    }
    // Only smooth_resampled resamples.
    CHECK(run.outcome[0].resample_systematic + run.outcome[0].resample_contact == 0);
    CHECK(run.outcome[1].resample_systematic + run.outcome[1].resample_contact == 0);
    CHECK(run.positives <= r.steps);
    CHECK(run.contact_steps <= r.steps);
  }
}

TEST_CASE("filter ablation: a run depends only on (seed, index), not on threads or batches" *
          doctest::test_suite("slow")) {
  const FilterAblationResult& full = short_experiment();
  FilterAblationConfig c = config(24);
  c.record_runs = 3;
  const FilterAblationResult one = run_filter_ablation(planar_scene(), c, 1);
  c.batch_runs = 5;
  const FilterAblationResult two = run_filter_ablation(planar_scene(), c, 2);
  CHECK(one.threads == 1);
  for (std::size_t i = 0; i < 24; ++i) {
    CAPTURE(i);
    check_same_run(one.runs[i], two.runs[i]);
    check_same_run(one.runs[i], full.runs[i]);  // the first 24 of 300 runs
  }
  for (std::size_t v = 0; v < kAblationVariants; ++v) {
    check_same_stats(one.stats[v], two.stats[v]);
  }
  CHECK(one.displacement.xy_p95 == two.displacement.xy_p95);
  CHECK(one.displacement.yaw_median == two.displacement.yaw_median);
  REQUIRE(one.traces.size() == 3);
  for (std::size_t i = 0; i < 3; ++i) {
    CHECK(one.traces[i].probe == two.traces[i].probe);
    CHECK(one.traces[i].z == two.traces[i].z);
    CHECK(one.traces[i].force == two.traces[i].force);
    CHECK(one.traces[i].sensed == two.traces[i].sensed);
    CHECK(one.traces[i].target == two.traces[i].target);
    for (std::size_t v = 0; v < kAblationVariants; ++v) {
      CHECK(one.traces[i].final[v] == two.traces[i].final[v]);
    }
  }
  // Another seed is another experiment.
  c.seed = 2;
  const FilterAblationResult other = run_filter_ablation(planar_scene(), c, 2);
  CHECK(other.runs[0].initial_mse != one.runs[0].initial_mse);
}

TEST_CASE("filter ablation: lazy prediction agrees with full physics for every particle") {
  FilterAblationConfig c = config(16);
  c.record_runs = 16;
  const FilterAblationResult lazy = run_filter_ablation(planar_scene(), c, 2);
  c.mode = PredictMode::naive;
  const FilterAblationResult naive = run_filter_ablation(planar_scene(), c, 2);
  std::uint64_t lazy_steps = 0, naive_steps = 0;
  for (std::size_t i = 0; i < c.runs; ++i) {
    CAPTURE(i);
    lazy_steps += lazy.runs[i].physics_steps;
    naive_steps += naive.runs[i].physics_steps;
    for (std::size_t v = 0; v < kAblationVariants; ++v) {
      CHECK(lazy.runs[i].outcome[v].mse ==
            doctest::Approx(naive.runs[i].outcome[v].mse).epsilon(1e-6));
      CHECK(lazy.runs[i].outcome[v].ap_floor == naive.runs[i].outcome[v].ap_floor);
      const auto& fl = lazy.traces[i].final[v];
      const auto& fn = naive.traces[i].final[v];
      REQUIRE(fl.size() == fn.size());
      for (std::size_t k = 0; k < fl.size(); ++k)
        CHECK(fl[k] == doctest::Approx(fn[k]).epsilon(1e-6));
    }
  }
  MESSAGE("physics steps lazy ", lazy_steps, ", naive ", naive_steps);
  CHECK(lazy_steps < naive_steps);
}

TEST_CASE("filter ablation: z_k is the truth's lagged contact force thresholded, not c_k") {
  FilterAblationConfig c = config(24);
  c.force_noise = 0.0;  // so that z_k is a function of the recorded force alone
  c.record_runs = 24;
  const FilterAblationResult r = run_filter_ablation(planar_scene(), c, 2);
  const std::size_t per = truth_steps_per_period(r);
  // The sensor's low-pass, written out again: exact for a force held over one physics step.
  const double a = 1.0 - std::exp(-r.config.truth_timestep / c.force_lag);
  std::size_t touched = 0, differs = 0, lagged = 0;
  for (std::size_t i = 0; i < r.traces.size(); ++i) {
    CAPTURE(i);
    const AblationRun& run = r.runs[i];
    const AblationTrace& t = r.traces[i];
    REQUIRE(run.valid);
    REQUIRE(t.force.size() == r.steps * per);
    double f = 0.0;
    for (std::size_t k = 1; k <= r.steps; ++k) {
      CAPTURE(k);
      for (std::size_t j = (k - 1) * per; j < k * per; ++j) {
        CHECK(t.force[j] >= 0.0);  // a normal force pushes
        f += a * (t.force[j] - f);
      }
      CHECK(t.sensed[k - 1] == doctest::Approx(f).epsilon(1e-12));
      const bool z = t.z[k - 1] != 0;
      CHECK(z == (f > c.force_threshold));
      if (z != (t.contact[k - 1] != 0)) ++differs;
      // A touch already under way whose lagged force has not yet reached the threshold.
      if (t.contact[k - 1] != 0 && !z && t.force[k * per - 1] > c.force_threshold) ++lagged;
    }
    const bool any_force =
        std::any_of(t.force.begin(), t.force.end(), [](double x) { return x > 0; });
    if (run.contact_steps > 0) ++touched;
    if (!any_force)
      CHECK(run.positives == 0);  // no force, no reading: not the binary model's alpha_fp
  }
  MESSAGE(touched, " runs touched, ", differs, " readings z_k != c_k, ", lagged, " lagged");
  CHECK(touched >= 12);
  // The exact-truth particle is not scored with the sensor's own likelihood: the binary model
  // says z_k = c_k with probability alpha_tp or 1 - alpha_fp, the sensor (noise 0) differs from
  // c_k deterministically at these readings.
  CHECK(differs > 0);
  CHECK(lagged > 0);
}

TEST_CASE("filter ablation: the servo target holds after the first positive reading") {
  FilterAblationConfig c = config(24);
  c.record_runs = 24;
  const FilterAblationResult r = run_filter_ablation(planar_scene(), c, 2);
  const std::size_t per = truth_steps_per_period(r);
  const double sweep = c.sweep_before + c.sweep_after;
  std::size_t stopped = 0;
  for (std::size_t i = 0; i < r.traces.size(); ++i) {
    CAPTURE(i);
    const AblationRun& run = r.runs[i];
    const AblationTrace& t = r.traces[i];
    REQUIRE(run.valid);
    CHECK(run.truth_shift_xy == doctest::Approx(std::hypot(t.truth_end[0] - t.truth_start[0],
                                                           t.truth_end[1] - t.truth_start[1])));
    CHECK(run.truth_shift_xy < 0.25 * sweep);
    const auto first = std::find(t.z.begin(), t.z.end(), std::uint8_t{1});
    if (first == t.z.end()) {
      CHECK(run.stop_step == 0);
      continue;
    }
    ++stopped;
    const auto k = static_cast<std::size_t>(first - t.z.begin()) + 1;
    REQUIRE(run.stop_step == k);
    // Held from the first physics step after t_k to the end of the sweep.
    for (std::size_t j = k * per; j < r.steps * per; ++j) {
      CHECK(t.target[2 * j] == t.target[2 * k * per]);
      CHECK(t.target[2 * j + 1] == t.target[2 * k * per + 1]);
    }
    // And before, it moved: the plan is still being followed in the period of the reading.
    const std::size_t j = k * per - 1;
    CHECK((t.target[2 * j] != t.target[2 * j - 2] || t.target[2 * j + 1] != t.target[2 * j - 1]));
  }
  MESSAGE(stopped, " of ", r.traces.size(), " runs stopped");
  CHECK(stopped >= 12);

  // Without the guarded stop the same sweeps push the box much further.
  c.guarded_stop = false;
  c.record_runs = 0;
  const FilterAblationResult free = run_filter_ablation(planar_scene(), c, 2);
  MESSAGE("truth moved, mean: guarded ", r.displacement.xy_mean, " m, unguarded ",
          free.displacement.xy_mean, " m");
  CHECK(free.stopped_runs == 0);
  CHECK(r.displacement.xy_mean < 0.5 * free.displacement.xy_mean);
  CHECK(r.displacement.xy_p95 < 0.1 * sweep);
  CHECK(r.displacement.xy_median <= r.displacement.xy_p95);
}

TEST_CASE("filter ablation: progress after each batch, on the calling thread") {
  FilterAblationConfig c = config(10);
  c.batch_runs = 4;
  std::vector<std::pair<std::size_t, std::size_t>> calls;
  run_filter_ablation(planar_scene(), c, 2, [&](std::size_t done, std::size_t total) {
    calls.emplace_back(done, total);
  });
  const std::vector<std::pair<std::size_t, std::size_t>> want = {{4, 10}, {8, 10}, {10, 10}};
  CHECK(calls == want);
}

TEST_CASE("filter ablation: one paper weight floor for Table I's paper filter and Table II") {
  const auto paper =
      tbe::load_simulated_config(std::string(TBE_SOURCE_DIR) + "/tools/configs/paper_filter.yaml");
  CHECK(paper.episode.filter.resample.weight_floor_factor == tbe::kPaperWeightFloorFactor);
  CHECK(FilterAblationConfig{}.resample.weight_floor_factor == tbe::kPaperWeightFloorFactor);
  // Active particles are counted at their own threshold, not at the resampling trigger.
  CHECK(FilterAblationConfig{}.ap_threshold_factor != tbe::kPaperWeightFloorFactor);
}

TEST_CASE("filter ablation: bad configurations throw InputError") {
  auto bad = [](auto&& edit) {
    FilterAblationConfig c = config(1);
    edit(c);
    CHECK_THROWS_AS(run_filter_ablation(planar_scene(), c, 1), InputError);
  };
  bad([](FilterAblationConfig& c) { c.runs = 0; });
  bad([](FilterAblationConfig& c) { c.particles = 0; });
  bad([](FilterAblationConfig& c) { c.period = 0.0123; });  // not a whole number of steps
  bad([](FilterAblationConfig& c) { c.filter_timestep = 0.05; });
  bad([](FilterAblationConfig& c) { c.duration = 0.01; });  // shorter than one period
  bad([](FilterAblationConfig& c) { c.belief_sigma_pos = -1.0; });
  bad([](FilterAblationConfig& c) { c.truth_sigma_yaw = std::nan(""); });
  bad([](FilterAblationConfig& c) { c.contact.alpha_tp = 1.5; });
  bad([](FilterAblationConfig& c) { c.resample.weight_floor_factor = 2.0; });
  bad([](FilterAblationConfig& c) { c.near_contact_margin = 0.0; });
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  constexpr double inf = std::numeric_limits<double>::infinity();
  for (double v : {nan, inf, -1.0, 0.0}) {
    CAPTURE(v);
    bad([v](FilterAblationConfig& c) { c.force_threshold = v; });
  }
  for (double v : {nan, inf, -0.1}) {
    CAPTURE(v);
    bad([v](FilterAblationConfig& c) { c.force_noise = v; });
    bad([v](FilterAblationConfig& c) { c.force_lag = v; });
  }
  FilterAblationConfig c = config(1);
  CHECK_THROWS_AS(run_filter_ablation(planar_scene(), c, -1), InputError);
}

TEST_CASE("filter ablation: a planar scene with a rotated box body is rejected") {
  std::ifstream in(std::string(TBE_SCENE_DIR) + "/planar_box.xml");
  std::stringstream text;
  text << in.rdbuf();
  std::string xml = text.str();
  const std::string from = R"(<body name="box" pos="0 0 0.03">)";
  const auto at = xml.find(from);
  REQUIRE(at != std::string::npos);
  xml.replace(at, from.size(), R"(<body name="box" pos="0 0 0.03" euler="0 0 0.3">)");
  PlanarScene s;
  s.model = load_model_from_string(xml, "rotated_box");
  s.index = index_planar_scene(*s.model, "rotated_box");
  s.path = "rotated_box";
  CHECK_THROWS_AS(run_filter_ablation(s, config(1), 1), SceneError);
}
