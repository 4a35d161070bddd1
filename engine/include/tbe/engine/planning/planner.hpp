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

// How plan() spends its predictions on the candidates: one strategy per planner, which plan()
// dispatches on once. Each kind reads only its own parameters; another strategy (e.g. an anytime
// planner within a time budget) is another kind with its parameters beside `screen`.
struct PlanStrategy {
  enum class Kind : std::uint8_t {
    exact,   // every candidate over every particle (the paper's; the default)
    screen,  // the particle screen (CandidateScreen)
  };
  Kind kind = Kind::exact;
  CandidateScreen screen{};  // kind == screen

  [[nodiscard]] static PlanStrategy exact() { return {}; }
  [[nodiscard]] static PlanStrategy screened(std::size_t particles, std::size_t keep) {
    return {Kind::screen, {particles, keep}};
  }
  // The screen on `particles` particles (its keep as it is); 0 turns a screen off (exact).
  // The config key screen_particles.
  void set_screen_particles(std::size_t particles) {
    screen.particles = particles;
    if (particles > 0) {
      kind = Kind::screen;
    } else if (kind == Kind::screen) {
      kind = Kind::exact;
    }
  }
  bool operator==(const PlanStrategy&) const = default;
};
// "exact", "screen".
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
  // Exact (the default) or an approximation that predicts less (config keys screen_particles,
  // screen_keep).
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

struct PlanResult {
  CandidateSet candidates;       // the sampled candidates and their rejection counts
  std::vector<GainCurve> gains;  // (candidates) gain curve per candidate; empty: uninformed
  // Candidate indices, best expected gain first (with a screen: the kept candidates by their
  // gains, then the dropped ones by the screen's).
  std::vector<std::size_t> ranking;
  // (candidates) where a screen ran (PlanStrategy::Kind::screen): 1 where it dropped the
  // candidate, whose gain curve is then the screen's (over the screened particles) and which
  // ranks after every kept one; empty when no screen ran.
  std::vector<std::uint8_t> screened_out;
  std::size_t chosen = 0;      // index into candidates.candidates
  std::size_t prune_step = 0;  // evaluation step (1-based sample) the choice is pruned at
  JointTrajectory trajectory;  // the chosen candidate's trajectory, pruned
  PlanStats stats;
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
  void gains_of(const Belief& b, const std::vector<PredictedBelief>& pred,
                const std::vector<std::size_t>& which, PlanResult& res);
  // plan()'s prediction, gains and res.ranking, one per strategy kind. The screen's falls back
  // to the exact one where the screen is off (CandidateScreen).
  void plan_exact(const Belief& b, const JointState& robot, PlanResult& res);
  void plan_screened(const Belief& b, const JointState& robot, PlanResult& res);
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
};

}  // namespace tbe
