#include "tbe/engine/planning/planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/headroom.hpp"
#include "planning/planner_steps.hpp"
#include "tbe/engine/core/angles.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"
#include "tbe/kernels/box_distance.hpp"

namespace tbe {
using detail::mark_moved;
using detail::rank_by_gain;
using detail::samples_of;
using detail::set_never_chosen;

namespace {

// No candidate is pruned when none is informative: the whole motion is executed.
constexpr double kInformativeGain = 1e-9;
// A diverged particle's prediction is replaced by its start pose, far from the hand.
constexpr double kFarDistance = 1e3;  // m

void set_static(const Belief& b, std::size_t i, PredictedBelief& p, std::size_t k, double dist) {
  const std::size_t o = k * p.n_particles + i;
  p.x[o] = b.x[i];
  p.y[o] = b.y[i];
  p.yaw[o] = b.yaw(i);
  p.distance[o] = dist;
  p.contact[o] = 0;
}

void set_from_full(const PandaRolloutBuffers& full, std::size_t row, std::size_t s,
                   PredictedBelief& p, std::size_t k, std::size_t i) {
  const std::size_t o = k * p.n_particles + i;
  const double* pose = full.box_pose_at(row, s);
  p.x[o] = pose[0];
  p.y[o] = pose[1];
  p.yaw[o] = yaw_of({pose[3], pose[4], pose[5], pose[6]});
  p.distance[o] = full.distance_at(row, s);
  p.contact[o] = full.contact_at(row, s);
}

// The particles `idx` of `b` as a belief of their own (weights as they are).
void copy_particles(const Belief& b, const std::vector<std::size_t>& idx, Belief& out) {
  const std::size_t m = idx.size();
  AlignedVector* dst[8] = {&out.x, &out.y, &out.z, &out.qw, &out.qx, &out.qy, &out.qz, &out.log_w};
  const AlignedVector* src[8] = {&b.x, &b.y, &b.z, &b.qw, &b.qx, &b.qy, &b.qz, &b.log_w};
  for (std::size_t f = 0; f < 8; ++f) {
    dst[f]->resize(m);
    for (std::size_t j = 0; j < m; ++j) (*dst[f])[j] = (*src[f])[idx[j]];
  }
}

// Scatters the prediction `part` of the particles `idx` into `whole`'s columns.
void scatter_prediction(const PredictedBelief& part, const std::vector<std::size_t>& idx,
                        PredictedBelief& whole) {
  const std::size_t m = idx.size(), n = whole.n_particles;
  for (std::size_t j = 0; j < m; ++j) whole.valid[idx[j]] = part.valid[j];
  for (std::size_t k = 0; k < part.n_steps; ++k) {
    for (std::size_t j = 0; j < m; ++j) {
      const std::size_t from = k * m + j, to = k * n + idx[j];
      whole.x[to] = part.x[from];
      whole.y[to] = part.y[from];
      whole.yaw[to] = part.yaw[from];
      whole.distance[to] = part.distance[from];
      whole.contact[to] = part.contact[from];
    }
  }
}

std::size_t max_steps(const std::vector<const JointTrajectory*>& traj) {
  std::size_t m = 0;
  for (const JointTrajectory* t : traj) m = std::max(m, t->steps());
  return m;
}

}  // namespace

std::string_view to_string(RolloutMode m) noexcept {
  return m == RolloutMode::lazy ? "lazy" : "naive";
}
std::string_view to_string(SelectionMethod m) noexcept {
  return m == SelectionMethod::proposed ? "proposed" : "uninformed";
}
std::string_view to_string(PlanStrategy::Kind k) noexcept {
  switch (k) {
    case PlanStrategy::Kind::exact:
      return "exact";
    case PlanStrategy::Kind::screen:
      return "screen";
    case PlanStrategy::Kind::budget:
      return "budget";
  }
  return "unknown";
}
void validate(const PlannerConfig& c) {
  if (c.candidates.count == 0) throw InputError("planner: candidates must be at least 1");
  if (!std::isfinite(c.touch_step_margin) || c.touch_step_margin < 0) {
    throw InputError("planner: touch_step_margin must be finite and >= 0");
  }
  if (c.strategy.kind == PlanStrategy::Kind::screen &&
      (c.strategy.screen.particles == 0 || c.strategy.screen.keep == 0)) {
    throw InputError("planner: a screen must screen on and keep at least 1");
  }
  const PlanBudget& pb = c.strategy.budget;
  if (!std::isfinite(pb.seconds) || pb.seconds < 0) {
    throw InputError("planner: planning_budget_s must be finite and >= 0");
  }
  if (c.strategy.kind == PlanStrategy::Kind::budget) {
    if (!pb.any()) throw InputError("planner: a planning budget needs seconds or steps");
    if (c.rollout != RolloutMode::lazy) {
      throw InputError("planner: a planning budget needs the lazy rollout mode");
    }
  }
  if (c.gain.rho < 2) throw InputError("planner: rho must be at least 2");
  if (!std::isfinite(c.gain.lambda_w) || !std::isfinite(c.gain.lambda_omega)) {
    throw InputError("planner: lambda_w and lambda_omega must be finite");
  }
  if (!std::isfinite(c.gain.yaw_scale) || !(c.gain.yaw_scale > 0)) {
    throw InputError("planner: yaw_scale must be positive");
  }
}

Planner::Planner(const PandaScene& scene, RolloutPool& pool, PlannerConfig cfg,
                 const WorldModel& world)
    : scene_(&scene),
      cfg_(std::move(cfg)),
      world_(world),
      rollouts_(scene, pool),
      lazy_(rollouts_, {world_.near_contact_margin, LazyStart::near_step, cfg_.touch_step_margin}) {
  validate(cfg_);
  try {
    validate(world_);
  } catch (const InputError& e) {
    throw InputError(std::string("planner: ") + e.what());
  }
  // Candidates are sampled at the planning model's own step, one set-point per physics step.
  cfg_.candidates.timing.dt = scene.model->opt.timestep;
  // ... within the robot's velocity and acceleration limits.
  cfg_.candidates.timing = robot_timing(scene.index.robot, cfg_.candidates.timing);
  const double dt = scene.model->opt.timestep;
  eval_every_ = world_.time.eval_steps(dt);
  scratch_ = make_data(*scene.model, "planner");
}

void Planner::predict(const Belief& b, const JointState& robot, const CandidateSet& set,
                      std::vector<PredictedBelief>& pred, PlanStats& stats) {
  traj_.clear();
  for (const auto& c : set.candidates) traj_.push_back(&c.trajectory);
  predict_along(b, robot, pred, stats);
}

void Planner::size_predictions(const Belief& b, std::vector<PredictedBelief>& pred) {
  pred.resize(traj_.size());
  // Every candidate's buffers get room for the longest candidate seen (plus headroom), so a
  // host's steady iterations stop allocating although each candidate's length varies.
  for (const JointTrajectory* t : traj_) {
    const std::size_t steps = samples_of(*t, eval_every_);
    if (steps > longest_steps_) longest_steps_ = steps * 3 / 2;
  }
  for (std::size_t c = 0; c < traj_.size(); ++c) {
    pred[c].reserve(b.size(), longest_steps_);
    pred[c].resize(b.size(), samples_of(*traj_[c], eval_every_));
  }
}

void Planner::predict_along(const Belief& b, const JointState& robot,
                            std::vector<PredictedBelief>& pred, PlanStats& stats) {
  size_predictions(b, pred);
  if (cfg_.rollout == RolloutMode::naive) {
    predict_naive(b, robot, pred, stats);
  } else {
    predict_lazy(b, robot, pred, stats);
  }
  for (auto& p : pred) mark_moved(b, p, ref_x_, ref_y_, ref_yaw_);
}

PandaRolloutOptions Planner::rollout_options() const {
  PandaRolloutOptions opt;
  opt.sample_every = eval_every_;
  opt.steps = max_steps(traj_);
  opt.stop_force = modelled_stop_force(world_);
  return opt;
}

void Planner::predict_naive(const Belief& b, const JointState& robot,
                            std::vector<PredictedBelief>& pred, PlanStats& stats) {
  const std::size_t n = b.size(), C = traj_.size();
  lazy_.clear();
  for (std::size_t c = 0; c < C; ++c) {
    for (std::size_t i = 0; i < n; ++i) {
      pred[c].valid[i] = 1;  // unless its rollout fails
      PandaRolloutSpec spec{traj_[c], 0, robot, b.pose(i)};
      spec.end_at = pred[c].n_steps * eval_every_;
      lazy_.add(c, i, spec);
    }
  }
  lazy_.run(rollout_options());
  stats.full_rollouts += C * n;
  take_rollouts(b, pred, stats);
}

void Planner::arm_only_stage(const Belief& b, const JointState& robot,
                             std::vector<PredictedBelief>& pred, PlanStats& stats) {
  const std::size_t C = traj_.size();
  // 1. The arm alone along every candidate, each to its own last evaluation step, its state
  //    recorded at every physics step.
  arm_specs_.resize(C);
  for (std::size_t c = 0; c < C; ++c) {
    arm_specs_[c] = {traj_[c], 0, robot, pred[c].n_steps * eval_every_};
    stats.arm_only_steps += arm_specs_[c].end_at;
  }
  PandaRolloutOptions arm_opt = rollout_options();
  arm_opt.record_steps = true;
  rollouts_.run_arm_only(arm_specs_, arm_opt, arm_);
  stats.arm_only_rollouts += C;

  // 2. Every particle's distance at every sample along it and the pairs that need full
  //    physics.
  find_lazy_pairs(b, pred);
}

void Planner::predict_lazy(const Belief& b, const JointState& robot,
                           std::vector<PredictedBelief>& pred, PlanStats& stats) {
  const std::size_t n = b.size(), C = traj_.size();
  arm_only_stage(b, robot, pred, stats);
  // The pairs that need full physics, gathered into one batch in candidate order.
  lazy_.clear();
  for (std::size_t c = 0; c < C; ++c) {
    if (!arm_.status[c].valid()) {
      stats.invalid_rollouts += n;
      continue;
    }
    lazy_.add_found(c, *traj_[c], arm_specs_[c].end_at, b);
  }
  if (lazy_.size() == 0) return;

  // 3. Full physics for the pairs that may touch, over their window.
  lazy_.run(rollout_options());
  stats.full_rollouts += lazy_.size();
  take_rollouts(b, pred, stats);
}

void Planner::find_lazy_pairs(const Belief& b, std::vector<PredictedBelief>& pred) {
  // The lazy pipeline's search: from the first physics step at which the hand comes within
  // touch_step_margin of the resting box. In parallel over the candidates, each writing only
  // its own prediction and pair list.
  const std::size_t n = b.size(), C = traj_.size();
  const kernels::BoxPoses boxes{b.x, b.y, b.z, b.qw, b.qx, b.qy, b.qz};
  const std::size_t slots = rollouts_.pool().slots();
  slot_dist_.resize(slots);
  // Any slot may take any candidate and a search of every particle: each gets room for the
  // longest candidate seen and for all particles, so that none grows with the scheduling. The
  // pair lists are never shrunk: a screened plan predicts fewer candidates in its second stage.
  for (std::size_t t = 0; t < slots; ++t) slot_dist_[t].reserve((longest_steps_ + 1) * n);
  lazy_.reserve(C, slots, n, longest_steps_);
  rollouts_.pool().for_each(C, [&](std::size_t c, std::size_t slot, mjData& d) {
    PredictedBelief& p = pred[c];
    const bool arm_ok = arm_.status[c].valid();
    for (std::size_t i = 0; i < n; ++i) p.valid[i] = arm_ok;
    if (!arm_ok) {
      for (std::size_t k = 0; k < p.n_steps; ++k) {
        for (std::size_t i = 0; i < n; ++i) set_static(b, i, p, k, kFarDistance);
      }
      return;
    }
    const std::size_t S = p.n_steps;  // samples 0..S
    std::vector<double>& dist = slot_dist_[slot];
    detail::resize_with_headroom(dist, (S + 1) * n);
    lazy_.find(c, slot, arm_, c, S + 1, eval_every_, S * eval_every_, boxes, dist, {}, &d);
    for (std::size_t k = 0; k < S; ++k) {
      for (std::size_t i = 0; i < n; ++i) set_static(b, i, p, k, dist[(k + 1) * n + i]);
    }
  });
}

void Planner::take_rollouts(const Belief& b, std::vector<PredictedBelief>& pred, PlanStats& stats) {
  for (std::size_t q = 0; q < lazy_.size(); ++q) {
    const LazyTake t = lazy_.take(q);
    PredictedBelief& p = pred[t.motion];
    const std::size_t i = t.particle;
    stats.full_physics_steps += t.physics_steps;
    if (!t.status.valid()) {
      p.valid[i] = 0;
      ++stats.invalid_rollouts;
      for (std::size_t k = 0; k < p.n_steps; ++k) set_static(b, i, p, k, kFarDistance);
      continue;
    }
    // Evaluation step k holds sample k + 1; the samples the rollout did not write keep the
    // arm-only distances with the box at rest.
    for (std::size_t s = std::max<std::size_t>(t.first_sample, 1); s <= t.last_sample; ++s) {
      set_from_full(lazy_.full(), q, s, p, s - 1, i);
    }
  }
}

void Planner::gains_of(const Belief& b, std::span<const PredictedBelief> pred,
                       std::span<const std::size_t> which, PlanResult& res) {
  // In parallel, one workspace per pool slot; pred[q] is candidate which[q]'s prediction.
  for (const std::size_t c : which) {
    GainCurve& g = res.gains[c];
    for (auto* v : {&g.expected_hw, &g.h_omega, &g.gain}) v->reserve(longest_steps_);
  }
  gain_ws_.resize(rollouts_.pool().slots());
  for (GainWorkspace& ws : gain_ws_) ws.reserve(b.size(), cfg_.gain.weight_term);
  rollouts_.pool().for_each(which.size(), [&](std::size_t q, std::size_t slot, mjData&) {
    GainCurve& gc = res.gains[which[q]];
    if (pred[q].n_steps == 0) {  // shorter than one evaluation period: never chosen
      set_never_chosen(gc);
      return;
    }
    information_gain(b, pred[q], cfg_.gain, world_.contact, gain_ws_[slot], gc);
  });
}

void Planner::plan_exact(const Belief& b, const JointState& robot, PlanResult& res) {
  predict(b, robot, res.candidates, pred_, res.stats);
  rank_all(b, res);
}

void Planner::plan_screened(const Belief& b, const JointState& robot, PlanResult& res) {
  if (!screen_and_predict(b, robot, res)) plan_exact(b, robot, res);
}

bool Planner::screen_and_predict(const Belief& b, const JointState& robot, PlanResult& res) {
  const std::size_t n = b.size(), m = cfg_.strategy.screen.particles;
  const std::size_t K = cfg_.strategy.screen.keep;
  // Off where it would keep every candidate or screen every particle.
  if (K >= res.candidates.candidates.size() || m >= n) return false;
  // 1. The screen: every candidate over m particles evenly spaced by index (strictly
  //    increasing, as n > m), their weights renormalised.
  screen_idx_.resize(m);
  rest_idx_.clear();
  for (std::size_t j = 0; j < m; ++j) screen_idx_[j] = (2 * j + 1) * n / (2 * m);
  for (std::size_t i = 0, j = 0; i < n; ++i) {
    if (j < m && screen_idx_[j] == i) {
      ++j;
    } else {
      rest_idx_.push_back(i);
    }
  }
  copy_particles(b, screen_idx_, screen_belief_);
  // Every screened particle at zero weight: nothing to screen on (normalise would make them
  // uniform), so the plan goes unscreened.
  if (screen_belief_.normalise()) return false;
  copy_particles(b, rest_idx_, rest_belief_);
  predict(screen_belief_, robot, res.candidates, pred_, res.stats);
  rank_screen(screen_belief_, res);

  // 2. The kept candidates with the other particles; each pair's prediction does not depend on
  //    the rest of the belief, so the screen's are taken as they are.
  predict_along(rest_belief_, robot, rest_pred_, res.stats);
  kept_pred_.resize(K);
  for (std::size_t q = 0; q < K; ++q) {
    PredictedBelief& whole = kept_pred_[q];
    whole.reserve(n, longest_steps_);
    whole.resize(n, pred_[kept_[q]].n_steps);
    scatter_prediction(pred_[kept_[q]], screen_idx_, whole);
    scatter_prediction(rest_pred_[q], rest_idx_, whole);
    mark_moved(b, whole, ref_x_, ref_y_, ref_yaw_);
  }

  rank_kept(b, res);
  return true;
}

void Planner::rank_all(const Belief& b, PlanResult& res) {
  all_.resize(res.candidates.candidates.size());
  std::iota(all_.begin(), all_.end(), 0);
  gains_of(b, pred_, all_, res);
  rank_by_gain(res.gains, res.ranking.begin(), res.ranking.end());
}

void Planner::rank_screen(const Belief& screened, PlanResult& res) {
  rank_all(screened, res);
  kept_.assign(res.ranking.begin(),
               res.ranking.begin() + static_cast<long>(cfg_.strategy.screen.keep));
  traj_.clear();
  for (const std::size_t c : kept_) traj_.push_back(&res.candidates.candidates[c].trajectory);
}

void Planner::rank_kept(const Belief& b, PlanResult& res) {
  // The kept candidates' gains over the whole belief rank them; the dropped follow in the
  // screen's order.
  gains_of(b, kept_pred_, kept_, res);
  rank_by_gain(res.gains, res.ranking.begin(),
               res.ranking.begin() + static_cast<long>(kept_.size()));
  res.screened_out.assign(res.candidates.candidates.size(), 1);
  for (const std::size_t c : kept_) res.screened_out[c] = 0;
}

PlanResult Planner::plan(const Belief& b, const JointState& robot, const Rng& rng) {
  PlanResult res;
  plan(b, robot, rng, res);
  return res;
}

void Planner::plan(const Belief& b, const JointState& robot, const Rng& rng, PlanResult& res) {
  const auto t0 = RolloutCut::clock::now();
  if (b.size() == 0) throw InputError("planner: the belief is empty");
  // A NaN pose or a +inf log-weight would give NaN gains; a NaN robot state, -inf ones.
  validate(b, "planner: belief");
  validate(robot, "planner: robot state");
  res.stats = {};
  res.budget = {};
  sample_candidates(*scene_->model, scene_->index, *scratch_, b, robot.q, cfg_.candidates, rng,
                    cand_ws_, res.candidates);
  const std::size_t C = res.candidates.candidates.size();
  if (C == 0) throw InputError("planner: no feasible candidate motion was found");
  res.ranking.resize(C);
  std::iota(res.ranking.begin(), res.ranking.end(), 0);

  res.screened_out.clear();
  res.refine_bound.clear();
  if (cfg_.method == SelectionMethod::uninformed) {
    Rng pick = rng.split(RngPurpose::uninformed_choice);
    res.chosen = static_cast<std::size_t>(pick.below(C));
    res.gains.clear();
    const auto& traj = res.candidates.candidates[res.chosen].trajectory;
    res.prune_step = samples_of(traj, eval_every_);
    traj.prefix(traj.steps(), res.trajectory);
    return;
  }

  res.gains.resize(C);
  switch (cfg_.strategy.kind) {
    case PlanStrategy::Kind::exact:
      plan_exact(b, robot, res);
      break;
    case PlanStrategy::Kind::screen:
      plan_screened(b, robot, res);
      break;
    case PlanStrategy::Kind::budget:
      plan_budgeted(b, robot, t0, res);
      break;
  }
  res.chosen = res.ranking.front();
  const auto& traj = res.candidates.candidates[res.chosen].trajectory;
  const GainCurve& g = res.gains[res.chosen];
  if (g.best_gain > kInformativeGain) {
    res.prune_step = g.best_step + 1;
    traj.prefix(res.prune_step * eval_every_, res.trajectory);
  } else {
    res.prune_step = samples_of(traj, eval_every_);
    traj.prefix(traj.steps(), res.trajectory);
  }
}

}  // namespace tbe
