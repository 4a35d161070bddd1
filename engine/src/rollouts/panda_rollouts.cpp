#include "tbe/engine/rollouts/panda_rollouts.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/headroom.hpp"
#include "mujoco/table_clearance.hpp"
#include "rollouts/panda_state.hpp"
#include "rollouts/rollout_task.hpp"
#include "tbe/engine/core/errors.hpp"

namespace tbe {
using detail::BatchContext;
using detail::BatchShape;
using detail::kParkedBox;
using detail::RolloutTask;
using detail::set_box;
using detail::set_robot_state;
using detail::validate_batch;

void PandaRolloutBuffers::resize(std::size_t b, std::size_t s, bool with_q) {
  batch = b;
  samples = s;
  detail::resize_with_headroom(box_pose, b * s * kPoseSize);
  detail::resize_with_headroom(contact, b * s);
  detail::resize_with_headroom(distance, b * s);
  detail::resize_with_headroom(robot_q, with_q ? b * s * kMaxArmDof : 0);
  detail::resize_with_headroom(final_box_pose, b * kPoseSize);
  detail::resize_with_headroom(final_robot, b * kRobotStateSize);
  detail::resize_with_headroom(status, b);
}

void ArmOnlyBuffers::resize(std::size_t b, std::size_t s, std::size_t p, std::size_t t) {
  batch = b;
  samples = s;
  primitives = p;
  steps = t;
  detail::resize_with_headroom(step_state, b * t * kRobotStateSize);
  detail::resize_with_headroom(primitive, b * s * p);
  detail::resize_with_headroom(robot_state, b * s * kRobotStateSize);
  detail::resize_with_headroom(contact, b * s);
  detail::resize_with_headroom(final_robot, b * kRobotStateSize);
  detail::resize_with_headroom(final_primitive, b * p);
  detail::resize_with_headroom(status, b);
}

PandaRollouts::PandaRollouts(const PandaScene& scene, RolloutPool& pool)
    : model_(scene.model), pool_(&pool), ix_(scene.index) {
  if (!model_ || pool.model_ptr().get() != model_.get()) {
    throw InputError("PandaRollouts: the pool must hold the scene's model");
  }
  const mjModel& m = *model_;
  if (m.opt.integrator == mjINT_RK4) {
    throw SceneError(scene.path.string() +
                     ": PandaRollouts needs the Euler or implicit integrator");
  }
  for (int g : ix_.hand_side_geoms) {
    switch (m.geom_type[g]) {
      case mjGEOM_SPHERE:
        prim_type_.push_back(kernels::PrimitiveType::sphere);
        break;
      case mjGEOM_CAPSULE:
        prim_type_.push_back(kernels::PrimitiveType::capsule);
        break;
      case mjGEOM_BOX:
        prim_type_.push_back(kernels::PrimitiveType::box);
        break;
      default:
        throw SceneError(scene.path.string() + ": hand-side geom " + std::to_string(g) +
                         " is not a sphere, capsule or box (the distance kernel's primitives)");
    }
  }
  is_robot_geom_.assign(static_cast<std::size_t>(m.ngeom), 0);
  for (int g : ix_.robot_geoms) is_robot_geom_[static_cast<std::size_t>(g)] = 1;

  // Arm-only steps skip MuJoCo's collision detection while the robot is clear of the table
  // (detail::table_clearance): with the object parked, the table (the object's support) is the
  // only thing the robot could touch, if every geom pair MuJoCo may test is the table with a
  // robot geom or involves the object,
  // with margins well inside the bound. The pairs it may test: the scene's predefined pairs
  // (unless collision = dynamic) and, unless collision = predefined, those its broadphase admits:
  // then no other geom may collide at all, nor two robot geoms with each other.
  const int table = ix_.object.support_geom;
  const auto is_object = [this](int g) { return ix_.object.is_geom[static_cast<std::size_t>(g)]; };
  bool only_table = table >= 0;
  const auto is_robot = [this](int g) { return is_robot_geom_[static_cast<std::size_t>(g)] != 0; };
  // The table's clearance test leaves out robot geoms welded to the world (link0): a predefined
  // pair of one with the table (which MuJoCo would test, unlike the broadphase) rules the skip out.
  const auto moving_robot = [&](int g) {
    return is_robot(g) && m.body_weldid[m.geom_bodyid[g]] != 0;
  };
  const auto table_or_object_pair = [&](int a, int b) {
    return is_object(a) || is_object(b) || (a == table && moving_robot(b)) ||
           (b == table && moving_robot(a));
  };
  if (m.opt.collision != mjCOL_DYNAMIC) {
    for (int p = 0; p < m.npair && only_table; ++p) {
      if (!table_or_object_pair(m.pair_geom1[p], m.pair_geom2[p]) ||
          m.pair_margin[p] > 0.5 * detail::kTableNear) {
        only_table = false;
      }
    }
  }
  if (m.opt.collision != mjCOL_PAIR) {
    auto collides = [&m](int g) { return m.geom_contype[g] != 0 || m.geom_conaffinity[g] != 0; };
    for (int g = 0; g < m.ngeom && only_table; ++g) {
      if (!collides(g)) continue;
      if (m.geom_margin[g] > 0.5 * detail::kTableNear) only_table = false;
      if (!is_robot(g) && !is_object(g) && g != table) only_table = false;
    }
    for (int a : ix_.robot_geoms) {
      for (int b : ix_.robot_geoms) {
        if (m.geom_bodyid[a] == m.geom_bodyid[b]) continue;
        if ((m.geom_contype[a] & m.geom_conaffinity[b]) ||
            (m.geom_contype[b] & m.geom_conaffinity[a])) {
          only_table = false;
        }
      }
    }
  }
  if (only_table) {
    mjModel* fast = nullptr;
    guarded([&] { fast = mj_copyModel(nullptr, &m); });
    if (!fast) throw MujocoError("PandaRollouts: mj_copyModel failed");
    fast->opt.disableflags |= mjDSBL_CONTACT;
    no_contact_model_ = adopt_model(fast);
  }
  slot_prims_.resize(pool.slots() * primitive_count());
}

void PandaRollouts::hand_side_primitives(const mjData& d, std::span<kernels::Primitive> out) const {
  const mjModel& m = *model_;
  for (std::size_t i = 0; i < prim_type_.size(); ++i) {
    const int g = ix_.hand_side_geoms[i];
    kernels::Primitive& p = out[i];
    p.type = prim_type_[i];
    std::copy(m.geom_size + 3 * g, m.geom_size + 3 * g + 3, p.size);
    std::copy(d.geom_xpos + 3 * g, d.geom_xpos + 3 * g + 3, p.pos);
    std::copy(d.geom_xmat + 9 * g, d.geom_xmat + 9 * g + 9, p.mat);
  }
}

void PandaRollouts::primitive_sweep(const ArmOnlyBuffers& arm, std::size_t b,
                                    std::span<double> sweep) {
  if (b >= arm.batch || arm.samples == 0 || sweep.size() > arm.samples - 1) {
    throw InputError("primitive_sweep: sweep may hold at most samples - 1 values of a rollout");
  }
  // Key points of a primitive in the world: at most 8 (box vertices).
  auto key_points = [](const kernels::Primitive& p, std::array<std::array<double, 3>, 8>& out) {
    auto world = [&](double lx, double ly, double lz, std::array<double, 3>& w) {
      for (int r = 0; r < 3; ++r) {
        w[r] = p.pos[r] + p.mat[3 * r] * lx + p.mat[3 * r + 1] * ly + p.mat[3 * r + 2] * lz;
      }
    };
    switch (p.type) {
      case kernels::PrimitiveType::sphere:
        world(0, 0, 0, out[0]);
        return 1;
      case kernels::PrimitiveType::capsule:
        world(0, 0, p.size[1], out[0]);
        world(0, 0, -p.size[1], out[1]);
        return 2;
      case kernels::PrimitiveType::box:
        for (int v = 0; v < 8; ++v) {
          world((v & 1) ? p.size[0] : -p.size[0], (v & 2) ? p.size[1] : -p.size[1],
                (v & 4) ? p.size[2] : -p.size[2], out[static_cast<std::size_t>(v)]);
        }
        return 8;
    }
    return 0;
  };
  std::array<std::array<double, 3>, 8> a{}, c{};
  for (std::size_t s = 0; s < sweep.size(); ++s) {
    const auto p0 = arm.primitives_at(b, s), p1 = arm.primitives_at(b, s + 1);
    double worst = 0.0;
    for (std::size_t i = 0; i < p0.size(); ++i) {
      const int n = key_points(p0[i], a);
      key_points(p1[i], c);
      for (int k = 0; k < n; ++k) {
        const auto& u = a[static_cast<std::size_t>(k)];
        const auto& v = c[static_cast<std::size_t>(k)];
        const double dd = std::sqrt((u[0] - v[0]) * (u[0] - v[0]) + (u[1] - v[1]) * (u[1] - v[1]) +
                                    (u[2] - v[2]) * (u[2] - v[2]));
        worst = std::isnan(dd) ? dd : std::max(worst, dd);
        if (std::isnan(worst)) break;
      }
      if (std::isnan(worst)) break;
    }
    sweep[s] = worst;
  }
}

void PandaRollouts::primitives_for_state(const JointState& state,
                                         std::span<kernels::Primitive> out) {
  if (out.size() != primitive_count()) {
    throw InputError("primitives_for_state: out must hold primitive_count() primitives");
  }
  double flat[kRobotStateSize];
  flatten(state, flat);
  pool_->for_each(1, [&](std::size_t, std::size_t, mjData& d) { pose_primitives(d, flat, out); });
}

void PandaRollouts::pose_primitives(mjData& d, const double* state,
                                    std::span<kernels::Primitive> out) const {
  if (out.size() != primitive_count()) {
    throw InputError("pose_primitives: out must hold primitive_count() primitives");
  }
  const mjModel& m = *model_;
  set_robot_state(ix_, d, unflatten(state));
  set_box(ix_, d, kParkedBox);
  guarded([&] { mj_kinematics(&m, &d); });
  hand_side_primitives(d, out);
}

void PandaRollouts::run(std::span<const PandaRolloutSpec> specs, const PandaRolloutOptions& opt,
                        PandaRolloutBuffers& out) {
  run_impl<false>(specs, opt, out);
}

void PandaRollouts::run_arm_only(std::span<const ArmOnlySpec> specs, const PandaRolloutOptions& opt,
                                 ArmOnlyBuffers& out) {
  run_impl<true>(specs, opt, out);
}

template <bool kArmOnly, class Spec, class Out>
void PandaRollouts::run_impl(std::span<const Spec> specs, const PandaRolloutOptions& opt,
                             Out& out) {
  const ImpedanceGains gains = opt.gains ? *opt.gains : localisation_gains(ix_.robot);
  const BatchShape shape =
      validate_batch(specs, opt, gains, model_->opt.timestep, primitive_count());
  if constexpr (kArmOnly) {
    out.resize(specs.size(), shape.samples, shape.primitives, shape.recorded_steps);
  } else {
    out.resize(specs.size(), shape.samples, opt.record_robot_q);
  }
  // Arm-only steps clear of the table skip collision detection on this model; null: never.
  const BatchContext ctx{
      *model_, kArmOnly && opt.skip_clear_collisions ? no_contact_model_.get() : nullptr,
      ix_,     is_robot_geom_,
      *this,   opt,
      shape,   gains};
  pool_->for_each(specs.size(), [&](std::size_t b, std::size_t slot, mjData& d) {
    std::span<kernels::Primitive> prims(slot_prims_.data() + slot * shape.primitives,
                                        shape.primitives);
    RolloutTask<kArmOnly, Spec, Out>(ctx, specs[b], b, out, prims, d).run();
  });
}

}  // namespace tbe
