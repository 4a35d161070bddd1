// The open-loop grasp's target and its predicted success: where to grasp on a belief, whether a
// grasp planned there would lift the object at a given pose, and P(grasp success | belief). Two
// forms: the box's (half sizes; the scene's box, calibrated in MuJoCo) and any rigid object's
// (a kernels::ObjectShape; issue 34), which on a box gives the box's answers.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/robot/robot_interface.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace tbe {

// Whether the episode ends in a grasp: top_down (the open-loop grasp below), or none: the
// object is localised only (no grasp is made, and the load-time check_graspable is skipped).
enum class GraspMode { top_down, none };

// The open-loop grasp and how its success is predicted on a particle.
struct GraspConfig {
  GraspMode mode = GraspMode::top_down;
  double approach_height = 0.10;  // m, tcp above the grasp point before descending
  // m, tcp relative to the box centre when closing (an object: to the vertical middle of the
  // object, see grasp_target)
  double grasp_height = 0.0;
  double lift_height = 0.10;  // m, lifted after closing
  double open_width = 0.08;   // m, hand opening while approaching
  double grasp_force = 40.0;  // N, squeeze force cap while holding
  double close_time = 0.8;    // s spent closing before the lift
  double hold_time = 0.5;     // s held at the top before success is judged
  double min_rise = 0.05;     // m, the box must rise at least this much to count as lifted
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
  // An object's grasp height (grasp_target): the finger capsules' lowest point lies this far
  // below the tcp (the scene's Panda: 0.1114 + 0.009 - 0.1034 m), and it is kept at least
  // support_clearance above the object's lowest point.
  // A tall object's grasp goes higher: the hand's lowest point lies hand_height above the tcp
  // (the scene's Panda: 0.1034 - 0.06 m, the hand capsule's underside) and stays at least
  // support_clearance above the object's highest point, so the pads close on its top part.
  double finger_depth = 0.017;       // m
  double support_clearance = 0.005;  // m
  double hand_height = 0.0434;       // m
  // An object with a curved geom (sphere, capsule, cylinder, ellipsoid): MuJoCo holds it at one
  // contact point per finger (a flat face against a finger capsule: a contact line), and it
  // pivots about the line through the two unless that line passes within pivot_offset of the
  // footprint's centre (the standing 5 cm cylinder of tests/engine/task/test_grasp_cylinder.cpp
  // lifts with the line 6 mm off its centre, not 9 mm, on the side away from the robot).
  double pivot_offset = 0.007;  // m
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

// Any rigid object (issue 34): the grasp closes top-down across the object's narrowest
// horizontal width at the estimated pose (narrowest_width, core/object_geometry.hpp), the
// closing line through the centre of the footprint's extent across and along it. Predicted
// success on a particle, a check in the table plane against the particle's footprint (the
// convex hull of the object's projection; a non-convex union is taken as its hull):
// - both descending finger capsules (axes finger_radius outside the open pads) keep at least
//   lateral_margin from the footprint and lie outside it;
// - the closing line crosses the footprint between the fingers, and both points where it leaves
//   the footprint lie at least end_margin inside the footprint's extent along its long axis
//   (the particle's direction across its narrowest width, turned a quarter turn; a round
//   footprint: the closing line's normal), so the pads squeeze its sides, not its ends. The
//   object's width across the closing line (that chord) is then at most the pads' opening: a
//   convex footprint between two fingers that lie outside it;
// - an object with a curved geom: the closing line passes within pivot_offset of the centre of
//   the particle's footprint (the grasp point's place on it);
// - where the footprint is not round (narrowest_width's `round`), the yaw error modulo pi
//   between the particle's narrowest direction and the closing line is at most yaw_tolerance.
// On a box of half sizes h (h[0] >= h[1]) these are the box predicate's checks, point for point.
// A shape that is a single centred box with h[0] >= h[1] takes the box overloads' code itself
// (the same bits); any other shape the general path. Poses: the body frame's (belief.hpp);
// particles whose orientation is not a turn about the vertical of another's are handled, each
// with its own footprint. grasp_estimate's candidates are the box's (the weighted mean pose of
// a neighbourhood, yaws relative to its particle's orientation), the yaw modulo pi only where
// the footprint looks the same turned by pi about the body origin (else modulo a full turn).
// Throws InputError as the box overloads (a pose or a belief that
// validate refuses, an empty belief).
GraspEstimate grasp_estimate(const Belief& b, const kernels::ObjectShape& object,
                             const GraspConfig& g);
bool grasp_succeeds_on(const Pose& estimate, const Pose& particle,
                       const kernels::ObjectShape& object, const GraspConfig& g);
double grasp_success_probability(const Belief& b, const kernels::ObjectShape& object,
                                 const GraspConfig& g);

// Where the hand goes to close: the tcp's position and the hand's yaw (its y axis, the closing
// direction, is (-sin yaw, cos yaw); the grasp is the same turned by pi). The box's: the
// estimate's centre raised by grasp_height, yaw_of(estimate.quat) (what execute_grasp does
// today). An object's: above the centre of the closing line, at the vertical middle of the
// object plus grasp_height, but no lower than finger_depth + support_clearance above the
// object's lowest point; across its narrowest width. The single centred box (h[0] >= h[1]) takes
// the box's. Throws InputError for a pose that validate(Pose) refuses.
struct GraspTarget {
  std::array<double, 3> position{};  // m, world
  double yaw = 0;                    // rad
};
GraspTarget grasp_target(const Pose& estimate, const GraspConfig& g);
GraspTarget grasp_target(const Pose& estimate, const kernels::ObjectShape& object,
                         const GraspConfig& g);

// The load-time check: throws a one-line InputError when the gripper cannot close on the
// object in any direction (its narrowest horizontal width at `nominal` is at least open_width -
// 2 finger_radius), naming both and `grasp: none`. Does nothing when g.mode is none.
void check_graspable(const kernels::ObjectShape& object, const Pose& nominal, const GraspConfig& g);

// How the open-loop grasp's motions ended (tbe::execute_grasp).
struct GraspOutcome {
  bool ik_failed = false;          // no motion ran: no configuration reaches the grasp
  std::vector<MotionEnd> motions;  // over the estimate, down, close, lift, hold
};
// "ik_failed", or the motions' MotionEnd names joined by `separator`.
std::string to_string(const GraspOutcome& g, char separator = ',');

}  // namespace tbe
