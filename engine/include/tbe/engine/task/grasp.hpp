// The open-loop grasp's target and its predicted success: where to grasp on a belief, whether a
// grasp planned there would lift a box at a given pose, and P(grasp success | belief).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/robot/robot_interface.hpp"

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
  // N: the early stop during the grasp's motions (execute_grasp sets it on the loop and restores
  // the loop's own, EpisodeConfig::loop, the localising motions' threshold, afterwards).
  double early_stop_force = 10.0;
  // Predicted success on a particle (grasp_succeeds_on), a check in the table plane, in the
  // frame of the particle's box:
  // - both fingers pass beside the box as they descend: each finger is a vertical capsule of
  //   finger_radius whose axis lies finger_radius outside its open pad (the scene's Panda), and
  //   the capsule keeps at least lateral_margin from the box's outline;
  // - the closing line (through the grasp point, across the estimate) meets both long sides of
  //   the box between the fingers and at least end_margin from its ends, so the pads squeeze
  //   the long sides;
  // - the yaw error, modulo pi, is at most yaw_tolerance.
  // Calibrated against execute_grasp in the truth world (tbe_sim experiment grasp-tolerance;
  // the agreement is in docs/results.md).
  double finger_radius = 0.009;  // m
  double lateral_margin = 0.0;   // m between a descending finger capsule and the box
  double end_margin = 0.005;     // m between the closing line and the box's ends
  double yaw_tolerance = 0.7;    // rad, |yaw error| modulo pi
};

// Where the open-loop grasp goes, and P(grasp success | belief) for it. Each candidate is the
// weighted mean pose of the particles within 3 cm and 0.3 rad (yaw modulo pi) of one particle (a
// mode's centre, never the midpoint of two modes); the one on which the grasp succeeds for the
// largest weighted share of particles wins (ties: the lower particle index). Centres: every
// particle up to 200, else 200 spread evenly over the indices. After a systematic resampling all
// weights are equal, so "the highest-weight particle" would be an arbitrary one. Throws
// InputError on an empty belief, a belief that validate(Belief) refuses (a non-finite or non-unit
// pose, a NaN or +inf log-weight) and half sizes that are not finite and > 0.
struct GraspEstimate {
  Pose pose;
  double probability = 0;  // the weighted share of particles on which the grasp succeeds
};
GraspEstimate grasp_estimate(const Belief& b, const std::array<double, 3>& half_size,
                             const GraspConfig& g);

// Whether a grasp planned on `estimate` would succeed if the box were at `particle`. Throws
// InputError for a pose that validate(Pose) refuses or half sizes that are not finite and > 0.
bool grasp_succeeds_on(const Pose& estimate, const Pose& particle,
                       const std::array<double, 3>& half_size, const GraspConfig& g);

// P(grasp success | belief): grasp_estimate(b, half_size, g).probability (its checks too).
double grasp_success_probability(const Belief& b, const std::array<double, 3>& half_size,
                                 const GraspConfig& g);

// How the open-loop grasp's motions ended (tbe::execute_grasp).
struct GraspOutcome {
  bool ik_failed = false;          // no motion ran: no configuration reaches the grasp
  std::vector<MotionEnd> motions;  // over the estimate, down, close, lift, hold
};
// "ik_failed", or the motions' MotionEnd names joined by `separator`.
std::string to_string(const GraspOutcome& g, char separator = ',');

}  // namespace tbe
