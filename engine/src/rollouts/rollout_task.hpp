// One rollout of a Panda batch as a task on a pool slot: the batch's validation, its shared
// context, and the step loop with its sample writers. Private to the Panda rollouts.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "mujoco/table_clearance.hpp"
#include "rollouts/panda_state.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/guard.hpp"
#include "tbe/engine/mujoco/impedance.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"

namespace tbe::detail {

// The sizes of a batch, after validate_batch checked it.
struct BatchShape {
  std::size_t steps = 0;           // trajectory steps of the batch
  std::size_t every = 1;           // physics steps between samples
  std::size_t samples = 0;         // per rollout
  std::size_t primitives = 0;      // hand-side primitives
  std::size_t recorded_steps = 0;  // arm-only step records per rollout (steps + 1, or 0)
};

// Validates everything at the boundary (the rollouts below run unchecked). Throws InputError.
template <class Spec>
BatchShape validate_batch(std::span<const Spec> specs, const PandaRolloutOptions& opt,
                          const ImpedanceGains& gains, double timestep, std::size_t primitives) {
  if (opt.sample_every == 0) throw InputError("PandaRollouts: sample_every must be >= 1");
  for (int j = 0; j < kMaxArmDof; ++j) {
    if (!std::isfinite(gains.stiffness[j]) || !std::isfinite(gains.damping[j])) {
      throw InputError("PandaRollouts: impedance gains must be finite");
    }
  }
  std::size_t steps = opt.steps;
  for (const Spec& s : specs) {
    if (!s.trajectory) throw InputError("PandaRollouts: a rollout has no trajectory");
    if (s.trajectory->steps() == 0) throw InputError("PandaRollouts: a trajectory is empty");
    if (s.trajectory->dq.size() != s.trajectory->q.size()) {
      throw InputError("PandaRollouts: trajectory q and dq differ in length");
    }
    // Set-point k is applied at physics step k: the trajectory must be sampled at the timestep.
    if (!(std::abs(s.trajectory->dt - timestep) <= 1e-9 * timestep)) {
      throw InputError("PandaRollouts: trajectory dt " + std::to_string(s.trajectory->dt) +
                       " s differs from the model's timestep " + std::to_string(timestep) + " s");
    }
    if (opt.steps == 0) steps = std::max(steps, s.trajectory->steps());
  }
  if (!specs.empty() && steps == 0) throw InputError("PandaRollouts: the batch has no steps");
  for (const Spec& s : specs) {
    if (s.start_step > steps) throw InputError("PandaRollouts: a start step is past the horizon");
    if (s.end_at != kNoStop && s.end_at < s.start_step) {
      throw InputError("PandaRollouts: a rollout ends before its start step");
    }
  }
  BatchShape shape;
  shape.steps = steps;
  shape.every = opt.sample_every;
  shape.samples = sample_count(steps, opt.sample_every);
  shape.primitives = primitives;
  shape.recorded_steps = opt.record_steps ? steps + 1 : 0;
  return shape;
}

// What every rollout of a batch shares, read-only.
struct BatchContext {
  const mjModel& m;
  const mjModel* fast;  // m without collision detection for arm-only steps clear of the table
  const PandaIndex& ix;
  const std::vector<std::uint8_t>& is_robot;  // (ngeom)
  const PandaRollouts& rollouts;
  const PandaRolloutOptions& opt;
  BatchShape shape;
  const ImpedanceGains& gains;  // opt.gains, else the robot's localisation gains
};

// One rollout of a batch on one pool slot's mjData: full physics (kArmOnly false: Spec is
// PandaRolloutSpec, Out PandaRolloutBuffers) or the arm alone (ArmOnlySpec, ArmOnlyBuffers).
template <bool kArmOnly, class Spec, class Out>
class RolloutTask {
 public:
  RolloutTask(const BatchContext& c, const Spec& sp, std::size_t b, Out& out,
              std::span<kernels::Primitive> prims, mjData& d)
      : c_(c),
        sp_(sp),
        tr_(*sp.trajectory),
        b_(b),
        out_(out),
        prims_(prims),
        d_(d),
        horizon_(std::min(c.shape.steps, sp.end_at)),
        next_sample_((sp.start_step + c.shape.every - 1) / c.shape.every),
        end_(horizon_) {}

  void run() {
    set_robot_state(c_.ix, d_, sp_.start);
    set_box(c_.ix, d_, kArmOnly ? kParkedBox : box_of(sp_));
    for (std::size_t k = sp_.start_step; k < horizon_; ++k) {
      if (!step(k)) break;
    }
    if (status_.valid() && !stopped_early_) finish();
    status_.end_step = static_cast<std::uint32_t>(status_.valid() ? end_ : status_.failed_step);
    if constexpr (!kArmOnly) {
      if (status_.valid() && status_.touched && c_.opt.settle_steps > 0) settle();
    }
    if (!status_.valid()) mark_failed();
    write_final();
    out_.status[b_] = status_;
  }

 private:
  static Pose box_of(const Spec& sp) {
    if constexpr (kArmOnly) {
      return kParkedBox;
    } else {
      return sp.box;
    }
  }

  void fail(RolloutFailure f, std::size_t k) {
    status_.failure = f;
    status_.failed_step = static_cast<std::uint32_t>(k);
  }

  // Writes sample s from the state in d (kinematics and contacts current).
  void write_sample(std::size_t s) {
    const std::size_t bs = b_ * c_.shape.samples + s;
    const std::size_t P = c_.shape.primitives;
    if constexpr (kArmOnly) {
      c_.rollouts.hand_side_primitives(d_, {out_.primitive.data() + bs * P, P});
      flatten(get_robot_state(c_.ix, d_), out_.robot_state.data() + bs * kRobotStateSize);
      out_.contact[bs] = touches_robot(d_, c_.is_robot) ? 1 : 0;
    } else {
      const double* q = d_.qpos + c_.ix.object.qpos;
      std::copy(q, q + kPoseSize, out_.box_pose.data() + bs * kPoseSize);
      out_.contact[bs] = touches_robot(d_, c_.is_robot, c_.ix.object.is_geom) ? 1 : 0;
      c_.rollouts.hand_side_primitives(d_, prims_);
      const kernels::ObjectPoses body{{q + 0, 1}, {q + 1, 1}, {q + 2, 1}, {q + 3, 1},
                                      {q + 4, 1}, {q + 5, 1}, {q + 6, 1}};
      kernels::object_distance(prims_, *c_.ix.object.shape, body, {out_.distance.data() + bs, 1});
      if (c_.opt.record_robot_q) {
        for (int j = 0; j < kMaxArmDof; ++j) {
          out_.robot_q[bs * kMaxArmDof + static_cast<std::size_t>(j)] =
              j < c_.ix.joints ? d_.qpos[c_.ix.arm_qpos[j]] : 0.0;
        }
      }
    }
  }

  // write_sample(s), or false and the rollout marked failed at step k if the distance kernel
  // rejected a non-finite pose.
  bool write_sample_checked(std::size_t s, std::size_t k) {
    try {
      write_sample(s);
      return true;
    } catch (const std::invalid_argument&) {
      fail(RolloutFailure::non_finite_state, k);
      return false;
    }
  }

  void write_nan_sample(std::size_t s) {
    const std::size_t bs = b_ * c_.shape.samples + s;
    const std::size_t P = c_.shape.primitives;
    out_.contact[bs] = 0;
    if constexpr (kArmOnly) {
      std::fill_n(out_.primitive.data() + bs * P, P, nan_primitive());
      std::fill_n(out_.robot_state.data() + bs * kRobotStateSize, kRobotStateSize, kNaN);
    } else {
      std::fill_n(out_.box_pose.data() + bs * kPoseSize, kPoseSize, kNaN);
      out_.distance[bs] = kNaN;
      if (c_.opt.record_robot_q)
        std::fill_n(out_.robot_q.data() + bs * kMaxArmDof, kMaxArmDof, kNaN);
    }
  }

  // Arm-only with record_steps: the state at trajectory step k (kinematics need not be current).
  void write_step(std::size_t k) {
    if constexpr (kArmOnly) {
      if (c_.shape.recorded_steps > 0) {
        flatten(get_robot_state(c_.ix, d_),
                out_.step_state.data() + (b_ * c_.shape.recorded_steps + k) * kRobotStateSize);
      }
    }
  }

  // The first half of step k (positions and velocities: kinematics, contacts, qfrc_bias); the
  // model it used (arm-only steps clear of the table skip collision detection).
  const mjModel* step1() {
    const mjModel* model = &c_.m;
    if constexpr (kArmOnly) {
      set_box(c_.ix, d_, kParkedBox);
      if (c_.fast) {
        // Without collision detection; again with it if the robot may reach the table.
        guarded([&] { mj_step1(c_.fast, &d_); });
        const detail::TableClearance cl = detail::table_clearance(c_.m, c_.ix, d_);
        if (cl.axis_aligned && cl.gap >= detail::kTableNear) model = c_.fast;
      }
    }
    if (model == &c_.m) guarded([&] { mj_step1(&c_.m, &d_); });
    return model;
  }

  // Trajectory step k: the state before it is sampled, then the controller and the second half
  // of the physics step. False when the rollout ends here (failed, stopped by the early-stop
  // force, or untouched past stop_if_untouched_at).
  bool step(std::size_t k) {
    const mjModel* model = step1();
    if (RolloutFailure f = check_step(c_.m, d_); f != RolloutFailure::none) {
      fail(f, k);
      return false;
    }
    if (force_stop_) {
      // The robot holds where it stopped: every later sample is the state now.
      const std::size_t own_samples = sample_count(horizon_, c_.shape.every);
      for (std::size_t s = next_sample_; s < own_samples; ++s) {
        if (!write_sample_checked(s, k)) return false;
      }
      next_sample_ = c_.shape.samples;
      end_ = k;
      stopped_early_ = true;
      return false;
    }
    write_step(k);
    if (k % c_.shape.every == 0) {
      if (!write_sample_checked(k / c_.shape.every, k)) return false;
      next_sample_ = k / c_.shape.every + 1;
    }
    if constexpr (!kArmOnly) {
      note_touch(k);
      if (!status_.touched && k >= sp_.stop_if_untouched_at) {
        end_ = k;
        stopped_early_ = true;
        return false;
      }
    }
    const std::size_t traj_steps = tr_.steps();
    const bool inside = k < traj_steps;
    const double* q_d = tr_.q_at(inside ? k : traj_steps - 1);
    const double* dq_d = inside ? tr_.dq_at(k) : kZeroVelocity.data();
    // A batch's shared stop counts the steps that complete (end_step - start_step of a rollout
    // that was not cut).
    if (c_.opt.cut && !c_.opt.cut->take_step()) {
      fail(RolloutFailure::cut, k);
      return false;
    }
    if (!step2(model, q_d, dq_d, k)) return false;
    if constexpr (!kArmOnly) {
      if (c_.opt.stop_force > 0 &&
          robot_contact_force(c_.m, d_, c_.is_robot, c_.ix.object.is_geom) > c_.opt.stop_force) {
        force_stop_ = true;
      }
    }
    return true;
  }

  // Full physics: the first state (that of trajectory step k) in which the robot touches the box.
  void note_touch(std::size_t k) {
    if (status_.touched || !touches_robot(d_, c_.is_robot, c_.ix.object.is_geom)) return;
    status_.touched = true;
    status_.touch_step = static_cast<std::uint32_t>(k);
  }

  // The second half of step k on `model`: the controller towards (q_d, dq_d), the fingers'
  // servos, mj_step2. False, the rollout marked failed at k, if the state went bad.
  bool step2(const mjModel* model, const double* q_d, const double* dq_d, std::size_t k) {
    const double finger_target = 0.5 * tr_.finger_width;
    guarded([&] {
      apply_joint_impedance(c_.m, d_, c_.ix, c_.gains, q_d, dq_d);
      for (int a : c_.ix.finger_actuator) d_.ctrl[a] = finger_target;
      mj_step2(model, &d_);
    });
    if (RolloutFailure f = check_step(c_.m, d_); f != RolloutFailure::none) {
      fail(f, k);
      return false;
    }
    return true;
  }

  // The state after the last step (positions, kinematics and contacts), and its sample if the
  // horizon falls on one.
  void finish() {
    if constexpr (kArmOnly) set_box(c_.ix, d_, kParkedBox);
    // A settle may follow (full physics): then the first half of its first step, whose
    // positions stage is this one.
    if (!kArmOnly && c_.opt.settle_steps > 0) {
      guarded([&] { mj_step1(&c_.m, &d_); });
    } else {
      guarded([&] { mj_fwdPosition(&c_.m, &d_); });
    }
    if (RolloutFailure f = check_step(c_.m, d_); f != RolloutFailure::none) fail(f, horizon_);
    if (status_.valid()) write_step(horizon_);
    if constexpr (!kArmOnly) {
      note_touch(horizon_);
    }
    const std::size_t every = c_.shape.every;
    if (status_.valid() && horizon_ % every == 0 && next_sample_ * every == horizon_) {
      if (write_sample_checked(horizon_ / every, horizon_)) next_sample_ = horizon_ / every + 1;
    }
  }

  // PandaRolloutOptions::settle_steps after the end: the robot holds its last set-point, or
  // where it stood at the early stop, with zero velocity set-point; kinematics are current after
  // the last settle step.
  void settle() {
    std::array<double, kMaxArmDof> q_hold;
    const std::size_t traj_steps = tr_.steps();
    const double* last = tr_.q_at(std::max<std::size_t>(std::min(end_, traj_steps), 1) - 1);
    for (int j = 0; j < kMaxArmDof; ++j) {
      q_hold[static_cast<std::size_t>(j)] =
          force_stop_ && j < c_.ix.joints ? d_.qpos[c_.ix.arm_qpos[j]] : last[j];
    }
    for (std::size_t j = 0; j < c_.opt.settle_steps; ++j) {
      // At j = 0 the end's mj_step1 (the early stop's step, or finish()) is current: MuJoCo's
      // first half of a step is not bit-for-bit idempotent, so it is not repeated.
      if (j > 0) {
        guarded([&] { mj_step1(&c_.m, &d_); });
        if (RolloutFailure f = check_step(c_.m, d_); f != RolloutFailure::none) {
          fail(f, end_ + j);
          return;
        }
      }
      status_.settled_steps = static_cast<std::uint32_t>(j + 1);
      if (!step2(&c_.m, q_hold.data(), kZeroVelocity.data(), end_ + j)) return;
    }
    guarded([&] { mj_fwdPosition(&c_.m, &d_); });
    if (RolloutFailure f = check_step(c_.m, d_); f != RolloutFailure::none) {
      fail(f, end_ + c_.opt.settle_steps);
    }
  }

  // A failed rollout's remaining samples and recorded steps are NaN.
  void mark_failed() {
    for (std::size_t s = next_sample_; s < c_.shape.samples; ++s) write_nan_sample(s);
    if constexpr (kArmOnly) {
      const std::size_t T = c_.shape.recorded_steps;
      if (T > 0) {
        const std::size_t k0 = std::max<std::size_t>(status_.failed_step, sp_.start_step);
        std::fill(out_.step_state.begin() + static_cast<long>((b_ * T + k0) * kRobotStateSize),
                  out_.step_state.begin() + static_cast<long>((b_ + 1) * T * kRobotStateSize),
                  kNaN);
      }
    }
  }

  void write_final() {
    const std::size_t P = c_.shape.primitives;
    double* fr = out_.final_robot.data() + b_ * kRobotStateSize;
    if (status_.valid()) {
      flatten(get_robot_state(c_.ix, d_), fr);
      if constexpr (kArmOnly) {
        c_.rollouts.hand_side_primitives(d_, {out_.final_primitive.data() + b_ * P, P});
      } else {
        const double* q = d_.qpos + c_.ix.object.qpos;
        std::copy(q, q + kPoseSize, out_.final_box_pose.data() + b_ * kPoseSize);
      }
    } else {
      std::fill_n(fr, kRobotStateSize, kNaN);
      if constexpr (kArmOnly) {
        std::fill_n(out_.final_primitive.data() + b_ * P, P, nan_primitive());
      } else {
        std::fill_n(out_.final_box_pose.data() + b_ * kPoseSize, kPoseSize, kNaN);
      }
    }
  }

  static constexpr std::array<double, kMaxArmDof> kZeroVelocity{};

  const BatchContext& c_;
  const Spec& sp_;
  const JointTrajectory& tr_;
  std::size_t b_;
  Out& out_;
  std::span<kernels::Primitive> prims_;  // the slot's scratch
  mjData& d_;
  std::size_t horizon_;      // the step this rollout ends at
  std::size_t next_sample_;  // the first sample not yet written
  std::size_t end_;          // the step at which the rollout ended
  RolloutStatus status_;
  bool stopped_early_ = false;
  bool force_stop_ = false;  // the robot's early stop was triggered by the last step
};

}  // namespace tbe::detail
