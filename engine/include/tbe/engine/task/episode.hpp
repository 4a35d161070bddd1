// The blind-grasp episode (paper Fig. 5): starting from the bimodal prior, repeat
//   plan (information gain) -> execute through the robot interface -> filter -> P(grasp success)
// until P >= grasp_threshold or max_iterations localising motions have run, then grasp open-loop
// on the belief's estimate: approach from above, close the hand, lift.
//
// The robot is any tbe::RobotBackend behind a tbe::ControlLoop; the planner and the filter
// predict with their own (coarser) copy of the scene's model. The episode is a library function:
// it prints nothing; a callback sees each iteration as it ends (on the calling thread).
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/world_model.hpp"
#include "tbe/engine/filter/particle_filter.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/planning/planner.hpp"
#include "tbe/engine/robot/robot_interface.hpp"
#include "tbe/engine/task/grasp.hpp"
#include "tbe/engine/task/scenario.hpp"

namespace tbe {

struct EpisodeConfig {
  // Which body of the scene is the object and which plane it rests on (empty: the scene's one
  // body on a free joint, the plane under it); PandaScene::load takes it.
  ObjectSelection object{};
  // The robot by its names in the scene, its limits and gains (default: the Panda's);
  // PandaScene::load takes it.
  RobotDescription robot{};
  std::size_t particles = 100;  // N_p
  ScenarioConfig scenario{};    // where the prior's modes are and how the truth is drawn
  PriorModes prior{};           // without scenario modes: half the distance of the two modes
  double sigma_pos = 0.05;      // m
  double sigma_yaw = 0.4;       // rad
  // What the planner, the filter and the robot's loop share: the contact model, the early stop,
  // the near-contact margin, the time grids (planning step, measurement period, settle hold).
  WorldModel world{};
  PlannerConfig planner{};
  ParticleFilterConfig filter{};
  double contact_threshold = kDefaultContactThreshold;  // Nm on ||tau_ext[1..5]||
  // m: after a motion that measured a contact, the tcp is lifted straight up this far (and the
  // filter steps through that withdrawal) before the next plan; 0 = stay where the motion ended.
  double retreat_height = 0.08;
  double grasp_threshold = 0.75;
  std::size_t max_iterations = 15;
  GraspConfig grasp{};
  ControlLoopConfig loop{};  // its early stop is world.stop_force
};

// Throws InputError naming the first invalid field.
void validate(const EpisodeConfig& cfg);

struct IterationRecord {
  std::size_t iteration = 0;  // 1-based
  double planning_latency_s = 0;
  double expected_gain = 0;  // of the chosen candidate (0: uninformed)
  std::size_t chosen = 0;
  std::size_t prune_step = 0;
  std::size_t executed_steps = 0;              // planning-model steps executed
  MotionEnd motion_end = MotionEnd::finished;  // how the motion ended
  bool contact = false;                        // any contact measured during the motion
  std::size_t contacts = 0;                    // measurements with z = 1
  double grasp_probability = 0;                // after the filter
  double spread = 0;                           // m: weighted std of the particles' positions
  double ess = 0;                              // effective sample size after the filter
  ResampleKind resample = ResampleKind::none;  // the filter's resampling after the motion
  std::size_t moves_accepted = 0;    // Metropolis-Hastings moves accepted (motion and withdrawal)
  bool retreat = false;              // the hand was withdrawn after the motion
  std::size_t retreat_contacts = 0;  // measurements with z = 1 during the withdrawal
  double h_w = 0;                    // weight entropy of the belief after the filter (nats)
  double h_omega = 0;                // its density term H_Omega (Eq. 8, log m)
  // For logs:
  PlanResult plan;              // candidates, gain curves, chosen trajectory
  std::vector<std::uint8_t> z;  // measured contact signal
  std::vector<double> q_meas;   // (z.size() x 7) measured joint positions at the measurements, rad
  JointState start;             // the robot's state the iteration planned from
  Belief belief_before;         // the belief the iteration planned on (iteration 1: the prior)
  Belief belief;                // after the filter
  // Simulation only: where the box really is after the iteration (it may have been pushed);
  // set by run_simulated_episode, empty against a real robot.
  std::optional<Pose> true_box;
};

struct EpisodeResult {
  bool success = false;          // the box was lifted and held
  std::size_t iterations = 0;    // localising motions executed
  double grasp_probability = 0;  // at the moment of grasping
  // Whether the grasp came because grasp_probability reached grasp_threshold (within the budget,
  // the prior's own belief included); false: the blind grasp once max_iterations have run.
  bool confident = false;
  std::vector<double> planning_latency_s;
  Pose true_pose;
  // Simulation only: the true pose when the grasp started (a localising motion may have pushed
  // the box); set by run_simulated_episode.
  std::optional<Pose> true_pose_at_grasp;
  Pose estimate;           // where the grasp went
  GraspOutcome grasp_end;  // how the grasp motions ended (tbe::execute_grasp)
  Belief initial_belief;
};

using IterationCallback = std::function<void(const IterationRecord&)>;

// Judges, after the lift, whether the box is held (ground truth: the simulator, or a person).
using SuccessJudge = std::function<bool()>;

// The open-loop grasp on `est` from where the robot is: over it at approach_height (at rest),
// straight down to grasp_height, close with grasp_force, lift by lift_height, hold (cfg.grasp);
// every motion at the grasp gains, contact early stop on. `model` is the planner's (its timestep is
// the trajectories' dt); `d` is scratch for the inverse kinematics. Returns how the five motions
// ended, or ik_failed (then nothing moved). Whether the box is held is the caller's to judge.
GraspOutcome execute_grasp(const PandaScene& model, ControlLoop& robot, const Pose& est,
                           const EpisodeConfig& cfg, const Rng& rng, mjData& d);

// Runs one episode on `robot` (already reset with the box at `true_pose` and the arm at rest).
// The scene must have been loaded with cfg.robot (InputError otherwise).
// `scene` is the world as the planner knows it (names, box size); the planner and the filter
// run on a copy stepping at cfg.planning_dt, in a rollout pool of `threads` threads (0: all
// cores). The prior is cfg.scenario's (scenario_prior) where it is fixed in the world; placed
// around the truth, it is drawn around `true_pose` (one mode at it, the other 2 |offset| away, on
// a side drawn from rng), and that is the only use of `true_pose`. Throws InputError for a bad
// config, a true_pose that validate(Pose) refuses and a fixed prior's mode off the table or out
// of the arm's reach (scenario_prior), all before any motion; MujocoError if MuJoCo fails.
EpisodeResult run_episode(const PandaScene& scene, ControlLoop& robot, const Pose& true_pose,
                          const EpisodeConfig& cfg, const Rng& rng, int threads,
                          const SuccessJudge& judge, const IterationCallback& on_iteration = {});

}  // namespace tbe
