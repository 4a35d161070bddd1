// The planning budget (PlanStrategy::Kind::budget; planner.hpp, docs/design.md "The planning
// budget"): the strategy's setters, the screen and the refinement.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

#include "planning/planner_steps.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/planning/planner.hpp"

namespace tbe {

namespace {

// The budget's screen: from the first sample at which the hand reaches a particle's resting box
// (kernel distance <= 0) on, its reading is held in contact at distance 0 and its box stays, as
// if the robot stopped at the touch (the early stop of most touched pairs); boxes never move.
void hold_touches(PredictedBelief& p) {
  const std::size_t n = p.n_particles;
  for (std::size_t i = 0; i < n; ++i) {
    bool touched = false;
    for (std::size_t k = 0; k < p.n_steps; ++k) {
      const std::size_t o = k * n + i;
      touched = touched || p.distance[o] <= 0.0;
      if (touched) {
        p.distance[o] = 0.0;
        p.contact[o] = 1;
      }
    }
  }
  std::fill(p.moved.begin(), p.moved.end(), std::uint8_t{0});
}

// Orders candidates [first, last) to refine: by the screen's best gain less `rho` steps of gain
// per step of their refine bound, best first; equal keys by the smaller bound (more refined per
// step), then by index.
void order_to_refine(std::vector<std::size_t>::iterator first,
                     std::vector<std::size_t>::iterator last,
                     const std::vector<double>& screen_gain, const std::vector<std::size_t>& bound,
                     double rho) {
  const auto key = [&](std::size_t c) {
    return screen_gain[c] - rho * static_cast<double>(bound[c]);
  };
  std::sort(first, last, [&](std::size_t a, std::size_t c) {
    const double ka = key(a), kc = key(c);
    if (ka > kc) return true;
    if (kc > ka) return false;
    return bound[a] < bound[c] || (bound[a] == bound[c] && a < c);
  });
}

}  // namespace

std::string_view to_string(PlanEnd e) noexcept {
  switch (e) {
    case PlanEnd::exact:
      return "exact";
    case PlanEnd::complete:
      return "complete";
    case PlanEnd::steps:
      return "steps";
    case PlanEnd::seconds:
      return "seconds";
  }
  return "unknown";
}

void PlanStrategy::set_screen_particles(std::size_t particles) {
  if (particles > 0 && kind == Kind::budget) {
    throw InputError("planner: a screen and a planning budget cannot be combined");
  }
  screen.particles = particles;
  if (particles > 0) {
    kind = Kind::screen;
  } else if (kind == Kind::screen) {
    kind = Kind::exact;
  }
}

void PlanStrategy::set_budget(PlanBudget b) {
  if (b.any() && kind == Kind::screen) {
    throw InputError("planner: a screen and a planning budget cannot be combined");
  }
  budget = b;
  if (b.any()) {
    kind = Kind::budget;
  } else if (kind == Kind::budget) {
    kind = Kind::exact;
  }
}
void PlanStrategy::set_budget_seconds(double seconds) {
  set_budget({seconds, budget.steps});
}
void PlanStrategy::set_budget_steps(std::size_t steps) {
  set_budget({budget.seconds, steps});
}

void Planner::plan_budgeted(const Belief& b, const JointState& robot,
                            RolloutCut::clock::time_point t0, PlanResult& res) {
  const PlanBudget& pb = cfg_.strategy.budget;
  const std::size_t C = res.candidates.candidates.size();
  // The candidates whose arm-only rollouts fit a budget in steps, in order (at least one).
  traj_.clear();
  double arm_work = 0;
  for (const auto& cd : res.candidates.candidates) {
    const auto end =
        static_cast<double>(detail::samples_of(cd.trajectory, eval_every_) * eval_every_);
    if (pb.steps > 0 && !traj_.empty() &&
        arm_work + kArmOnlyStepCost * end > static_cast<double>(pb.steps)) {
      break;
    }
    traj_.push_back(&cd.trajectory);
    arm_work += kArmOnlyStepCost * end;
  }
  const std::size_t screened = traj_.size();
  size_predictions(b, pred_);
  arm_only_stage(b, robot, pred_, res.stats);
  res.budget.work = kArmOnlyStepCost * static_cast<double>(res.stats.arm_only_steps);
  screen_budgeted(b, res);

  // What follows the refinement (the last gains, the ranking, the pruned trajectory) takes well
  // under this, so the rollouts' deadline keeps it inside the budget.
  using clock = RolloutCut::clock;
  const double reserve = std::min(0.002, 0.1 * pb.seconds);
  const clock::time_point deadline =
      pb.seconds > 0 ? t0 + std::chrono::duration_cast<clock::duration>(
                                std::chrono::duration<double>(pb.seconds - reserve))
                     : clock::time_point::max();
  refine_budgeted(b, deadline, res);

  // The refined by their gains, the screened in the refinement's order, then the unranked.
  res.ranking.clear();
  for (const std::size_t c : budget_order_) {
    if (refined_[c]) res.ranking.push_back(c);
  }
  detail::rank_by_gain(res.gains, res.ranking.begin(), res.ranking.end());
  for (const std::size_t c : budget_order_) {
    if (!refined_[c]) res.ranking.push_back(c);
  }
  for (std::size_t c = screened; c < C; ++c) {
    res.ranking.push_back(c);
    detail::set_never_chosen(res.gains[c]);
  }
  res.screened_out.assign(C, 1);
  for (std::size_t c = 0; c < screened; ++c) res.screened_out[c] = refined_[c] ? 0 : 1;
  res.refine_bound.resize(C, 0);  // the unranked: 0
  res.budget.unranked = C - screened;
  res.budget.screened = screened - res.budget.refined;
  if (res.budget.unranked > 0 && !res.budget.cut()) res.budget.end = PlanEnd::steps;
}

void Planner::screen_budgeted(const Belief& b, PlanResult& res) {
  const std::size_t C = traj_.size();
  screen_pred_.resize(C);
  for (std::size_t c = 0; c < C; ++c) {
    screen_pred_[c].reserve(b.size(), longest_steps_);
    screen_pred_[c] = pred_[c];  // storage reused
    hold_touches(screen_pred_[c]);
  }
  all_.resize(C);
  std::iota(all_.begin(), all_.end(), 0);
  gains_of(b, screen_pred_, all_, res);
  screen_gain_.resize(C);
  res.refine_bound.assign(C, 0);
  for (std::size_t c = 0; c < C; ++c) {
    screen_gain_[c] = res.gains[c].best_gain;
    if (!arm_.status[c].valid()) continue;
    lazy_.clear();
    lazy_.add_found(c, *traj_[c], arm_specs_[c].end_at, b);
    for (const PandaRolloutSpec& sp : lazy_.specs())
      res.refine_bound[c] += sp.end_at - sp.start_step;
  }
  budget_order_.assign(all_.begin(), all_.end());
  order_to_refine(budget_order_.begin(), budget_order_.end(), screen_gain_, res.refine_bound, 0.0);
}

void Planner::refine_budgeted(const Belief& b, RolloutCut::clock::time_point deadline,
                              PlanResult& res) {
  using clock = RolloutCut::clock;
  const PlanBudget& pb = cfg_.strategy.budget;
  const std::size_t n = b.size();
  PandaRolloutOptions opt = rollout_options();
  opt.cut = &cut_;
  refined_.assign(traj_.size(), 0);
  res.budget.end = PlanEnd::complete;
  const bool timed = deadline != clock::time_point::max();
  // The screen's error on the refined candidates (screen less exact best gain) and their bounds.
  double error = 0, bound = 0;
  for (std::size_t at = 0; at < budget_order_.size(); ++at) {
    if (at > 0) {
      // The screen misses what the pushes do after a touch, which is what the full rollouts
      // step: the rest go by the screen less its error per bound step so far.
      const double rho = bound > 0 ? error / bound : 0.0;
      order_to_refine(budget_order_.begin() + static_cast<long>(at), budget_order_.end(),
                      screen_gain_, res.refine_bound, rho);
    }
    const std::size_t c = budget_order_[at];
    if (timed && clock::now() >= deadline) {
      res.budget.end = PlanEnd::seconds;
      break;
    }
    if (!arm_.status[c].valid()) {
      res.stats.invalid_rollouts += n;
    } else {
      lazy_.clear();
      lazy_.add_found(c, *traj_[c], arm_specs_[c].end_at, b);
      if (lazy_.size() > 0) {
        // The steps left (a budget in steps), whole.
        const std::int64_t allowance =
            pb.steps > 0 ? static_cast<std::int64_t>(std::max(
                               0.0, std::floor(static_cast<double>(pb.steps) - res.budget.work)))
                         : std::numeric_limits<std::int64_t>::max();
        cut_.set(allowance, deadline);
        lazy_.run(opt);
        std::size_t steps = 0;
        bool was_cut = false;
        for (std::size_t q = 0; q < lazy_.size(); ++q) {
          const LazyTake t = lazy_.take(q);
          steps += t.physics_steps;
          was_cut = was_cut || t.status.failure == RolloutFailure::cut;
        }
        res.budget.work += static_cast<double>(steps);
        res.stats.full_rollouts += lazy_.size();
        if (was_cut) {  // abandoned: the candidate stays screened, its work spent
          res.stats.full_physics_steps += steps;
          res.budget.end = timed && clock::now() >= deadline ? PlanEnd::seconds : PlanEnd::steps;
          break;
        }
        take_rollouts(b, pred_, res.stats);
      }
    }
    detail::mark_moved(b, pred_[c], ref_x_, ref_y_, ref_yaw_);
    refined_[c] = 1;
    ++res.budget.refined;
    gains_of(b, std::span<const PredictedBelief>(&pred_[c], 1), std::span<const std::size_t>(&c, 1),
             res);
    const double d = screen_gain_[c] - res.gains[c].best_gain;
    if (std::isfinite(d)) {
      error += d;
      bound += static_cast<double>(res.refine_bound[c]);
    }
  }
}

}  // namespace tbe
