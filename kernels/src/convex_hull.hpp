// The convex hull of a point set (baseline code only; used by ObjectShape).
#pragma once

#include <optional>
#include <span>
#include <string>

#include "tbe/kernels/object_distance.hpp"

namespace tbe::kernels::detail {

/// The hull of points (3 V doubles), incremental: a first tetrahedron of extreme points, then
/// the points farthest from it first; a point more than 1e-10 times the points' extent outside
/// some face replaces every face it sees by a fan to the horizon. The result lists only the hull's
/// vertices, triangles counter-clockwise seen from outside, and one unit outward plane per
/// triangle. On failure (fewer than 4 points, all collinear or coplanar) returns nothing and sets
/// why.
std::optional<ObjectShape::Hull> convex_hull(std::span<const double> points, std::string& why);

}  // namespace tbe::kernels::detail
