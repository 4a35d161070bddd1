// The blind-grasp episode (paper Fig. 5): starting from the bimodal prior, repeat
//   plan (information gain) -> execute through the robot interface -> filter -> P(grasp success)
// until P >= grasp_threshold or max_iterations localising motions have run, then grasp open-loop
// on the belief's estimate: approach from above, close the hand, lift.
//
// The robot is any tbe::RobotBackend behind a tbe::ControlLoop; the planner and the filter
// predict with their own (coarser) copy of the scene's model. The episode is a library function:
// it prints nothing; a callback sees each iteration as it ends.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tbe/engine/belief.hpp"
#include "tbe/engine/particle_filter.hpp"
#include "tbe/engine/planner.hpp"
#include "tbe/engine/robot_interface.hpp"
#include "tbe/engine/scenario.hpp"
#include "tbe/engine/scene.hpp"

namespace tbe {

// The open-loop grasp and how its success is predicted on a particle.
struct GraspConfig {
  double approach_height = 0.10;  // m, tcp above the grasp point before descending
  double grasp_height = 0.0;      // m, tcp relative to the box centre when closing
  double lift_height = 0.10;      // m, lifted after closing
  double open_width = 0.08;       // m, hand opening while approaching
  double grasp_force = 40.0;      // N, squeeze force cap while holding
  double close_time = 0.8;        // s spent closing before the lift
  double hold_time = 0.5;         // s held at the top before success is judged
  double min_rise = 0.05;         // m, the box must rise at least this much to count as lifted
  // Predicted success on a particle (grasp_succeeds_on), a check in the table plane, in the
  // frame of the particle's box:
  // - both fingers pass beside the box as they descend: each finger is a vertical capsule of
  //   finger_radius whose axis lies finger_radius outside its open pad (the scene's Panda), and
  //   the capsule keeps at least lateral_margin from the box's outline;
  // - the closing line (through the grasp point, across the estimate) meets both long sides of
  //   the box between the fingers and at least end_margin from its ends, so the pads squeeze
  //   the long sides;
  // - the yaw error, modulo pi, is at most yaw_tolerance.
  // Calibrated against execute_grasp in the truth world (tbe_sim experiment grasp-tolerance): on
  // 2,499 grasps with the box up to 6 cm along, 2.5 cm across and 0.8 rad off the estimate, these
  // defaults agree with 97.6 % of the outcomes and predict no grasp to succeed that failed.
  double finger_radius = 0.009;  // m
  double lateral_margin = 0.0;   // m between a descending finger capsule and the box
  double end_margin = 0.005;     // m between the closing line and the box's ends
  double yaw_tolerance = 0.7;    // rad, |yaw error| modulo pi
};

struct EpisodeConfig {
  std::size_t particles = 100;  // N_p
  PriorModes prior{};           // the two modes around the true pose (one at the truth)
  double sigma_pos = 0.05;      // m
  double sigma_yaw = 0.4;       // rad
  double planning_dt = 0.004;   // s, the planner's and filter's physics step
  PlannerConfig planner{};
  ParticleFilterConfig filter{};
  double measurement_period = 0.02;                     // s; a whole number of planning steps
  double contact_threshold = kDefaultContactThreshold;  // Nm on ||tau_ext[1..5]||
  double settle_time = 0.3;  // s held after each motion before the filter runs
  // m: after a motion that measured a contact, the tcp is lifted straight up this far (and the
  // filter steps through that withdrawal) before the next plan; 0 = stay where the motion ended.
  double retreat_height = 0.08;
  double grasp_threshold = 0.75;
  std::size_t max_iterations = 15;
  GraspConfig grasp{};
  ControlLoopConfig loop{};
};

// Throws InputError naming the first invalid field.
void validate(const EpisodeConfig& cfg);

// Where the open-loop grasp goes, and P(grasp success | belief) for it. Each candidate is the
// weighted mean pose of the particles within 3 cm and 0.3 rad (yaw modulo pi) of one particle (a
// mode's centre, never the midpoint of two modes); the one on which the grasp succeeds for the
// largest weighted share of particles wins (ties: the lower particle index). Centres: every
// particle up to 200, else 200 spread evenly over the indices. After a systematic resampling all
// weights are equal, so "the highest-weight particle" would be an arbitrary one. Throws
// InputError on an empty belief.
struct GraspEstimate {
  Pose pose;
  double probability = 0;  // the weighted share of particles on which the grasp succeeds
};
GraspEstimate grasp_estimate(const Belief& b, const std::array<double, 3>& half_size,
                             const GraspConfig& g);

// Whether a grasp planned on `estimate` would succeed if the box were at `particle`.
bool grasp_succeeds_on(const Pose& estimate, const Pose& particle,
                       const std::array<double, 3>& half_size, const GraspConfig& g);

// P(grasp success | belief): grasp_estimate(b, half_size, g).probability.
double grasp_success_probability(const Belief& b, const std::array<double, 3>& half_size,
                                 const GraspConfig& g);

struct IterationRecord {
  std::size_t iteration = 0;  // 1-based
  double planning_latency_s = 0;
  double expected_gain = 0;  // of the chosen candidate (0: uninformed)
  std::size_t chosen = 0;
  std::size_t prune_step = 0;
  std::size_t executed_steps = 0;    // planning-model steps executed
  std::string motion_end;            // how the motion ended (tbe::MotionEnd name)
  bool contact = false;              // any contact measured during the motion
  std::size_t contacts = 0;          // measurements with z = 1
  double grasp_probability = 0;      // after the filter
  double spread = 0;                 // m: weighted std of the particles' positions
  double ess = 0;                    // effective sample size after the filter
  std::string resample;              // none / systematic / contact_aware
  std::size_t moves_accepted = 0;    // Metropolis-Hastings moves accepted (motion and withdrawal)
  bool retreat = false;              // the hand was withdrawn after the motion
  std::size_t retreat_contacts = 0;  // measurements with z = 1 during the withdrawal
  double h_w = 0;                    // weight entropy of the belief after the filter (nats)
  double h_omega = 0;                // its density term H_Omega (Eq. 8, log m)
  // For logs:
  PlanResult plan;              // candidates, gain curves, chosen trajectory
  std::vector<std::uint8_t> z;  // measured contact signal
  std::vector<double> q_meas;   // (z.size() x 7) measured joint positions at the measurements, rad
  Belief belief;                // after the filter
  // Simulation only: where the box really is after the iteration (it may have been pushed);
  // set by run_simulated_episode, empty against a real robot.
  std::optional<Pose> true_box;
};

struct EpisodeResult {
  bool success = false;          // the box was lifted and held
  std::size_t iterations = 0;    // localising motions executed
  double grasp_probability = 0;  // at the moment of grasping
  std::vector<double> planning_latency_s;
  Pose true_pose;
  // Simulation only: the true pose when the grasp started (a localising motion may have pushed
  // the box); set by run_simulated_episode.
  std::optional<Pose> true_pose_at_grasp;
  Pose estimate;          // where the grasp went
  std::string grasp_end;  // how the grasp motions ended (tbe::execute_grasp)
  Belief initial_belief;
};

using IterationCallback = std::function<void(const IterationRecord&)>;

// Judges, after the lift, whether the box is held (ground truth: the simulator, or a person).
using SuccessJudge = std::function<bool()>;

// The open-loop grasp on `est` from where the robot is: over it at approach_height (at rest),
// straight down to grasp_height, close with grasp_force, lift by lift_height, hold (cfg.grasp);
// every motion at the grasp gains, contact early stop on. `model` is the planner's (its timestep is
// the trajectories' dt); `d` is scratch for the inverse kinematics. Returns how the five motions
// ended, comma-separated (tbe::MotionEnd names), or "ik_failed" (then nothing moved). Whether
// the box is held is the caller's to judge.
std::string execute_grasp(const PandaScene& model, ControlLoop& robot, const Pose& est,
                          const EpisodeConfig& cfg, const Rng& rng, mjData& d);

// Runs one episode on `robot` (already reset with the box at `true_pose` and the arm at rest).
// `scene` is the world as the planner knows it (names, box size); the planner and the filter
// run on a copy stepping at cfg.planning_dt, in a rollout pool of `threads` threads (0: all
// cores). The prior is drawn around `true_pose` (one mode at it, the other 2 |offset| away, on
// a side drawn from rng). Throws InputError for a bad config, MujocoError if MuJoCo fails.
EpisodeResult run_episode(const PandaScene& scene, ControlLoop& robot, const Pose& true_pose,
                          const EpisodeConfig& cfg, const Rng& rng, int threads,
                          const SuccessJudge& judge, const IterationCallback& on_iteration = {});

}  // namespace tbe
