// The planning budget (PlanStrategy::Kind::budget): a budget that suffices is the exact planner;
// a budget in steps is deterministic at any thread count and never spends more than its steps; a
// refined candidate keeps the exact planner's gain bit for bit; the refinement follows the
// screen's order, corrected by the screen's error on the candidates refined so far; a budget in
// seconds stops at its deadline. And the batch stop it rests on (tbe::RolloutCut).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "engine/planning/planning_beliefs.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/planning/planner.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/engine/task/scenario.hpp"

namespace {

tbe::test::PlanningSetup& setup() {
  return tbe::test::planning_setup();
}

// A belief near the nominal box, so that most candidates touch some particles.
tbe::Belief near_belief(const tbe::PandaScene& scene, std::size_t n, std::uint64_t seed) {
  return tbe::test::random_belief(scene, n, seed, {0.03, 0.03, 0.08, 0.5});
}

tbe::PlannerConfig config(std::size_t candidates) {
  tbe::PlannerConfig cfg;
  cfg.candidates.count = candidates;
  cfg.gain.yaw_scale = 0.05;
  return cfg;
}

tbe::PlannerConfig budgeted(std::size_t candidates, tbe::PlanBudget b) {
  tbe::PlannerConfig cfg = config(candidates);
  cfg.strategy = tbe::PlanStrategy::budgeted(b);
  return cfg;
}

// The work the exact planner spends on a plan, in the budget's units.
double exact_work(const tbe::PlanResult& r) {
  return static_cast<double>(r.stats.full_physics_steps) +
         tbe::kArmOnlyStepCost * static_cast<double>(r.stats.arm_only_steps);
}

void check_same_plan(const tbe::PlanResult& a, const tbe::PlanResult& b) {
  CHECK(a.chosen == b.chosen);
  CHECK(a.prune_step == b.prune_step);
  CHECK(a.ranking == b.ranking);
  CHECK(a.screened_out == b.screened_out);
  REQUIRE(a.gains.size() == b.gains.size());
  for (std::size_t c = 0; c < a.gains.size(); ++c) {
    CHECK(a.gains[c].gain == b.gains[c].gain);  // bit for bit
  }
  CHECK(a.trajectory.q == b.trajectory.q);
  CHECK(a.budget.end == b.budget.end);
  CHECK(a.budget.refined == b.budget.refined);
  CHECK(a.budget.screened == b.budget.screened);
  CHECK(a.budget.unranked == b.budget.unranked);
  CHECK(a.budget.work == b.budget.work);
}

}  // namespace

TEST_CASE("a batch's RolloutCut: exactly its allowance of steps when the batch needs more") {
  const auto& scene = setup().scene;
  const tbe::Belief b = near_belief(scene, 12, 3);
  tbe::RolloutPool pool1(scene.model, 1), pool2(scene.model, 2);
  // Full rollouts of the exact planner's first candidate with every particle (naive specs).
  tbe::RolloutPool plan_pool(scene.model, 1);
  tbe::Planner planner(scene, plan_pool, config(2));
  const auto plan = planner.plan(b, tbe::home_state(scene), tbe::Rng(5));
  const tbe::JointTrajectory& traj = plan.candidates.candidates[0].trajectory;
  std::vector<tbe::PandaRolloutSpec> specs;
  for (std::size_t i = 0; i < b.size(); ++i) {
    specs.push_back({&traj, 0, tbe::home_state(scene), b.pose(i)});
  }
  tbe::PandaRolloutOptions opt;
  opt.sample_every = planner.eval_every();
  opt.stop_force = 10.0;
  std::size_t needed = 0;
  {
    tbe::PandaRollouts ro(scene, pool1);
    tbe::PandaRolloutBuffers out;
    ro.run(specs, opt, out);
    for (const auto& s : out.status) needed += s.end_step;
  }
  REQUIRE(needed > 100);
  for (tbe::RolloutPool* pool : {&pool1, &pool2}) {
    tbe::PandaRollouts ro(scene, *pool);
    tbe::RolloutCut cut;
    opt.cut = &cut;
    tbe::PandaRolloutBuffers out;
    for (const std::size_t allowance : {needed / 3, needed - 1, needed, needed + 50}) {
      CAPTURE(allowance);
      cut.set(static_cast<std::int64_t>(allowance), tbe::RolloutCut::clock::time_point::max());
      ro.run(specs, opt, out);
      std::size_t ran = 0, cut_rollouts = 0;
      for (const auto& s : out.status) {
        ran += s.end_step;  // start step 0: the steps each rollout completed
        cut_rollouts += s.failure == tbe::RolloutFailure::cut ? 1 : 0;
      }
      if (allowance < needed) {
        CHECK(ran == allowance);
        CHECK(cut_rollouts > 0);
      } else {
        CHECK(ran == needed);
        CHECK(cut_rollouts == 0);
      }
    }
    // A deadline already passed cuts every rollout at its first step.
    cut.set(std::numeric_limits<std::int64_t>::max(), tbe::RolloutCut::clock::now());
    ro.run(specs, opt, out);
    for (const auto& s : out.status) CHECK(s.failure == tbe::RolloutFailure::cut);
  }
  CHECK(tbe::to_string(tbe::RolloutFailure::cut) == "cut");
}

TEST_CASE("a planning budget that suffices is the exact planner, bit for bit") {
  const auto& scene = setup().scene;
  tbe::RolloutPool pool(scene.model, 2);
  const tbe::JointState robot = tbe::home_state(scene);
  tbe::Planner exact(scene, pool, config(6));
  tbe::Planner by_steps(scene, pool, budgeted(6, {0, 1000000000}));
  tbe::Planner by_time(scene, pool, budgeted(6, {1000.0, 0}));
  for (std::uint64_t seed : {31, 32}) {
    CAPTURE(seed);
    const tbe::Belief b = near_belief(scene, 30, seed);
    const auto e = exact.plan(b, robot, tbe::Rng(seed));
    CHECK(e.budget.end == tbe::PlanEnd::exact);
    CHECK(e.stats.full_rollouts > 0);  // the belief exercises full physics
    for (tbe::Planner* p : {&by_steps, &by_time}) {
      const auto r = p->plan(b, robot, tbe::Rng(seed));
      CHECK(r.budget.end == tbe::PlanEnd::complete);
      CHECK(!r.budget.cut());
      CHECK(r.budget.refined == e.candidates.candidates.size());
      CHECK(r.budget.screened == 0);
      CHECK(r.budget.unranked == 0);
      CHECK(r.budget.work == exact_work(e));
      CHECK(r.chosen == e.chosen);
      CHECK(r.ranking == e.ranking);
      CHECK(r.trajectory.q == e.trajectory.q);
      CHECK(r.stats.full_physics_steps == e.stats.full_physics_steps);
      for (std::size_t c = 0; c < e.gains.size(); ++c) {
        CHECK(r.gains[c].gain == e.gains[c].gain);
        CHECK(r.screened_out[c] == 0);
      }
    }
  }
}

TEST_CASE(
    "a budget in steps: deterministic at 1, 2 and 4 threads, within its steps, "
    "refined gains exact") {
  const auto& scene = setup().scene;
  const tbe::JointState robot = tbe::home_state(scene);
  tbe::RolloutPool ref_pool(scene.model, 2);
  tbe::Planner exact(scene, ref_pool, config(8));
  std::size_t cut_plans = 0, partly_refined = 0;
  for (std::uint64_t seed : {41, 42, 43}) {
    CAPTURE(seed);
    const tbe::Belief b = near_belief(scene, 24, seed);
    const auto e = exact.plan(b, robot, tbe::Rng(seed));
    const double arm = tbe::kArmOnlyStepCost * static_cast<double>(e.stats.arm_only_steps);
    const double full = static_cast<double>(e.stats.full_physics_steps);
    REQUIRE(full > 100);
    for (const double share : {0.0, 0.3, 0.6}) {
      CAPTURE(share);
      const auto steps = static_cast<std::size_t>(std::ceil(arm + share * full));
      std::vector<tbe::PlanResult> results;
      for (int threads : {1, 2, 4}) {
        tbe::RolloutPool pool(scene.model, threads);
        tbe::Planner p(scene, pool, budgeted(8, {0, steps}));
        results.push_back(p.plan(b, robot, tbe::Rng(seed)));
      }
      for (const auto& r : results) check_same_plan(r, results[0]);
      const auto& r = results[0];
      const std::size_t C = r.candidates.candidates.size();
      CHECK(r.budget.work <= static_cast<double>(steps));
      CHECK(r.budget.end == tbe::PlanEnd::steps);
      CHECK(r.budget.refined + r.budget.screened == C);
      CHECK(r.budget.unranked == 0);
      cut_plans += 1;
      partly_refined += r.budget.refined > 0 && r.budget.screened > 0 ? 1 : 0;
      // The refined rank first, by their exact gains, and keep the exact planner's gains; the
      // choice is the best refined (or the best screened if none was).
      for (std::size_t q = 0; q < C; ++q) {
        const std::size_t c = r.ranking[q];
        CHECK((r.screened_out[c] == 0) == (q < r.budget.refined));
        if (r.screened_out[c] != 0) continue;
        CHECK(r.gains[c].gain == e.gains[c].gain);  // bit for bit
        CHECK(r.gains[c].best_step == e.gains[c].best_step);
        if (q > 0) CHECK(r.gains[r.ranking[q - 1]].best_gain >= r.gains[c].best_gain);
      }
      if (r.budget.refined > 0) CHECK(r.screened_out[r.chosen] == 0);
      CHECK(r.chosen == r.ranking.front());
    }
  }
  CHECK(cut_plans == 9);
  CHECK(partly_refined > 0);  // the budgets above cut inside the refinement
}

namespace {

// The order a budget refines in, computed apart from the planner: by the screen's best gain
// (screen), the smaller refine bound first among equal gains, then by index; after each refined
// candidate the rest by the screen's gain less rho steps of gain per bound step, rho the screen's
// error on the refined so far (screen less exact best gain, `exact`) over their bounds, for the
// first `refined` (the rest were not refined: they leave rho as it is).
std::vector<std::size_t> refine_order(const std::vector<double>& screen,
                                      const std::vector<double>& exact,
                                      const std::vector<std::size_t>& bound, std::size_t refined) {
  std::vector<std::size_t> order(screen.size());
  for (std::size_t c = 0; c < order.size(); ++c) order[c] = c;
  double error = 0, steps = 0;
  for (std::size_t at = 0; at < order.size(); ++at) {
    const double rho = steps > 0 ? error / steps : 0.0;
    const auto key = [&](std::size_t c) { return screen[c] - rho * static_cast<double>(bound[c]); };
    std::stable_sort(order.begin() + static_cast<long>(at), order.end(),
                     [&](std::size_t a, std::size_t c) {
                       if (key(a) != key(c)) return key(a) > key(c);
                       if (bound[a] != bound[c]) return bound[a] < bound[c];
                       return a < c;
                     });
    const std::size_t c = order[at];
    if (at < refined && std::isfinite(screen[c] - exact[c])) {
      error += screen[c] - exact[c];
      steps += static_cast<double>(bound[c]);
    }
  }
  return order;
}

}  // namespace

TEST_CASE("the refinement follows the screen's order, corrected by its error on the refined") {
  const auto& scene = setup().scene;
  tbe::RolloutPool pool(scene.model, 2);
  const tbe::JointState robot = tbe::home_state(scene);
  tbe::Planner exact(scene, pool, config(8));
  std::size_t reordered = 0, partly = 0;
  for (std::uint64_t seed : {51, 52, 53, 54, 55, 56}) {
    CAPTURE(seed);
    const tbe::Belief b = near_belief(scene, 24, seed);
    const auto e = exact.plan(b, robot, tbe::Rng(seed));
    CHECK(e.refine_bound.empty());  // the exact planner has none
    const double arm = tbe::kArmOnlyStepCost * static_cast<double>(e.stats.arm_only_steps);
    // A budget that covers the screen only: every candidate ranked by the screen.
    tbe::Planner screen_only(scene, pool, budgeted(8, {0, static_cast<std::size_t>(arm) + 1}));
    const auto s = screen_only.plan(b, robot, tbe::Rng(seed));
    REQUIRE(s.budget.refined == 0);
    const std::size_t C = s.candidates.candidates.size();
    CHECK(s.budget.screened == C);
    REQUIRE(s.refine_bound.size() == C);
    std::vector<double> screen(C), exact_gain(C);
    std::size_t bounds = 0;
    for (std::size_t c = 0; c < C; ++c) {
      screen[c] = s.gains[c].best_gain;
      exact_gain[c] = e.gains[c].best_gain;
      bounds += s.refine_bound[c];
    }
    // The bounds bound the exact planner's full physics, candidate by candidate in sum.
    CHECK(bounds >= e.stats.full_physics_steps);
    // Without a refined candidate: the screen's order (ties by the bound, then by index).
    std::vector<std::size_t> by_screen(C);
    for (std::size_t c = 0; c < C; ++c) by_screen[c] = c;
    std::stable_sort(by_screen.begin(), by_screen.end(), [&](std::size_t a, std::size_t c) {
      if (screen[a] != screen[c]) return screen[a] > screen[c];
      return s.refine_bound[a] < s.refine_bound[c];
    });
    CHECK(s.ranking == by_screen);
    // With more, the refined candidates are the first of that order, the rest follow it.
    for (const double share : {0.3, 0.5, 0.7}) {
      CAPTURE(share);
      tbe::Planner p(
          scene, pool,
          budgeted(8, {0, static_cast<std::size_t>(
                              arm + share * static_cast<double>(e.stats.full_physics_steps))}));
      const auto r = p.plan(b, robot, tbe::Rng(seed));
      CHECK(r.refine_bound == s.refine_bound);
      const std::size_t k = r.budget.refined;
      const std::vector<std::size_t> order = refine_order(screen, exact_gain, s.refine_bound, k);
      partly += k > 1 && k < C ? 1 : 0;
      for (std::size_t q = 0; q < C; ++q) {
        const std::size_t c = order[q];
        CHECK((r.screened_out[c] == 0) == (q < k));
        if (r.screened_out[c] != 0) CHECK(r.gains[c].gain == s.gains[c].gain);  // the screen's
      }
      CHECK(std::equal(order.begin() + static_cast<long>(k), order.end(),
                       r.ranking.begin() + static_cast<long>(k)));
      reordered += order == by_screen ? 0 : 1;
    }
  }
  CHECK(partly > 0);     // some plans refined more than one candidate and not all
  CHECK(reordered > 0);  // and in some the correction moved a candidate (seed 56)
}

TEST_CASE("a budget below the screen's rollouts screens the candidates that fit, in order") {
  const auto& scene = setup().scene;
  tbe::RolloutPool pool(scene.model, 2);
  const tbe::JointState robot = tbe::home_state(scene);
  const tbe::Belief b = near_belief(scene, 16, 61);
  tbe::Planner exact(scene, pool, config(6));
  const auto e = exact.plan(b, robot, tbe::Rng(61));
  const std::size_t C = e.candidates.candidates.size();
  // Steps for the first two candidates' arm-only rollouts.
  const std::size_t every = exact.eval_every();
  double two = 0;
  for (std::size_t c = 0; c < 2; ++c) {
    const std::size_t steps = e.candidates.candidates[c].trajectory.steps() / every * every;
    two += tbe::kArmOnlyStepCost * static_cast<double>(steps);
  }
  tbe::Planner p(scene, pool, budgeted(6, {0, static_cast<std::size_t>(std::ceil(two))}));
  const auto r = p.plan(b, robot, tbe::Rng(61));
  CHECK(r.budget.end == tbe::PlanEnd::steps);
  CHECK(r.budget.unranked == C - 2);
  CHECK(r.budget.refined + r.budget.screened == 2);
  CHECK(r.chosen < 2);
  for (std::size_t c = 2; c < C; ++c) {
    CHECK(r.screened_out[c] == 1);
    CHECK(r.gains[c].best_gain == -std::numeric_limits<double>::infinity());
  }
  // One step: the first candidate alone, screened.
  tbe::Planner one(scene, pool, budgeted(6, {0, 1}));
  const auto o = one.plan(b, robot, tbe::Rng(61));
  CHECK(o.chosen == 0);
  CHECK(o.budget.screened == 1);
  CHECK(o.budget.unranked == C - 1);
}

TEST_CASE("a budget in seconds: a deadline before the refinement leaves every candidate screened") {
  const auto& scene = setup().scene;
  tbe::RolloutPool pool(scene.model, 2);
  const tbe::JointState robot = tbe::home_state(scene);
  const tbe::Belief b = near_belief(scene, 24, 71);
  tbe::Planner p(scene, pool, budgeted(6, {1e-6, 0}));
  const auto r = p.plan(b, robot, tbe::Rng(71));
  CHECK(r.budget.end == tbe::PlanEnd::seconds);
  CHECK(r.budget.cut());
  CHECK(r.budget.refined == 0);
  CHECK(r.budget.screened == r.candidates.candidates.size());
  CHECK(r.stats.full_physics_steps == 0);
  // Both set: the first to run out ends the plan (here the steps).
  tbe::Planner both(scene, pool, budgeted(6, {1000.0, 1}));
  CHECK(both.plan(b, robot, tbe::Rng(71)).budget.end == tbe::PlanEnd::steps);
}

TEST_CASE("the budget's config: keys, the strategy, and what cannot be combined") {
  tbe::PlanStrategy s;
  s.set_budget_seconds(0.15);
  CHECK(s.kind == tbe::PlanStrategy::Kind::budget);
  CHECK(tbe::to_string(s.kind) == "budget");
  s.set_budget_steps(20000);
  CHECK(s == tbe::PlanStrategy::budgeted({0.15, 20000}));
  s.set_budget_seconds(0);
  CHECK(s.kind == tbe::PlanStrategy::Kind::budget);
  s.set_budget_steps(0);
  CHECK(s.kind == tbe::PlanStrategy::Kind::exact);
  CHECK_THROWS_AS(tbe::PlanStrategy::screened(8, 2).set_budget_seconds(0.1), tbe::InputError);
  tbe::PlanStrategy b = tbe::PlanStrategy::budgeted({0, 100});
  CHECK_THROWS_AS(b.set_screen_particles(8), tbe::InputError);
  CHECK_NOTHROW(b.set_screen_particles(0));

  const tbe::EpisodeConfig c =
      tbe::parse_episode_config("planning_budget_steps: 30000\n", "<test>");
  CHECK(c.planner.strategy == tbe::PlanStrategy::budgeted({0, 30000}));
  CHECK(tbe::parse_episode_config("planning_budget_s: 0.25\n", "<test>").planner.strategy ==
        tbe::PlanStrategy::budgeted({0.25, 0}));
  CHECK_THROWS_AS(
      tbe::parse_episode_config("planning_budget_s: 0.2\nscreen_particles: 25\n", "<test>"),
      tbe::InputError);
  CHECK_THROWS_AS(tbe::parse_episode_config("planning_budget_s: -1\n", "<test>"), tbe::InputError);

  const auto& scene = setup().scene;
  tbe::RolloutPool pool(scene.model, 1);
  auto naive = budgeted(4, {0.1, 0});
  naive.rollout = tbe::RolloutMode::naive;
  CHECK_THROWS_AS(tbe::Planner(scene, pool, naive), tbe::InputError);
  auto none = config(4);
  none.strategy.kind = tbe::PlanStrategy::Kind::budget;  // a budget of nothing
  CHECK_THROWS_AS(tbe::Planner(scene, pool, none), tbe::InputError);
}
