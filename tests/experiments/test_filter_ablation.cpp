// The planar filter ablation (the paper's Table II): a short version of the experiment shows the
// paper's ordering of the active share and the MSE criterion of issue 4; a run's outcome does not
// depend on the thread count, the batch size or the number of runs; lazy prediction agrees with
// full physics; bad configurations and scenes are rejected.
#include <doctest/doctest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/experiments/filter_ablation.hpp"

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

void check_same_run(const AblationRun& a, const AblationRun& b) {
  CHECK(a.valid == b.valid);
  CHECK(a.contact_steps == b.contact_steps);
  CHECK(a.positives == b.positives);
  CHECK(a.physics_steps == b.physics_steps);
  CHECK(a.initial_mse == b.initial_mse);
  for (std::size_t v = 0; v < kAblationVariants; ++v) {
    CHECK(a.outcome[v].mse == b.outcome[v].mse);
    CHECK(a.outcome[v].active_share == b.outcome[v].active_share);
    CHECK(a.outcome[v].ess == b.outcome[v].ess);
    CHECK(a.outcome[v].resample_systematic == b.outcome[v].resample_systematic);
    CHECK(a.outcome[v].resample_contact == b.outcome[v].resample_contact);
    CHECK(a.outcome[v].dropped == b.outcome[v].dropped);
  }
}

}  // namespace

TEST_CASE("filter ablation, 300 runs: active share binary < smooth < resampled, MSE criterion" *
          doctest::test_suite("slow")) {
  const FilterAblationResult& r = short_experiment();
  REQUIRE(r.runs.size() == 300);
  CHECK(r.valid_runs == 300);
  CHECK(r.contact_runs > 150);  // the sweeps do reach the box in most runs
  CHECK(r.steps == 30);
  CHECK(r.active_threshold == doctest::Approx(0.1 / 15));
  CHECK(r.config.yaw_scale == doctest::Approx(0.05));

  const AblationStats& b = stats(r, AblationVariant::binary);
  const AblationStats& s = stats(r, AblationVariant::smooth);
  const AblationStats& rs = stats(r, AblationVariant::smooth_resampled);
  MESSAGE("AP ", b.ap_mean, " < ", s.ap_mean, " < ", rs.ap_mean, "; MSE (m^2) ", b.mse_mean, " +- ",
          b.mse_std, ", ", s.mse_mean, ", ", rs.mse_mean);
  CHECK(b.ap_mean < s.ap_mean);
  CHECK(s.ap_mean < rs.ap_mean);
  CHECK(rs.ap_mean > 0.99);  // resampling leaves (almost) no low-weight particle
  CHECK(rs.mse_mean <= b.mse_mean + b.mse_std);

  for (const AblationRun& run : r.runs) {
    for (const AblationOutcome& o : run.outcome) {
      CHECK(std::isfinite(o.mse));
      CHECK(o.mse >= 0.0);
      CHECK(o.active_share >= 0.0);
      CHECK(o.active_share <= 1.0);
      CHECK(o.ess >= 1.0 - 1e-9);
      CHECK(o.ess <= 15.0 + 1e-9);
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
  REQUIRE(one.traces.size() == 3);
  for (std::size_t i = 0; i < 3; ++i) {
    CHECK(one.traces[i].probe == two.traces[i].probe);
    CHECK(one.traces[i].z == two.traces[i].z);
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
      CHECK(lazy.runs[i].outcome[v].active_share == naive.runs[i].outcome[v].active_share);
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
