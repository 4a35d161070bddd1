// The world model: the facts the planner, the particle filter and the control loop share, in one
// struct that each of them reads (none keeps a copy of its own to drift from the others): the
// contact model and its parameters, the robot's early stop, the lazy rollouts' near-contact
// margin and the time grids with their seconds-to-steps conversions.
#pragma once

#include <cstddef>

#include "tbe/kernels/likelihood.hpp"

namespace tbe {

// The contact model P(z | d) of the filter's update and the planner's gain (paper Eq. 21, or
// Hebert et al.'s binary model). The rates default to what the simulated robot's contact signal
// gives (a touch that presses almost always reads as one, a reading far from the object almost
// never does), not to the paper's alpha_tp 0.5 and alpha_fp 0.1: Table I chose them
// (docs/results.md, "Choosing the defaults by data"); gamma is the paper's 1000 /m.
struct ContactModelConfig {
  kernels::ContactModel model = kernels::ContactModel::smooth;
  kernels::ContactModelParams params{.alpha_tp = 0.9, .alpha_fp = 0.02, .gamma = 1000.0};
};

// The time grids, in seconds.
struct TimeGrid {
  double control_period = 0.001;     // the robot's control loop (a Panda's 1 kHz)
  double planning_dt = 0.004;        // the planner's and the filter's physics step
  double measurement_period = 0.02;  // between contact readings; a whole number of planning_dt
  double eval_period = 0.04;         // between evaluation steps of Alg. 1 (and prune points)
  double settle_time = 0.3;          // the robot holds after each motion; the filter lets pushed
                                     // boxes settle as long

  // `seconds` in whole steps of `dt`, rounded to the nearest.
  [[nodiscard]] static std::size_t steps(double seconds, double dt);
  // The same, at least one.
  [[nodiscard]] static std::size_t whole_steps(double seconds, double dt);
  // Physics steps of a model stepping at `dt` between readings (at least one), between
  // evaluation steps (at least one), and held after a motion.
  [[nodiscard]] std::size_t measurement_steps(double dt) const;
  [[nodiscard]] std::size_t eval_steps(double dt) const;
  [[nodiscard]] std::size_t settle_steps(double dt) const;
};

struct WorldModel {
  ContactModelConfig contact{};
  // N: the robot ends a motion once the estimated external force exceeds this; the planner's and
  // the filter's rollouts model it (the robot holds where it is). +inf: no early stop.
  double stop_force = 10.0;
  // m, lazy rollouts: clearance added to the hand's largest displacement between two samples
  // (tbe::touch_window): covers the resting box's settling (~0.1 mm in panda_box.xml) and a path
  // that bends within one period. Checked pair by pair against naive rollouts in
  // tests/engine/planning/test_planner.cpp and tests/engine/filter/test_particle_filter.cpp.
  double near_contact_margin = 0.003;
  TimeGrid time{};
};

// The early stop as a rollout models it (PandaRolloutOptions::stop_force): 0, none, for +inf.
[[nodiscard]] double modelled_stop_force(const WorldModel& w);

// Throws InputError naming the first invalid field (the contact model's parameters, a
// non-positive force or period, a measurement period that is no whole number of planning steps).
void validate(const WorldModel& w);

}  // namespace tbe
