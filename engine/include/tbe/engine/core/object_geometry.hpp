// The horizontal and vertical geometry of a rigid object (a kernels::ObjectShape: a union of
// convex geoms in its body frame) at a pose of its body frame, as the grasp (task/grasp.hpp),
// the pictures and the Python bindings read it (issue 34):
// - its footprint on the table plane: the convex hull of the union's projection onto the world
//   xy plane, a polygon. Exact for the polytopes (box, convex mesh: their vertices projected);
//   a curved geom (sphere, capsule, cylinder, ellipsoid) contributes kFootprintSamples points
//   evenly spread on each circle or ellipse whose projection bounds its own (a sphere's or a
//   capsule end's horizontal great circle, a cylinder's rims, an ellipsoid's outline), so its
//   part of the outline is an inscribed polygon within r (1 - cos(pi / kFootprintSamples)) =
//   1.2e-3 r of the true outline, r its radius (an ellipsoid's largest semi-axis);
// - its horizontal support and width in a direction: exact for every geom type;
// - its narrowest horizontal width and the direction across it: exact for polytopes (the
//   minimum lies across a hull edge's normal), to 1e-9 rad for curved geoms (a golden-section
//   refinement of the exact width);
// - its vertical extent (lowest and highest point): exact.
// Sizes and frames are MuJoCo's (kernels/object_distance.hpp).
#pragma once

#include <array>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace tbe {

using Point2 = std::array<double, 2>;  // m, world x y

// The support points each curved geom adds to the footprint.
inline constexpr int kFootprintSamples = 64;

// max over the object's points p of u . (p_x, p_y): the support function of the footprint in
// direction u (any length; the value scales with it). Exact.
double horizontal_support(const kernels::ObjectShape& shape, const Pose& pose, const Point2& u);

// The footprint's width across the unit direction u: support(u) + support(-u). Exact.
double horizontal_width(const kernels::ObjectShape& shape, const Pose& pose, const Point2& u);

// The footprint: a convex polygon in the world xy plane, vertices counter-clockwise, no three
// collinear (at least one vertex; fewer than three only for a degenerate outline).
std::vector<Point2> footprint(const kernels::ObjectShape& shape, const Pose& pose);

// The footprint in the body's planar frame, for a log and its 2D pictures: at orientation `quat`
// turned about the vertical to yaw_of 0, relative to the body origin. A pose whose orientation
// is `quat` turned about the vertical, at (x, y) and yaw_of = yaw, has the footprint
// R(yaw) F + (x, y).
std::vector<Point2> planar_footprint(const kernels::ObjectShape& shape,
                                     const std::array<double, 4>& quat);

// The narrowest horizontal width and the unit direction across it (the direction a grasp
// closes in), its angle in [0, pi). `round`: the width is the same in every direction (within
// 1e-9 m: a sphere, a standing cylinder or capsule, concentric ones); the direction is then the
// pose's y axis turned into the plane, (-sin yaw, cos yaw), yaw = yaw_of(pose.quat), as for a
// box, whose narrowest width is across its y axis when its half size 0 is the larger. Equal
// narrowest widths (within 1e-12 m: a square) go to the direction turned least counter-clockwise
// from the pose's x axis, so that the choice turns with the body.
struct NarrowestWidth {
  double width = 0;        // m
  Point2 direction{0, 1};  // unit
  bool round = false;
};
NarrowestWidth narrowest_width(const kernels::ObjectShape& shape, const Pose& pose);

// The lowest and highest world z of the object. Exact.
struct VerticalExtent {
  double lowest = 0;   // m
  double highest = 0;  // m
};
VerticalExtent vertical_extent(const kernels::ObjectShape& shape, const Pose& pose);

// The turn about the vertical that takes orientation `from` to `to` (unit quaternions w x y z):
// `to` = R_z(yaw) `from`, yaw in (-pi, pi]. `planar`: `to` is such a turn of `from` (the rest of
// the relative rotation within 1e-9); the footprint at `to` is then the one at `from` turned by
// yaw about the body origin. Robust where yaw_of is not (a body x axis near the vertical).
struct PlanarTurn {
  double yaw = 0;  // rad
  bool planar = true;
};
PlanarTurn planar_turn(const std::array<double, 4>& from, const std::array<double, 4>& to);

// The convex polygon `poly` (counter-clockwise, as footprint gives it): its support in
// direction u, and the distance from p to it (0 inside or on its outline).
double polygon_support(const std::vector<Point2>& poly, const Point2& u);
double polygon_distance(const std::vector<Point2>& poly, const Point2& p);

}  // namespace tbe
