#include "tbe/engine/rollout_pool.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/partitioner.h>

#include "headroom.hpp"
#include "table_clearance.hpp"
#include "tbe/engine/errors.hpp"

namespace tbe {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The warning counters that invalidate a rollout, in the order check_step reports them.
// mjWARN_VGEOMFULL concerns rendering only.
constexpr std::pair<int, RolloutFailure> kWarningFailures[] = {
    {mjWARN_BADQPOS, RolloutFailure::bad_qpos},
    {mjWARN_BADQVEL, RolloutFailure::bad_qvel},
    {mjWARN_BADQACC, RolloutFailure::bad_qacc},
    {mjWARN_BADCTRL, RolloutFailure::bad_ctrl},
    {mjWARN_CONTACTFULL, RolloutFailure::contact_full},
    {mjWARN_CNSTRFULL, RolloutFailure::constraint_full},
    {mjWARN_INERTIA, RolloutFailure::singular_inertia},
};

bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

void set_robot_state(const PandaIndex& ix, mjData& d, const JointState& s) {
  for (int j = 0; j < kArmDof; ++j) {
    d.qpos[ix.arm_qpos[j]] = s.q[j];
    d.qvel[ix.arm_dof[j]] = s.dq[j];
  }
  for (int f = 0; f < 2; ++f) {
    d.qpos[ix.finger_qpos[f]] = s.finger_q[f];
    d.qvel[ix.finger_dof[f]] = s.finger_dq[f];
  }
}

JointState get_robot_state(const PandaIndex& ix, const mjData& d) {
  JointState s;
  for (int j = 0; j < kArmDof; ++j) {
    s.q[j] = d.qpos[ix.arm_qpos[j]];
    s.dq[j] = d.qvel[ix.arm_dof[j]];
  }
  for (int f = 0; f < 2; ++f) {
    s.finger_q[f] = d.qpos[ix.finger_qpos[f]];
    s.finger_dq[f] = d.qvel[ix.finger_dof[f]];
  }
  return s;
}

// The box at rest at `pose`.
void set_box(const PandaIndex& ix, mjData& d, const Pose& p) {
  double* q = d.qpos + ix.box_qpos;
  q[0] = p.pos[0];
  q[1] = p.pos[1];
  q[2] = p.pos[2];
  q[3] = p.quat[0];
  q[4] = p.quat[1];
  q[5] = p.quat[2];
  q[6] = p.quat[3];
  std::fill(d.qvel + ix.box_dof, d.qvel + ix.box_dof + 6, 0.0);
}

// Arm-only rollouts park the box far above the table (out of every geom's reach; below a plane
// table it would collide with it), at rest, before every step.
const Pose kParkedBox{{0.0, 0.0, 50.0}, {1.0, 0.0, 0.0, 0.0}};

kernels::Primitive nan_primitive() {
  kernels::Primitive p;
  p.pos[0] = p.pos[1] = p.pos[2] = kNaN;
  return p;
}

// Any contact with dist <= 0 between geom `a` (or any robot geom if a < 0) and a robot geom.
// Sum of the normal forces of the contacts between geom a and robot geoms (N); d after mj_step2.
double robot_contact_force(const mjModel& m, mjData& d, const std::vector<std::uint8_t>& is_robot,
                           int a) {
  double total = 0;
  for (int c = 0; c < d.ncon; ++c) {
    const mjContact& con = d.contact[c];
    const int g1 = con.geom1, g2 = con.geom2;
    if (!((g1 == a && is_robot[g2]) || (g2 == a && is_robot[g1]))) continue;
    mjtNum f[6];
    mj_contactForce(&m, &d, c, f);
    total += std::abs(f[0]);
  }
  return total;
}

bool touches_robot(const mjData& d, const std::vector<std::uint8_t>& is_robot, int a) {
  for (int c = 0; c < d.ncon; ++c) {
    const mjContact& con = d.contact[c];
    if (con.dist > 0) continue;
    const int g1 = con.geom1, g2 = con.geom2;
    if (a < 0) {
      if (is_robot[g1] || is_robot[g2]) return true;
    } else if ((g1 == a && is_robot[g2]) || (g2 == a && is_robot[g1])) {
      return true;
    }
  }
  return false;
}

}  // namespace

// ------------------------------------------------------------------------------------------------

std::string_view failure_name(RolloutFailure f) noexcept {
  switch (f) {
    case RolloutFailure::none:
      return "none";
    case RolloutFailure::bad_qpos:
      return "bad_qpos";
    case RolloutFailure::bad_qvel:
      return "bad_qvel";
    case RolloutFailure::bad_qacc:
      return "bad_qacc";
    case RolloutFailure::bad_ctrl:
      return "bad_ctrl";
    case RolloutFailure::contact_full:
      return "contact_full";
    case RolloutFailure::constraint_full:
      return "constraint_full";
    case RolloutFailure::singular_inertia:
      return "singular_inertia";
    case RolloutFailure::non_finite_state:
      return "non_finite_state";
  }
  return "unknown";
}

RolloutFailure check_step(const mjModel& m, const mjData& d) noexcept {
  for (const auto& [w, f] : kWarningFailures) {
    if (d.warning[w].number > 0) return f;
  }
  if (!all_finite(d.qpos, m.nq) || !all_finite(d.qvel, m.nv) || !all_finite(d.qacc, m.nv)) {
    return RolloutFailure::non_finite_state;
  }
  return RolloutFailure::none;
}

RolloutFailure step_checked(const mjModel& m, mjData& d) {
  guarded([&] { mj_step(&m, &d); });
  return check_step(m, d);
}

void reset_rollout_data(const mjModel& m, mjData& d) {
  guarded([&] { mj_resetData(&m, &d); });
  // mj_resetData of MuJoCo 2.2 already clears these; zeroing them again costs nothing and keeps
  // the hygiene independent of the MuJoCo version.
  std::fill(d.qacc_warmstart, d.qacc_warmstart + m.nv, 0.0);
  std::fill(d.qacc, d.qacc + m.nv, 0.0);
  std::fill(d.qfrc_applied, d.qfrc_applied + m.nv, 0.0);
  std::fill(d.xfrc_applied, d.xfrc_applied + 6 * m.nbody, 0.0);
  std::fill(d.ctrl, d.ctrl + m.nu, 0.0);
  std::fill(d.act, d.act + m.na, 0.0);
  std::fill(d.userdata, d.userdata + m.nuserdata, 0.0);
  for (mjWarningStat& w : d.warning) w = {0, 0};
  d.time = 0.0;
}

// ------------------------------------------------------------------------------------------------

RolloutPool::RolloutPool(ModelPtr model, int threads) : model_(std::move(model)) {
  if (!model_) throw InputError("RolloutPool: the model is null");
  if (threads < 0) throw InputError("RolloutPool: threads must be >= 0 (0 = all)");
  int concurrency = threads;
  if (threads == 0) concurrency = tbb::task_arena::automatic;  // a copy: no odr-use
  own_arena_ = std::make_unique<tbb::task_arena>(concurrency);
  own_arena_->initialize();
  arena_ = own_arena_.get();
  make_data();
}

RolloutPool::RolloutPool(ModelPtr model, tbb::task_arena& arena)
    : model_(std::move(model)), arena_(&arena) {
  if (!model_) throw InputError("RolloutPool: the model is null");
  arena.initialize();
  make_data();
}

RolloutPool::~RolloutPool() {
  for (mjData* d : data_) mj_deleteData(d);
}

void RolloutPool::make_data() {
  const int n = arena_->max_concurrency();
  if (n < 1) throw InputError("RolloutPool: the arena has no concurrency");
  data_.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    mjData* d = nullptr;
    try {
      guarded([&] { d = mj_makeData(model_.get()); });
    } catch (...) {
      for (mjData* p : data_) mj_deleteData(p);
      data_.clear();
      throw;
    }
    if (!d) {
      for (mjData* p : data_) mj_deleteData(p);
      data_.clear();
      throw MujocoError("RolloutPool: mj_makeData failed");
    }
    data_.push_back(d);
  }
}

void RolloutPool::run_erased(std::size_t count, ErasedBody fn, void* ctx) {
  bool expected = false;
  if (!busy_.compare_exchange_strong(expected, true)) {
    throw InputError("RolloutPool: a batch is already running on this pool");
  }
  struct Release {
    std::atomic<bool>& flag;
    ~Release() { flag.store(false); }
  } release{busy_};

  detail::assign_with_headroom(errors_, count, std::exception_ptr{});
  if (count == 0) return;
  const std::size_t grain = 1;  // rollouts differ in length by 100x: balance them one by one
  const mjModel& m = *model_;
  arena_->execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, count, grain),
        [&](const tbb::blocked_range<std::size_t>& r) {
          const int t = tbb::this_task_arena::current_thread_index();
          const std::size_t slot = static_cast<std::size_t>(t);
          mjData& d = *data_[slot];
          for (std::size_t i = r.begin(); i != r.end(); ++i) {
            try {
              reset_rollout_data(m, d);
              fn(ctx, i, slot, d);
            } catch (...) {
              errors_[i] = std::current_exception();
              try {
                reset_rollout_data(m, d);
              } catch (...) {  // the next rollout resets it again
              }
            }
          }
        },
        tbb::simple_partitioner());
  });
  std::exception_ptr first;
  for (std::exception_ptr& e : errors_) {
    if (e && !first) first = e;
    e = nullptr;
  }
  if (first) std::rethrow_exception(first);
}

// ------------------------------------------------------------------------------------------------

void flatten(const JointState& s, double* out) {
  std::copy(s.q.begin(), s.q.end(), out);
  std::copy(s.dq.begin(), s.dq.end(), out + 7);
  std::copy(s.finger_q.begin(), s.finger_q.end(), out + 14);
  std::copy(s.finger_dq.begin(), s.finger_dq.end(), out + 16);
}

JointState unflatten(const double* in) {
  JointState s;
  std::copy(in, in + 7, s.q.begin());
  std::copy(in + 7, in + 14, s.dq.begin());
  std::copy(in + 14, in + 16, s.finger_q.begin());
  std::copy(in + 16, in + 18, s.finger_dq.begin());
  return s;
}

void PandaRolloutBuffers::resize(std::size_t b, std::size_t s, bool with_q) {
  batch = b;
  samples = s;
  detail::resize_with_headroom(box_pose, b * s * kPoseSize);
  detail::resize_with_headroom(contact, b * s);
  detail::resize_with_headroom(distance, b * s);
  detail::resize_with_headroom(robot_q, with_q ? b * s * kArmDof : 0);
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
  const int bg = ix_.box_geom;
  const double* gp = m.geom_pos + 3 * bg;
  const double* gq = m.geom_quat + 4 * bg;
  const double off = std::abs(gp[0]) + std::abs(gp[1]) + std::abs(gp[2]) + std::abs(gq[1]) +
                     std::abs(gq[2]) + std::abs(gq[3]) + std::abs(gq[0] - 1.0);
  if (off > 1e-12) {
    throw SceneError(scene.path.string() + ": the box geom must sit at the box body's origin");
  }

  is_robot_geom_.assign(static_cast<std::size_t>(m.ngeom), 0);
  for (int g : ix_.robot_geoms) is_robot_geom_[static_cast<std::size_t>(g)] = 1;

  // Arm-only steps skip MuJoCo's collision detection while the robot is clear of the table
  // (detail::table_clearance): with the box parked, the table is the only thing the robot could
  // touch, if the scene has no explicit contact pairs, no other colliding geom, no robot geoms
  // that may collide with each other, and geom margins well inside the bound.
  bool only_table = ix_.table_geom >= 0 && m.npair == 0;
  auto collides = [&m](int g) { return m.geom_contype[g] != 0 || m.geom_conaffinity[g] != 0; };
  for (int g = 0; g < m.ngeom && only_table; ++g) {
    if (!collides(g)) continue;
    if (m.geom_margin[g] > 0.5 * detail::kTableNear) only_table = false;
    if (!is_robot_geom_[static_cast<std::size_t>(g)] && g != ix_.box_geom && g != ix_.table_geom)
      only_table = false;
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

TouchWindow touch_window(const double* dist, std::size_t stride, std::span<const double> sweep,
                         double margin) {
  TouchWindow w;
  if (sweep.empty()) {
    if (!(dist[0] >= margin)) w.any = true;
    return w;
  }
  for (std::size_t s = 0; s < sweep.size(); ++s) {
    const double a = dist[s * stride], b = dist[(s + 1) * stride];
    if (std::isnan(a) || std::isnan(b) || !(std::min(a, b) >= sweep[s] + margin)) {
      if (!w.any) w.first = s;
      w.any = true;
      w.last = s;
    }
  }
  return w;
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

void NearSearchWorkspace::reserve(std::size_t queries, std::size_t primitives) {
  const auto room = [](auto& v, std::size_t n) {
    if (v.capacity() < n) v.reserve(n + n / 2);
  };
  room(order, queries);
  room(active, queries);
  for (auto* v : {&x, &y, &z, &qw, &qx, &qy, &qz, &dist}) room(*v, queries);
  room(prims, primitives);
}

void PandaRollouts::first_near_steps(const ArmOnlyBuffers& arm, std::size_t b,
                                     const kernels::BoxPoses& boxes,
                                     std::span<const NearQuery> queries, double margin, mjData& d,
                                     NearSearchWorkspace& ws, std::span<std::size_t> out) const {
  if (out.size() != queries.size()) {
    throw InputError("first_near_steps: out must hold one step per query");
  }
  if (b >= arm.batch || arm.steps == 0) {
    throw InputError("first_near_steps: the arm-only rollout's steps were not recorded");
  }
  for (const NearQuery& q : queries) {
    if (q.first_step > q.last_step || q.last_step >= arm.steps || q.particle >= boxes.x.size()) {
      throw InputError("first_near_steps: a query's steps or particle are out of range");
    }
  }
  std::fill(out.begin(), out.end(), kNoStop);
  const std::size_t nq = queries.size();
  if (nq == 0) return;
  detail::resize_with_headroom(ws.order, nq);
  std::iota(ws.order.begin(), ws.order.end(), std::size_t{0});
  std::sort(ws.order.begin(), ws.order.end(), [&](std::size_t a, std::size_t c) {
    return queries[a].first_step < queries[c].first_step ||
           (queries[a].first_step == queries[c].first_step && a < c);
  });
  if (ws.active.capacity() < nq) ws.active.reserve(nq + nq / 2);
  ws.active.clear();
  for (auto* v : {&ws.x, &ws.y, &ws.z, &ws.qw, &ws.qx, &ws.qy, &ws.qz, &ws.dist}) {
    detail::resize_with_headroom(*v, nq);
  }
  detail::resize_with_headroom(ws.prims, primitive_count());

  std::size_t next = 0;  // the next query (in ws.order) to open
  std::size_t k = queries[ws.order[0]].first_step;
  for (;;) {
    while (next < nq && queries[ws.order[next]].first_step <= k)
      ws.active.push_back(ws.order[next++]);
    std::erase_if(ws.active, [&](std::size_t q) { return queries[q].last_step < k; });
    if (ws.active.empty()) {
      if (next == nq) break;
      k = queries[ws.order[next]].first_step;
      continue;
    }
    const double* state = arm.step_state_at(b, k);
    const std::size_t m = ws.active.size();
    if (!all_finite(state, static_cast<int>(kRobotStateSize))) {
      std::fill_n(ws.dist.begin(), m, kNaN);  // a missing step may hold a touch
    } else {
      pose_primitives(d, state, ws.prims);
      for (std::size_t j = 0; j < m; ++j) {
        const std::size_t i = queries[ws.active[j]].particle;
        ws.x[j] = boxes.x[i];
        ws.y[j] = boxes.y[i];
        ws.z[j] = boxes.z[i];
        ws.qw[j] = boxes.qw[i];
        ws.qx[j] = boxes.qx[i];
        ws.qy[j] = boxes.qy[i];
        ws.qz[j] = boxes.qz[i];
      }
      const auto col = [m](const std::vector<double>& v) {
        return std::span<const double>(v.data(), m);
      };
      kernels::box_distance(
          ws.prims, ix_.box_half_size,
          {col(ws.x), col(ws.y), col(ws.z), col(ws.qw), col(ws.qx), col(ws.qy), col(ws.qz)},
          {ws.dist.data(), m});
    }
    std::size_t kept = 0;
    for (std::size_t j = 0; j < m; ++j) {
      const std::size_t q = ws.active[j];
      if (!(ws.dist[j] > margin)) {
        out[q] = k;  // near (or unknown): full physics from here
      } else {
        ws.active[kept++] = q;
      }
    }
    ws.active.resize(kept);
    ++k;
  }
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
  // Validate everything at the boundary; the loop below runs unchecked.
  const std::size_t every = opt.sample_every;
  if (every == 0) throw InputError("PandaRollouts: sample_every must be >= 1");
  for (int j = 0; j < kArmDof; ++j) {
    if (!std::isfinite(opt.gains.stiffness[j]) || !std::isfinite(opt.gains.damping[j])) {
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
    if (!(std::abs(s.trajectory->dt - model_->opt.timestep) <= 1e-9 * model_->opt.timestep)) {
      throw InputError("PandaRollouts: trajectory dt " + std::to_string(s.trajectory->dt) +
                       " s differs from the model's timestep " +
                       std::to_string(model_->opt.timestep) + " s");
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
  const std::size_t n_samples = sample_count(steps, every);
  const std::size_t n_prims = primitive_count();
  const std::size_t n_steps = opt.record_steps ? steps + 1 : 0;  // arm-only step records
  if constexpr (kArmOnly) {
    out.resize(specs.size(), n_samples, n_prims, n_steps);
  } else {
    out.resize(specs.size(), n_samples, opt.record_robot_q);
  }

  const mjModel& m = *model_;
  // Arm-only steps clear of the table skip collision detection on this model; null: never.
  const mjModel* fast = kArmOnly && opt.skip_clear_collisions ? no_contact_model_.get() : nullptr;
  const PandaIndex& ix = ix_;
  const std::array<double, kArmDof> zero_velocity{};
  const std::array<double, 3> half = ix.box_half_size;

  pool_->for_each(specs.size(), [&](std::size_t b, std::size_t slot, mjData& d) {
    const Spec& sp = specs[b];
    const JointTrajectory& tr = *sp.trajectory;
    const std::size_t traj_steps = tr.steps();
    const std::size_t horizon = std::min(steps, sp.end_at);  // the step this rollout ends at
    const double finger_target = 0.5 * tr.finger_width;
    std::span<kernels::Primitive> prims(slot_prims_.data() + slot * n_prims, n_prims);

    set_robot_state(ix, d, sp.start);
    if constexpr (kArmOnly) {
      set_box(ix, d, kParkedBox);
    } else {
      set_box(ix, d, sp.box);
    }

    // Writes sample s from the state in d (kinematics and contacts current).
    auto write_sample = [&](std::size_t s) {
      const std::size_t bs = b * n_samples + s;
      if constexpr (kArmOnly) {
        hand_side_primitives(d, {out.primitive.data() + bs * n_prims, n_prims});
        flatten(get_robot_state(ix, d), out.robot_state.data() + bs * kRobotStateSize);
        out.contact[bs] = touches_robot(d, is_robot_geom_, -1) ? 1 : 0;
      } else {
        const double* q = d.qpos + ix.box_qpos;
        std::copy(q, q + kPoseSize, out.box_pose.data() + bs * kPoseSize);
        out.contact[bs] = touches_robot(d, is_robot_geom_, ix.box_geom) ? 1 : 0;
        hand_side_primitives(d, prims);
        const kernels::BoxPoses box{{q + 0, 1}, {q + 1, 1}, {q + 2, 1}, {q + 3, 1},
                                    {q + 4, 1}, {q + 5, 1}, {q + 6, 1}};
        kernels::box_distance(prims, half, box, {out.distance.data() + bs, 1});
        if (opt.record_robot_q) {
          for (int j = 0; j < kArmDof; ++j) {
            out.robot_q[bs * kArmDof + static_cast<std::size_t>(j)] = d.qpos[ix.arm_qpos[j]];
          }
        }
      }
    };
    auto write_nan_sample = [&](std::size_t s) {
      const std::size_t bs = b * n_samples + s;
      out.contact[bs] = 0;
      if constexpr (kArmOnly) {
        std::fill_n(out.primitive.data() + bs * n_prims, n_prims, nan_primitive());
        std::fill_n(out.robot_state.data() + bs * kRobotStateSize, kRobotStateSize, kNaN);
      } else {
        std::fill_n(out.box_pose.data() + bs * kPoseSize, kPoseSize, kNaN);
        out.distance[bs] = kNaN;
        if (opt.record_robot_q) std::fill_n(out.robot_q.data() + bs * kArmDof, kArmDof, kNaN);
      }
    };

    // Arm-only with record_steps: the state at trajectory step k (kinematics need not be current).
    auto write_step = [&](std::size_t k) {
      if constexpr (kArmOnly) {
        if (n_steps > 0) {
          flatten(get_robot_state(ix, d),
                  out.step_state.data() + (b * n_steps + k) * kRobotStateSize);
        }
      }
    };

    RolloutStatus status;
    std::size_t next_sample = (sp.start_step + every - 1) / every;  // first s with s*every >= k0
    auto fail = [&](RolloutFailure f, std::size_t k) {
      status.failure = f;
      status.failed_step = static_cast<std::uint32_t>(k);
    };

    std::size_t end = horizon;  // step at which the rollout ends
    bool stopped_early = false;
    bool force_stop = false;  // the robot's early stop was triggered by the last step
    for (std::size_t k = sp.start_step; k < horizon; ++k) {
      const mjModel* step_model = &m;  // the model of this step's two halves
      if constexpr (kArmOnly) {
        set_box(ix, d, kParkedBox);
        if (fast) {
          // Without collision detection; again with it if the robot may reach the table.
          guarded([&] { mj_step1(fast, &d); });
          const detail::TableClearance c = detail::table_clearance(m, ix, d);
          if (c.axis_aligned && c.gap >= detail::kTableNear) step_model = fast;
        }
      }
      if (step_model == &m) guarded([&] { mj_step1(&m, &d); });
      if (RolloutFailure f = check_step(m, d); f != RolloutFailure::none) {
        fail(f, k);
        break;
      }
      if (force_stop) {
        // The robot holds where it stopped: every later sample is the state now.
        try {
          const std::size_t own_samples = sample_count(horizon, every);
          for (std::size_t s = next_sample; s < own_samples; ++s) write_sample(s);
        } catch (const std::invalid_argument&) {
          fail(RolloutFailure::non_finite_state, k);
          break;
        }
        next_sample = n_samples;
        end = k;
        stopped_early = true;
        break;
      }
      write_step(k);
      if (k % every == 0) {
        try {
          write_sample(k / every);
        } catch (const std::invalid_argument&) {  // the kernel rejected a non-finite pose
          fail(RolloutFailure::non_finite_state, k);
          break;
        }
        next_sample = k / every + 1;
      }
      if constexpr (!kArmOnly) {
        if (!status.touched && touches_robot(d, is_robot_geom_, ix.box_geom)) status.touched = true;
        if (!status.touched && k >= sp.stop_if_untouched_at) {
          end = k;
          stopped_early = true;
          break;
        }
      }
      const bool inside = k < traj_steps;
      const double* q_d = tr.q_at(inside ? k : traj_steps - 1);
      const double* dq_d = inside ? tr.dq_at(k) : zero_velocity.data();
      guarded([&] {
        apply_joint_impedance(m, d, ix, opt.gains, q_d, dq_d);
        for (int a : ix.finger_actuator) d.ctrl[a] = finger_target;
        mj_step2(step_model, &d);
      });
      if (RolloutFailure f = check_step(m, d); f != RolloutFailure::none) {
        fail(f, k);
        break;
      }
      if constexpr (!kArmOnly) {
        if (opt.stop_force > 0 &&
            robot_contact_force(m, d, is_robot_geom_, ix.box_geom) > opt.stop_force) {
          force_stop = true;
        }
      }
    }
    if (status.valid() && !stopped_early) {
      // The state after the last step: positions, kinematics and contacts.
      if constexpr (kArmOnly) set_box(ix, d, kParkedBox);
      guarded([&] { mj_fwdPosition(&m, &d); });
      if (RolloutFailure f = check_step(m, d); f != RolloutFailure::none) fail(f, horizon);
      if (status.valid()) write_step(horizon);
      if constexpr (!kArmOnly) {
        if (touches_robot(d, is_robot_geom_, ix.box_geom)) status.touched = true;
      }
    }
    if (status.valid() && !stopped_early && horizon % every == 0 &&
        next_sample * every == horizon) {
      try {
        write_sample(horizon / every);
        next_sample = horizon / every + 1;
      } catch (const std::invalid_argument&) {
        fail(RolloutFailure::non_finite_state, horizon);
      }
    }
    status.end_step = static_cast<std::uint32_t>(status.valid() ? end : status.failed_step);
    if (!status.valid()) {
      for (std::size_t s = next_sample; s < n_samples; ++s) write_nan_sample(s);
      if constexpr (kArmOnly) {
        if (n_steps > 0) {
          const std::size_t k0 = std::max<std::size_t>(status.failed_step, sp.start_step);
          std::fill(
              out.step_state.begin() + static_cast<long>((b * n_steps + k0) * kRobotStateSize),
              out.step_state.begin() + static_cast<long>((b + 1) * n_steps * kRobotStateSize),
              kNaN);
        }
      }
    }

    double* fr = out.final_robot.data() + b * kRobotStateSize;
    if (status.valid()) {
      flatten(get_robot_state(ix, d), fr);
      if constexpr (kArmOnly) {
        hand_side_primitives(d, {out.final_primitive.data() + b * n_prims, n_prims});
      } else {
        const double* q = d.qpos + ix.box_qpos;
        std::copy(q, q + kPoseSize, out.final_box_pose.data() + b * kPoseSize);
      }
    } else {
      std::fill_n(fr, kRobotStateSize, kNaN);
      if constexpr (kArmOnly) {
        std::fill_n(out.final_primitive.data() + b * n_prims, n_prims, nan_primitive());
      } else {
        std::fill_n(out.final_box_pose.data() + b * kPoseSize, kPoseSize, kNaN);
      }
    }
    out.status[b] = status;
  });
}

}  // namespace tbe
