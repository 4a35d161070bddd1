// The information-gathering planner (paper IV, Alg. 1): sample belief-dependent candidate
// motions, predict the belief along each by rolling every particle through it, score each by its
// expected information gain, choose the best and prune it at its best step.
//
// Two rollout modes give the same answers up to contact-timing noise:
//   naive: full physics for every candidate x particle pair over the candidate's horizon;
//   lazy:  one arm-only rollout per candidate (the box out of reach); the SIMD distance kernel
//          gives every particle's distance at every evaluation step along it; a particle gets full
//          physics only over the samples where the hand may touch its resting box
//          (tbe::touch_window with WorldModel::near_contact_margin), searched step by step for the
//          first physics step at which the hand comes within `touch_step_margin` of the box
//          (tbe::LazyPredictor with LazyStart::near_step): from that step to the candidate's end
//          if the box is touched, else to the sample after the last such sample; a particle
//          never that near gets no full physics.
//          Before a touch the box rests and the impedance-controlled arm moves as if it were
//          absent, so the arm-only state is the state the full rollout would have had
//          (docs/design.md, "Making it fast").
//
// Threading: all rollouts run in the RolloutPool's arena; the result does not depend on the
// thread count. Randomness: only from the Rng passed to plan().
//
// Lifetimes: a Planner keeps pointers to its scene and its pool (through its rollouts); both must
// outlive it. plan() and predict() are not re-entrant: one Planner serves one caller at a time
// (its buffers are reused; the pool runs one batch at a time). Two planners on two pools may
// plan concurrently.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/planning/candidates.hpp"
#include "tbe/engine/planning/information_gain.hpp"
#include "tbe/engine/rollouts/lazy_prediction.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"

namespace tbe {

enum class RolloutMode { lazy, naive };
enum class SelectionMethod { proposed, uninformed };

std::string_view to_string(RolloutMode m) noexcept;
std::string_view to_string(SelectionMethod m) noexcept;

// The particle screen, an approximation: screen the candidates on `particles` of the belief's
// particles (evenly spaced by index, weights renormalised), then predict the `keep` candidates
// of best screened gain with every particle and choose among those by their gains over the whole
// belief. Each pair's prediction does not depend on the other particles, so the screened
// particles' rollouts are reused and the kept candidates' gains are the exact planner's bit for
// bit: the choice differs only where the screen drops the best candidate. A plan goes unscreened
// (exact) when `particles` is at least the belief's size, when `keep` is at least the
// candidates' count, or when its screened particles all have zero weight. Measured against the
// exact planner on the in-episode corpus in docs/results.md ("Screening the candidates").
struct CandidateScreen {
  std::size_t particles = 0;  // >= 1
  std::size_t keep = 4;       // candidates the screen passes on (>= 1)
  bool operator==(const CandidateScreen&) const = default;
};

// The planning budget, an anytime planner (docs/design.md, "The planning budget"): every
// candidate ranked first by a cheap screen over every particle (the lazy prediction's arm-only
// rollouts and distances with each box held at rest and a touched particle's reading held in
// contact from its first touched sample on: the robot's early stop, with no physics), then the
// candidates refined exactly, one at a time, while the budget lasts: the screen's best first, then
// by the screen's gain corrected for its error per step of refine bound on those refined so far. A
// refined candidate's prediction and gain are the exact planner's bit for bit (its pairs' full
// rollouts are the same rollouts); the choice is the refined candidate of best gain, or the best
// screened one if none was refined. The candidate the budget runs out in is abandoned (its work
// counted) and the plan ends there.
//   steps: the work a plan may spend, in full-physics steps, an arm-only step counting
//          kArmOnlyStepCost of one: deterministic (the same plans at any thread count and on any
//          machine); a budget below the screen's arm-only rollouts screens the candidates that
//          fit, in order (at least one), and leaves the rest unranked.
//   seconds: wall time from plan()'s start; the screen always runs in full (its cost is the
//          floor of a plan's latency) and the refinement stops at the deadline.
// Both may be set; the first to run out ends the plan. The lazy rollout mode only.
struct PlanBudget {
  double seconds = 0;     // s, > 0 or 0 (none)
  std::size_t steps = 0;  // full-physics steps, or 0 (none)
  [[nodiscard]] bool any() const { return seconds > 0 || steps > 0; }
  bool operator==(const PlanBudget&) const = default;
};
// An arm-only step's cost in full-physics steps, measured on the in-episode corpus
// (BM_CorpusBreakdown's full_over_arm_step_cost; docs/results.md, "The planning budget") and
// fixed, so that a budget in steps means the same everywhere.
inline constexpr double kArmOnlyStepCost = 0.57;

// How plan() spends its predictions on the candidates: one strategy per planner, which plan()
// dispatches on once. Each kind reads only its own parameters.
struct PlanStrategy {
  enum class Kind : std::uint8_t {
    exact,   // every candidate over every particle (the paper's; the default)
    screen,  // the particle screen (CandidateScreen)
    budget,  // the planning budget (PlanBudget)
  };
  Kind kind = Kind::exact;
  CandidateScreen screen{};  // kind == screen
  PlanBudget budget{};       // kind == budget

  [[nodiscard]] static PlanStrategy exact() { return {}; }
  [[nodiscard]] static PlanStrategy screened(std::size_t particles, std::size_t keep) {
    return {Kind::screen, {particles, keep}, {}};
  }
  [[nodiscard]] static PlanStrategy budgeted(PlanBudget b) {
    return {b.any() ? Kind::budget : Kind::exact, {}, b};
  }
  // The screen on `particles` particles (its keep as it is); 0 turns a screen off (exact).
  // The config key screen_particles. Throws InputError where a budget is set.
  void set_screen_particles(std::size_t particles);
  // A budget's seconds or steps (the config keys planning_budget_s, planning_budget_steps); both
  // 0 turn it off (exact). Throws InputError where a screen is set.
  void set_budget_seconds(double seconds);
  void set_budget_steps(std::size_t steps);
  bool operator==(const PlanStrategy&) const = default;

 private:
  void set_budget(PlanBudget b);
};
// "exact", "screen", "budget".
std::string_view to_string(PlanStrategy::Kind k) noexcept;

struct PlannerConfig {
  CandidateConfig candidates{};
  GainConfig gain{};
  RolloutMode rollout = RolloutMode::lazy;
  SelectionMethod method = SelectionMethod::proposed;
  // m, lazy mode: within such a window a particle's full physics starts at the first physics
  // step at which the arm-only hand comes within this of its resting box
  // (tbe::first_near_steps; MuJoCo detects contacts only at steps, and the resting box
  // settles ~0.1 mm); with no such step the particle is untouched and gets no full physics.
  double touch_step_margin = 0.001;
  // Exact (the default), an approximation that predicts less (config keys screen_particles,
  // screen_keep) or a planning budget (planning_budget_s, planning_budget_steps).
  PlanStrategy strategy{};
  // What the planner shares with the filter and the robot (the contact model its gain scores
  // hypothetical readings with, the early stop its rollouts model, the near-contact margin of the
  // lazy rollouts, the evaluation period) is not here: it is the WorldModel the planner is given.
};

// Throws InputError naming the first invalid field.
void validate(const PlannerConfig& cfg);

struct PlanStats {
  std::size_t arm_only_rollouts = 0;
  std::size_t full_rollouts = 0;       // candidate x particle pairs given full physics
  std::size_t full_physics_steps = 0;  // physics steps of those
  std::size_t arm_only_steps = 0;
  std::size_t invalid_rollouts = 0;  // diverged pairs (excluded from the gain)
};

// How a plan ended (PlanResult::budget).
enum class PlanEnd : std::uint8_t {
  exact,     // no budget: the exact planner (or the particle screen, or uninformed)
  complete,  // a budget that sufficed: every candidate refined, the exact planner's plan
  steps,     // the budget's steps ran out before every candidate was refined
  seconds,   // its seconds did
};
// "exact", "complete", "steps", "seconds".
std::string_view to_string(PlanEnd e) noexcept;

// What a budgeted plan spent and how it ended (all zero and `exact` without a budget). With a
// budget in steps every field is deterministic.
struct PlanBudgetReport {
  PlanEnd end = PlanEnd::exact;
  std::size_t refined = 0;   // candidates predicted exactly (their gains are the exact planner's)
  std::size_t screened = 0;  // ranked by the screen only
  std::size_t unranked = 0;  // not screened (a budget in steps below the screen's rollouts)
  // Work spent, in full-physics steps (arm-only steps x kArmOnlyStepCost, the abandoned
  // candidate's steps included); at most the budget's steps.
  double work = 0;
  [[nodiscard]] bool cut() const { return end == PlanEnd::steps || end == PlanEnd::seconds; }
};

struct PlanResult {
  CandidateSet candidates;       // the sampled candidates and their rejection counts
  std::vector<GainCurve> gains;  // (candidates) gain curve per candidate; empty: uninformed
  // Candidate indices, best expected gain first (with a screen: the kept candidates by their
  // gains, then the dropped ones by the screen's; with a budget: the refined candidates by their
  // gains, then the screened ones in the order the refinement would have taken them, then the
  // unranked).
  std::vector<std::size_t> ranking;
  // (candidates) where a screen or a budget ran: 1 where the candidate was not predicted
  // exactly; its gain curve is then the screen's (a budget's unranked candidates: empty, gain
  // -inf) and it ranks after every exact one; empty otherwise.
  std::vector<std::uint8_t> screened_out;
  // (candidates) where a budget ran: the most full-physics steps refining the candidate can take
  // (its touched pairs' windows, each from its start step to the motion's end; 0 where none
  // touches, its arm-only rollout failed or it was not screened); empty otherwise.
  std::vector<std::size_t> refine_bound;
  std::size_t chosen = 0;      // index into candidates.candidates
  std::size_t prune_step = 0;  // evaluation step (1-based sample) the choice is pruned at
  JointTrajectory trajectory;  // the chosen candidate's trajectory, pruned
  PlanStats stats;
  PlanBudgetReport budget;  // how a budgeted plan ended
  [[nodiscard]] double expected_gain() const {
    return gains.empty() ? 0.0 : gains[chosen].best_gain;
  }
};

class Planner {
 public:
  // `pool` must hold scene.model, the planning model (often a coarser copy of the robot's world,
  // see with_timestep); candidate trajectories are sampled at its timestep, so resample the
  // chosen one for a robot that runs at another rate. Throws InputError on an invalid config.
  // The evaluation period is world.time.eval_period in whole steps of the scene's timestep.
  Planner(const PandaScene& scene, RolloutPool& pool, PlannerConfig cfg = {},
          const WorldModel& world = {});

  // One planning iteration from `belief` with the robot at rest in `robot`. Throws InputError
  // for an empty belief or no feasible candidate, MujocoError if MuJoCo fails.
  PlanResult plan(const Belief& belief, const JointState& robot, const Rng& rng);
  // The same into `out`, whose storage is reused: a host that keeps one PlanResult and plans
  // again and again (same N_p, N_cand) allocates nothing in a steady iteration, once the
  // buffers have grown to the longest candidate seen (bench/bench_planner.cpp counts it).
  void plan(const Belief& belief, const JointState& robot, const Rng& rng, PlanResult& out);

  // Predicts the belief along every candidate of `set` (the rollout stage of plan()). pred:
  // one PredictedBelief per candidate, evaluation steps 1..S_c of that candidate.
  void predict(const Belief& belief, const JointState& robot, const CandidateSet& set,
               std::vector<PredictedBelief>& pred, PlanStats& stats);

  [[nodiscard]] const PlannerConfig& config() const { return cfg_; }
  [[nodiscard]] const WorldModel& world() const { return world_; }
  // Planning-model steps between evaluation steps.
  [[nodiscard]] std::size_t eval_every() const { return eval_every_; }
  [[nodiscard]] PandaRollouts& rollouts() { return rollouts_; }

 private:
  // predict() along the trajectories traj_ (pred[c] follows traj_[c]).
  void predict_along(const Belief& b, const JointState& robot, std::vector<PredictedBelief>& pred,
                     PlanStats& stats);
  void predict_naive(const Belief& b, const JointState& robot, std::vector<PredictedBelief>& pred,
                     PlanStats& stats);
  void predict_lazy(const Belief& b, const JointState& robot, std::vector<PredictedBelief>& pred,
                    PlanStats& stats);
  // The rollouts' options (sampled at the evaluation steps, to the longest of traj_).
  [[nodiscard]] PandaRolloutOptions rollout_options() const;
  // predict_lazy's search after the arm-only rollouts: every particle's distances and the pairs
  // that need full physics, per candidate on the pool (LazyPipeline::find), into pred.
  void find_lazy_pairs(const Belief& b, std::vector<PredictedBelief>& pred);
  // The full rollouts of the lazy_ batch (lazy or naive) taken into the predictions.
  void take_rollouts(const Belief& b, std::vector<PredictedBelief>& pred, PlanStats& stats);
  // The candidates' gains from pred_ over `b`, in parallel, into res.gains[c] for c in `which`.
  void gains_of(const Belief& b, std::span<const PredictedBelief> pred,
                std::span<const std::size_t> which, PlanResult& res);
  // plan()'s prediction, gains and res.ranking, one per strategy kind. The screen's falls back
  // to the exact one where the screen is off (CandidateScreen).
  void plan_exact(const Belief& b, const JointState& robot, PlanResult& res);
  void plan_screened(const Belief& b, const JointState& robot, PlanResult& res);
  // The planning budget from plan()'s start t0: the arm-only screen (screen_budgeted), then
  // the refinement (refine_budgeted), then the ranking.
  void plan_budgeted(const Belief& b, const JointState& robot, RolloutCut::clock::time_point t0,
                     PlanResult& res);
  // Sizes pred for the trajectories traj_ over b (predict_along's first stage).
  void size_predictions(const Belief& b, std::vector<PredictedBelief>& pred);
  // predict_lazy's first stages: the arm-only rollouts along traj_ and every particle's
  // distances and lazy pairs, into pred (each box at rest, no contact).
  void arm_only_stage(const Belief& b, const JointState& robot, std::vector<PredictedBelief>& pred,
                      PlanStats& stats);
  // The screen's predictions (hold_touches) and gains over every candidate of traj_ into
  // res.gains (and screen_gain_), each candidate's refine_bound, and the first order to refine
  // in (budget_order_: the screen's best gain first, the smaller bound first among equal gains).
  void screen_budgeted(const Belief& b, PlanResult& res);
  // Refines budget_order_ exactly while the budget lasts (after each candidate, the rest
  // reordered by the screen's gain corrected for its error per bound step on the refined ones):
  // res.budget, the exact gains.
  void refine_budgeted(const Belief& b, RolloutCut::clock::time_point deadline, PlanResult& res);
  // plan_screened's work; false, having done nothing, where the screen is off.
  bool screen_and_predict(const Belief& b, const JointState& robot, PlanResult& res);
  // Every candidate's gain over `b` from pred_, into res.gains, and res.ranking by them.
  void rank_all(const Belief& b, PlanResult& res);
  // A screen's stages: rank every candidate by its gain over `screened` from pred_ and take the
  // best `keep` (kept_, traj_); then rank those by their gains over `b` from kept_pred_ and
  // mark the others (res.screened_out).
  void rank_screen(const Belief& screened, PlanResult& res);
  void rank_kept(const Belief& b, PlanResult& res);

  const PandaScene* scene_;
  PlannerConfig cfg_;
  WorldModel world_;
  std::size_t eval_every_ = 1;
  PandaRollouts rollouts_;
  DataPtr scratch_;  // kinematics for the candidates' IK
  // Buffers reused across iterations.
  std::vector<const JointTrajectory*> traj_;  // (candidates) the trajectories predicted along
  ArmOnlyBuffers arm_;
  std::vector<ArmOnlySpec> arm_specs_;
  LazyPipeline lazy_;                           // the full-physics batch, lazy or naive
  std::vector<std::vector<double>> slot_dist_;  // (slots) (samples x particles) distances
  std::vector<GainWorkspace> gain_ws_;
  CandidateWorkspace cand_ws_;
  std::vector<PredictedBelief> pred_;            // (candidates) the last predictions
  std::vector<double> ref_x_, ref_y_, ref_yaw_;  // (particles) mark_moved's reference poses
  std::size_t longest_steps_ = 0;  // evaluation steps every candidate's buffers reserve
  // The screen's buffers: the screened particles and the rest (indices into the belief, and as
  // beliefs), the kept candidates, the rest's predictions along them and the whole belief's.
  std::vector<std::size_t> screen_idx_, rest_idx_, kept_, all_;
  Belief screen_belief_, rest_belief_;
  std::vector<PredictedBelief> rest_pred_, kept_pred_;
  // The budget's buffers: the screen's predictions and best gains, the order to refine in,
  // which were refined, and the batch's shared stop.
  std::vector<PredictedBelief> screen_pred_;
  std::vector<double> screen_gain_;
  std::vector<std::size_t> budget_order_;
  std::vector<std::uint8_t> refined_;
  RolloutCut cut_;
};

}  // namespace tbe
