#include "mujoco/table_clearance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tbe::detail {
namespace {

// Lowest world z of a geom from its current pose (geom_xpos, geom_xmat); row 2 of xmat holds the
// world z components of the geom's local axes.
double lowest_z(const mjModel& m, const mjData& d, int g) {
  const double z = d.geom_xpos[3 * g + 2];
  const mjtNum* r = d.geom_xmat + 9 * g;
  const mjtNum* s = m.geom_size + 3 * g;
  switch (m.geom_type[g]) {
    case mjGEOM_SPHERE:
      return z - s[0];
    case mjGEOM_CAPSULE:
      return z - std::abs(r[8]) * s[1] - s[0];
    case mjGEOM_CYLINDER:
      return z - std::abs(r[8]) * s[1] - s[0] * std::sqrt(std::max(0.0, 1 - r[8] * r[8]));
    case mjGEOM_BOX:
      return z - std::abs(r[6]) * s[0] - std::abs(r[7]) * s[1] - std::abs(r[8]) * s[2];
    default:
      return z - m.geom_rbound[g];
  }
}

// Highest world z of the table geom (a box, or a plane whose top is its origin).
double table_top(const mjModel& m, const mjData& d, int g) {
  const double z = d.geom_xpos[3 * g + 2];
  const mjtNum* r = d.geom_xmat + 9 * g;
  const mjtNum* s = m.geom_size + 3 * g;
  if (m.geom_type[g] == mjGEOM_BOX) {
    return z + std::abs(r[6]) * s[0] + std::abs(r[7]) * s[1] + std::abs(r[8]) * s[2];
  }
  if (m.geom_type[g] == mjGEOM_PLANE) return z;
  return z + m.geom_rbound[g];
}

}  // namespace

TableClearance table_clearance(const mjModel& m, const PandaIndex& ix, const mjData& d) {
  const int table = ix.object.support_geom;
  double lowest = std::numeric_limits<double>::infinity();
  for (int g : ix.robot_geoms) {
    if (m.body_weldid[m.geom_bodyid[g]] == 0) continue;  // welded to the world (link0)
    lowest = std::min(lowest, lowest_z(m, d, g));
  }
  const int type = m.geom_type[table];
  TableClearance c;
  c.gap = lowest - table_top(m, d, table);
  c.axis_aligned = (type == mjGEOM_BOX || type == mjGEOM_PLANE) &&
                   std::abs(d.geom_xmat[9 * table + 8]) > 1 - 1e-12;
  return c;
}

}  // namespace tbe::detail
