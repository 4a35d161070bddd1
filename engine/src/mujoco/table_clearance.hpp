// How far the robot is above the table (the object's support plane): the bound that lets a caller
// skip MuJoCo's collision test where no robot geom can reach the table (tbe::first_table_contact,
// the arm-only rollouts).
#pragma once

#include <mujoco/mujoco.h>

#include "tbe/engine/mujoco/scene.hpp"

namespace tbe::detail {

// m above the table's top within which MuJoCo's own contact test runs although the bound says
// clear (a margin for geom margins and the motion within one step).
inline constexpr double kTableNear = 0.01;

struct TableClearance {
  double gap = 0;             // m: lowest robot geom point (links not welded to the world) - top
  bool axis_aligned = false;  // the table is a box or plane with a vertical normal: every table
                              // point lies at or below the top, so gap > 0 means no contact
};

// For the kinematics in d (geom_xpos, geom_xmat current). The table is ix.object.support_geom.
TableClearance table_clearance(const mjModel& m, const PandaIndex& ix, const mjData& d);

}  // namespace tbe::detail
