#include "tbe/engine/mujoco/scene_object.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/guard.hpp"

namespace tbe {
namespace {

using Vec3 = std::array<double, 3>;

std::string shown(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

std::string name_of(const mjModel& m, mjtObj type, int id) {
  const char* n = mj_id2name(&m, type, id);
  return n ? n : "";
}

// "'name'" or "#id" for messages.
std::string called(const mjModel& m, mjtObj type, int id) {
  std::string out = name_of(m, type, id);
  if (out.empty()) return std::string("#").append(std::to_string(id));
  return out.insert(0, 1, '\'').append(1, '\'');
}

bool is_collision_geom(const mjModel& m, int g) {
  return m.geom_contype[g] != 0 || m.geom_conaffinity[g] != 0;
}

// Row-major rotation of a unit quaternion (w x y z): local -> parent.
std::array<double, 9> rotation(const std::array<double, 4>& q) {
  mjtNum quat[4] = {q[0], q[1], q[2], q[3]};
  mjtNum r[9];
  mju_quat2Mat(r, quat);
  std::array<double, 9> out{};
  std::copy(r, r + 9, out.begin());
  return out;
}

// R^T v.
Vec3 to_local(const std::array<double, 9>& r, const Vec3& v) {
  return {r[0] * v[0] + r[3] * v[1] + r[6] * v[2], r[1] * v[0] + r[4] * v[1] + r[7] * v[2],
          r[2] * v[0] + r[5] * v[1] + r[8] * v[2]};
}

double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// max over the geom's points x (geom frame) of u . x.
double support(const kernels::ObjectGeom& g, const Vec3& u) {
  const auto& s = g.size;
  switch (g.type) {
    case kernels::ShapeType::box:
      return std::abs(u[0]) * s[0] + std::abs(u[1]) * s[1] + std::abs(u[2]) * s[2];
    case kernels::ShapeType::sphere:
      return s[0] * std::sqrt(dot(u, u));
    case kernels::ShapeType::capsule:
      return s[0] * std::sqrt(dot(u, u)) + s[1] * std::abs(u[2]);
    case kernels::ShapeType::cylinder:
      return s[0] * std::hypot(u[0], u[1]) + s[1] * std::abs(u[2]);
    case kernels::ShapeType::ellipsoid:
      return std::sqrt((s[0] * u[0]) * (s[0] * u[0]) + (s[1] * u[1]) * (s[1] * u[1]) +
                       (s[2] * u[2]) * (s[2] * u[2]));
    case kernels::ShapeType::convex: {
      double best = -std::numeric_limits<double>::infinity();
      for (std::size_t v = 0; v + 2 < g.vertices.size(); v += 3) {
        best = std::max(best,
                        u[0] * g.vertices[v] + u[1] * g.vertices[v + 1] + u[2] * g.vertices[v + 2]);
      }
      return best;
    }
  }
  return 0;
}

// min over the geom's points (parent frame, the geom at pos with rotation r) of n . x.
double lowest_along(const kernels::ObjectGeom& g, const std::array<double, 9>& r, const Vec3& pos,
                    const Vec3& n) {
  const Vec3 u = to_local(r, n);
  return dot(n, pos) - support(g, {-u[0], -u[1], -u[2]});
}

kernels::ObjectGeom geom_of(const mjModel& m, int g, const std::string& where) {
  kernels::ObjectGeom out;
  switch (m.geom_type[g]) {
    case mjGEOM_BOX:
      out.type = kernels::ShapeType::box;
      break;
    case mjGEOM_SPHERE:
      out.type = kernels::ShapeType::sphere;
      break;
    case mjGEOM_CAPSULE:
      out.type = kernels::ShapeType::capsule;
      break;
    case mjGEOM_CYLINDER:
      out.type = kernels::ShapeType::cylinder;
      break;
    case mjGEOM_ELLIPSOID:
      out.type = kernels::ShapeType::ellipsoid;
      break;
    case mjGEOM_MESH: {
      out.type = kernels::ShapeType::convex;
      const int mesh = m.geom_dataid[g];
      const int n = mesh >= 0 ? m.mesh_vertnum[mesh] : 0;
      if (n < 4) {
        throw SceneError(where + " is a mesh of " + std::to_string(n) +
                         " points; a mesh needs at least 4 (not in one plane)");
      }
      const float* v = m.mesh_vert + 3 * static_cast<std::size_t>(m.mesh_vertadr[mesh]);
      out.vertices.assign(v, v + 3 * static_cast<std::size_t>(n));
      break;
    }
    case mjGEOM_PLANE:
      throw SceneError(where + " is a plane; an object's geoms must have a volume");
    case mjGEOM_HFIELD:
      throw SceneError(where + " is a height field; an object's geoms must have a volume");
    default:
      throw SceneError(where + " has a geom type tbe does not know");
  }
  for (int k = 0; k < 3; ++k) {
    out.size[static_cast<std::size_t>(k)] = m.geom_size[3 * g + k];
    out.pos[static_cast<std::size_t>(k)] = m.geom_pos[3 * g + k];
  }
  for (int k = 0; k < 4; ++k) out.quat[static_cast<std::size_t>(k)] = m.geom_quat[4 * g + k];
  return out;
}

// The body on a free joint the selection names, else the scene's only one.
int object_body(const mjModel& m, const std::string& scene, const ObjectSelection& sel) {
  std::vector<int> free;
  for (int j = 0; j < m.njnt; ++j) {
    if (m.jnt_type[j] == mjJNT_FREE) free.push_back(m.jnt_bodyid[j]);
  }
  if (!sel.body.empty()) {
    const int b = mj_name2id(&m, mjOBJ_BODY, sel.body.c_str());
    if (b < 0) throw SceneError(scene + ": object.body '" + sel.body + "' is not a body of it");
    if (std::find(free.begin(), free.end(), b) == free.end()) {
      throw SceneError(scene + ": object.body '" + sel.body + "' is not on a free joint");
    }
    return b;
  }
  if (free.empty()) {
    throw SceneError(scene + ": no body on a free joint (the object tbe localises is one)");
  }
  if (free.size() > 1) {
    std::string names;
    for (int b : free) names += (names.empty() ? "" : ", ") + called(m, mjOBJ_BODY, b);
    throw SceneError(scene + ": " + std::to_string(free.size()) + " bodies on free joints (" +
                     names + "); name the object with the config's object: {body: NAME}");
  }
  return free.front();
}

}  // namespace

SceneObject read_scene_object(const mjModel& m, const std::string& scene,
                              const ObjectSelection& sel, int base_body, int home_key) {
  SceneObject o;
  o.body = object_body(m, scene, sel);
  o.body_name = name_of(m, mjOBJ_BODY, o.body);
  const std::string who = scene + ": object " + called(m, mjOBJ_BODY, o.body);
  if (m.body_jntnum[o.body] != 1) throw SceneError(who + " must have its free joint only");
  o.joint = m.body_jntadr[o.body];
  o.qpos = m.jnt_qposadr[o.joint];
  o.dof = m.jnt_dofadr[o.joint];

  std::vector<kernels::ObjectGeom> geoms;
  o.is_geom.assign(static_cast<std::size_t>(m.ngeom), 0);
  for (int g = 0; g < m.ngeom; ++g) {
    if (m.geom_bodyid[g] != o.body || !is_collision_geom(m, g)) continue;
    geoms.push_back(geom_of(m, g, who + ": geom " + called(m, mjOBJ_GEOM, g)));
    o.geoms.push_back(g);
    o.is_geom[static_cast<std::size_t>(g)] = 1;
    o.geom_names.push_back(name_of(m, mjOBJ_GEOM, g));
  }
  if (geoms.empty()) throw SceneError(who + " has no collision geom");
  try {
    o.shape = std::make_shared<const kernels::ObjectShape>(geoms);
  } catch (const std::invalid_argument& e) {
    throw SceneError(who + ": " + e.what());
  }

  const ObjectBound bound = object_bound(*o.shape);
  o.bound_centre = bound.centre;
  o.bound_half = bound.half;

  // The nominal pose and the world at it.
  const mjtNum* q0 =
      home_key >= 0 ? m.key_qpos + static_cast<std::size_t>(home_key) * m.nq : m.qpos0;
  const mjtNum* q = q0 + o.qpos;
  const double qn = std::sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]);
  if (!(qn > 0)) throw SceneError(who + ": its nominal orientation is a zero quaternion");
  o.nominal = {{q[0], q[1], q[2]}, {q[3] / qn, q[4] / qn, q[5] / qn, q[6] / qn}};
  const DataPtr d = make_data(m, "read_scene_object");
  std::copy_n(q0, m.nq, d->qpos);
  const mjModel* mp = &m;
  mjData* dp = d.get();
  guarded([mp, dp] { mj_kinematics(mp, dp); });

  const auto body_r = rotation(o.nominal.quat);
  if (std::hypot(body_r[0], body_r[3]) < 1e-6) {
    throw SceneError(who +
                     ": its body x axis is vertical at the nominal pose, so its yaw is "
                     "undefined; turn the geoms in the body instead");
  }

  // The object's lowest point above the plane geom g (negative: below it).
  const auto gap_to = [&](int g) {
    const mjtNum* xr = d->geom_xmat + 9 * g;
    const Vec3 n{xr[2], xr[5], xr[8]};  // the plane's normal: its local z
    double low = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < geoms.size(); ++i) {
      const int og = o.geoms[i];
      std::array<double, 9> r{};
      std::copy(d->geom_xmat + 9 * og, d->geom_xmat + 9 * og + 9, r.begin());
      const Vec3 c{d->geom_xpos[3 * og], d->geom_xpos[3 * og + 1], d->geom_xpos[3 * og + 2]};
      low = std::min(low, lowest_along(geoms[i], r, c, n));
    }
    const Vec3 p{d->geom_xpos[3 * g], d->geom_xpos[3 * g + 1], d->geom_xpos[3 * g + 2]};
    return low - dot(n, p);
  };
  const auto mm = [](double gap) { return shown(1000 * std::abs(gap)) + " mm"; };
  if (!sel.support.empty()) {
    const int g = mj_name2id(&m, mjOBJ_GEOM, sel.support.c_str());
    if (g < 0) throw SceneError(scene + ": object.support '" + sel.support + "' is not a geom");
    if (m.geom_type[g] != mjGEOM_PLANE) {
      throw SceneError(scene + ": object.support '" + sel.support + "' is not a plane");
    }
    const double gap = gap_to(g);
    if (!(std::abs(gap) <= kRestingTolerance)) {
      throw SceneError(who + " does not rest on its support '" + sel.support +
                       "' at the nominal pose (its lowest point is " + mm(gap) +
                       (gap > 0 ? " above" : " below") + " it)");
    }
    o.support_geom = g;
  } else {
    int nearest = -1;
    double nearest_gap = 0;
    for (int g = 0; g < m.ngeom; ++g) {
      if (m.geom_type[g] != mjGEOM_PLANE || m.geom_bodyid[g] == o.body) continue;
      const double gap = gap_to(g);
      if (nearest < 0 || std::abs(gap) < std::abs(nearest_gap)) {
        nearest = g;
        nearest_gap = gap;
      }
    }
    if (nearest < 0) throw SceneError(scene + ": no plane geom for the object to rest on");
    if (!(std::abs(nearest_gap) <= kRestingTolerance)) {
      throw SceneError(who + " does not rest on a plane at the nominal pose (its lowest point is " +
                       mm(nearest_gap) + (nearest_gap > 0 ? " above" : " below") +
                       " the nearest, " + called(m, mjOBJ_GEOM, nearest) + ")");
    }
    o.support_geom = nearest;
  }
  o.support_name = name_of(m, mjOBJ_GEOM, o.support_geom);
  if (!(d->geom_xmat[9 * o.support_geom + 8] > 1 - 1e-9)) {
    throw SceneError(scene + ": the object's support " + called(m, mjOBJ_GEOM, o.support_geom) +
                     " is not horizontal (tbe's belief is planar: x, y and yaw on it)");
  }

  const double* base = d->xpos + 3 * base_body;
  const double reach = std::hypot(o.nominal.pos[0] - base[0], o.nominal.pos[1] - base[1]);
  if (!(reach <= kArmReach)) {
    throw SceneError(who + " at (" + shown(o.nominal.pos[0]) + ", " + shown(o.nominal.pos[1]) +
                     ") is " + shown(reach) + " m from the robot's base, beyond the arm's reach (" +
                     shown(kArmReach) + " m)");
  }
  return o;
}

ObjectBound object_bound(const kernels::ObjectShape& shape) {
  ObjectBound out;
  if (shape.single_centred_box()) {  // exactly the box's half sizes
    out.half = shape.box_half_size();
    return out;
  }
  const auto geoms = shape.geoms();
  Vec3 lo{}, hi{};
  for (std::size_t i = 0; i < geoms.size(); ++i) {
    const auto r = rotation(geoms[i].quat);
    for (std::size_t k = 0; k < 3; ++k) {
      Vec3 e{};
      e[k] = 1;
      const double up = geoms[i].pos[k] + support(geoms[i], to_local(r, e));
      const double down = lowest_along(geoms[i], r, geoms[i].pos, e);
      lo[k] = i == 0 ? down : std::min(lo[k], down);
      hi[k] = i == 0 ? up : std::max(hi[k], up);
    }
  }
  for (std::size_t k = 0; k < 3; ++k) {
    out.centre[k] = 0.5 * (lo[k] + hi[k]);
    out.half[k] = 0.5 * (hi[k] - lo[k]);
  }
  return out;
}

bool object_contains(const SceneObject& object, const std::array<double, 3>& p) {
  const auto geoms = object.shape->geoms();
  std::size_t hull = 0;
  for (const kernels::ObjectGeom& g : geoms) {
    const auto r = rotation(g.quat);
    const Vec3 x = to_local(r, {p[0] - g.pos[0], p[1] - g.pos[1], p[2] - g.pos[2]});
    const auto& s = g.size;
    bool in = false;
    switch (g.type) {
      case kernels::ShapeType::box:
        in = std::abs(x[0]) <= s[0] && std::abs(x[1]) <= s[1] && std::abs(x[2]) <= s[2];
        break;
      case kernels::ShapeType::sphere:
        in = dot(x, x) <= s[0] * s[0];
        break;
      case kernels::ShapeType::capsule: {
        const double z = std::abs(x[2]) - std::min(std::abs(x[2]), s[1]);
        in = x[0] * x[0] + x[1] * x[1] + z * z <= s[0] * s[0];
        break;
      }
      case kernels::ShapeType::cylinder:
        in = std::abs(x[2]) <= s[1] && x[0] * x[0] + x[1] * x[1] <= s[0] * s[0];
        break;
      case kernels::ShapeType::ellipsoid:
        in = (x[0] / s[0]) * (x[0] / s[0]) + (x[1] / s[1]) * (x[1] / s[1]) +
                 (x[2] / s[2]) * (x[2] / s[2]) <=
             1.0;
        break;
      case kernels::ShapeType::convex: {
        const auto& planes = object.shape->hulls()[hull++].planes;
        in = true;
        for (std::size_t f = 0; f + 3 < planes.size() && in; f += 4) {
          in = planes[f] * x[0] + planes[f + 1] * x[1] + planes[f + 2] * x[2] <= planes[f + 3];
        }
        break;
      }
    }
    if (in) return true;
  }
  return false;
}

}  // namespace tbe
