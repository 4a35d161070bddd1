#include "tbe/engine/task/grasp.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "tbe/engine/core/angles.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/object_geometry.hpp"

namespace tbe {
namespace {

double yaw_error_mod_pi(double a, double b) {
  return wrap_half_turn(a - b);
}

// grasp_succeeds_on on inputs already checked.
bool succeeds_on(const Pose& est, const Pose& p, const std::array<double, 3>& half,
                 const GraspConfig& g);

// The weighted mean pose of the particles within 3 cm and 0.3 rad of particle c: `error(i)` is
// particle i's yaw error (rad) from c, `turned(mean error)` the mean's orientation.
template <class YawError, class Turned>
Pose neighbourhood_mean(const Belief& b, std::span<const double> w, std::size_t c,
                        const YawError& error, const Turned& turned) {
  double sw = 0, mx = 0, my = 0, mz = 0, dyaw = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const double dx = b.x[i] - b.x[c], dy = b.y[i] - b.y[c];
    const double e = error(i);
    if (dx * dx + dy * dy > 0.03 * 0.03 || std::abs(e) > 0.3) continue;
    sw += w[i];
    mx += w[i] * b.x[i];
    my += w[i] * b.y[i];
    mz += w[i] * b.z[i];
    dyaw += w[i] * e;
  }
  if (!(sw > 0)) return b.pose(c);  // a zero-weight neighbourhood: the particle itself
  return {{mx / sw, my / sw, mz / sw}, turned(dyaw / sw)};
}

// The box's: yaw modulo pi, the mean's yaw about the identity.
Pose local_mean(const Belief& b, std::span<const double> w, std::size_t c) {
  const double yaw0 = b.yaw(c);
  return neighbourhood_mean(
      b, w, c, [&](std::size_t i) { return yaw_error_mod_pi(b.yaw(i), yaw0); },
      [&](double mean) { return with_yaw(yaw0 + mean); });
}

double success_share(const Belief& b, std::span<const double> w, const Pose& est,
                     const std::array<double, 3>& half, const GraspConfig& g) {
  double p = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (succeeds_on(est, b.pose(i), half, g)) p += w[i];
  }
  return std::clamp(p, 0.0, 1.0);
}

// grasp_estimate, its inputs checked as `fn`'s.
GraspEstimate estimate(const Belief& b, const std::array<double, 3>& half, const GraspConfig& g,
                       const std::string& fn) {
  if (b.size() == 0) throw InputError(fn + ": the belief is empty");
  validate(b, fn + ": belief");
  validate_half_size(half, fn + ": half_size");
  const auto w = b.weights();
  // At most kMaxCentres centres, evenly spread over the particle indices.
  constexpr std::size_t kMaxCentres = 200;
  const std::size_t stride = (b.size() + kMaxCentres - 1) / kMaxCentres;
  GraspEstimate best{local_mean(b, w, 0), -1.0};
  for (std::size_t c = 0; c < b.size(); c += stride) {
    const Pose est = local_mean(b, w, c);
    const double p = success_share(b, w, est, half, g);
    if (p > best.probability) best = {est, p};  // ties: the lower index
  }
  return best;
}

bool succeeds_on(const Pose& est, const Pose& p, const std::array<double, 3>& half,
                 const GraspConfig& g) {
  const double ye = yaw_of(est.quat);
  const double d = yaw_error_mod_pi(yaw_of(p.quat), ye);
  if (std::abs(d) > g.yaw_tolerance) return false;
  // The grasp frame: x along the estimate's long side, y the closing direction, origin at the
  // grasp point. Into the frame of the particle's box (rotated by d about its centre, which
  // lies at (u, v) in the grasp frame):
  const double dx = est.pos[0] - p.pos[0], dy = est.pos[1] - p.pos[1];
  const double pb = yaw_of(p.quat);
  const double cb = std::cos(pb), sb = std::sin(pb);
  const std::array<double, 2> centre{cb * dx + sb * dy, -sb * dx + cb * dy};
  const double cd = std::cos(d), sd = std::sin(d);
  const std::array<double, 2> across{sd, cd};  // the closing direction, in the box's frame
  const double L = half[0], W = half[1];
  // The fingers' axes sit finger_radius outside the open pads, either side of the grasp point.
  const double reach = 0.5 * g.open_width + g.finger_radius;
  for (const double side : {-1.0, 1.0}) {
    const double fx = centre[0] + side * reach * across[0];
    const double fy = centre[1] + side * reach * across[1];
    const double ox = std::max(std::abs(fx) - L, 0.0), oy = std::max(std::abs(fy) - W, 0.0);
    // Inside the outline the finger lands on the box; outside, its distance to the outline.
    if ((ox == 0 && oy == 0) || std::hypot(ox, oy) < g.finger_radius + g.lateral_margin) {
      return false;
    }
  }
  // Where the closing line crosses the long sides y = +-W (parallel to them: never): between
  // the fingers (the box lies between them, not beside both), end_margin inside the ends.
  if (std::abs(across[1]) < 1e-9) return false;
  for (const double side : {-W, W}) {
    const double t = (side - centre[1]) / across[1];  // m from the grasp point
    if (std::abs(t) >= reach || std::abs(centre[0] + t * across[0]) > L - g.end_margin) {
      return false;
    }
  }
  return true;
}

// ---- Any rigid object (issue 34). ----

// The object's footprint at one orientation, its body origin at the plane's origin: the
// particles whose orientation is a turn of this one about the vertical share it, turned.
struct Outline {
  std::array<double, 4> quat{};
  std::vector<Point2> poly;
  Point2 across{};  // the closing direction: across the narrowest width
  Point2 along{};   // the long axis: across turned a quarter turn
  Point2 centre{};  // the grasp point: the centre of the extent across and along
  bool round = false;
  bool half_turn = false;             // the footprint looks the same turned by pi about the origin
  double radius = 0;                  // m, the farthest vertex from the centre
  double lo_along = 0, hi_along = 0;  // m, the footprint's extent along the long axis
  bool pivots = false;                // a curved geom: the fingers hold it at a point each
  double lowest = 0, highest = 0;     // m, z relative to the body origin
};

Outline outline_at(const kernels::ObjectShape& shape, const std::array<double, 4>& quat) {
  Outline o;
  o.quat = quat;
  const Pose at{{0, 0, 0}, quat};
  o.poly = footprint(shape, at);
  const NarrowestWidth n = narrowest_width(shape, at);
  o.across = n.direction;
  o.along = {-n.direction[1], n.direction[0]};
  o.round = n.round;
  const auto mid = [&](const Point2& u) {
    return 0.5 * (horizontal_support(shape, at, u) - horizontal_support(shape, at, {-u[0], -u[1]}));
  };
  const double ca = mid(o.across), cm = mid(o.along);
  o.centre = {ca * o.across[0] + cm * o.along[0], ca * o.across[1] + cm * o.along[1]};
  o.half_turn = std::all_of(o.poly.begin(), o.poly.end(), [&](const Point2& v) {
    return polygon_distance(o.poly, {-v[0], -v[1]}) <= 1e-9;
  });
  o.pivots = std::any_of(shape.geoms().begin(), shape.geoms().end(), [](const auto& geom) {
    return geom.type != kernels::ShapeType::box && geom.type != kernels::ShapeType::convex;
  });
  for (const Point2& q : o.poly) {
    o.radius = std::max(o.radius, std::hypot(q[0] - o.centre[0], q[1] - o.centre[1]));
  }
  o.lo_along = -polygon_support(o.poly, {-o.along[0], -o.along[1]});
  o.hi_along = polygon_support(o.poly, o.along);
  const VerticalExtent v = vertical_extent(shape, at);
  o.lowest = v.lowest;
  o.highest = v.highest;
  return o;
}

Point2 turned(double yaw, const Point2& v) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {c * v[0] - s * v[1], s * v[0] + c * v[1]};
}

// The grasp planned on an estimate whose orientation is `o`'s turned by `yaw`: the closing line
// (a point and a unit direction, world xy) and the tcp height.
struct Line {
  Point2 point{};
  Point2 dir{};
  double z = 0;
};

Line grasp_line(const Outline& o, double yaw, const Pose& est, const GraspConfig& g) {
  const Point2 c = turned(yaw, o.centre);
  const double middle = est.pos[2] + 0.5 * (o.lowest + o.highest);
  const double floor = est.pos[2] + o.lowest + g.finger_depth + g.support_clearance;
  const double under_hand = est.pos[2] + o.highest + g.support_clearance - g.hand_height;
  return {{est.pos[0] + c[0], est.pos[1] + c[1]},
          turned(yaw, o.across),
          std::max({middle + g.grasp_height, floor, under_hand})};
}

double dot2(const Point2& a, const Point2& b) {
  return a[0] * b[0] + a[1] * b[1];
}

// Whether the grasp along `line` succeeds on a particle at `p` whose orientation is `o`'s turned
// by `yaw`: the checks of grasp.hpp in the frame of `o`'s footprint.
bool line_succeeds_on(const Line& line, const Outline& o, double yaw, const Pose& p,
                      const GraspConfig& g) {
  const Point2 c = turned(-yaw, {line.point[0] - p.pos[0], line.point[1] - p.pos[1]});
  const Point2 a = turned(-yaw, line.dir);
  if (!o.round) {
    const double d = std::atan2(o.across[0] * a[1] - o.across[1] * a[0], dot2(o.across, a));
    if (std::abs(wrap_half_turn(d)) > g.yaw_tolerance) return false;
  }
  // The line's offset from the footprint's centre: the pivot, and a line that misses it.
  const double offset = std::abs(-a[1] * (c[0] - o.centre[0]) + a[0] * (c[1] - o.centre[1]));
  if (o.pivots && offset > g.pivot_offset) return false;
  if (offset > o.radius) return false;
  const double reach = 0.5 * g.open_width + g.finger_radius;
  const double clear = g.finger_radius + g.lateral_margin;
  for (const double side : {-1.0, 1.0}) {
    const Point2 f{c[0] + side * reach * a[0], c[1] + side * reach * a[1]};
    // Farther from the centre than every vertex by `clear`: clear of the footprint.
    if (std::hypot(f[0] - o.centre[0], f[1] - o.centre[1]) > o.radius + clear + 1e-12) continue;
    const double d = polygon_distance(o.poly, f);
    if (d == 0 || d < clear) return false;
  }
  // Where the line c + t a lies in the footprint (each edge's half-plane, Cyrus-Beck).
  double t0 = -std::numeric_limits<double>::infinity(), t1 = -t0;
  const std::size_t n = o.poly.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Point2& u = o.poly[i];
    const Point2& v = o.poly[(i + 1) % n];
    const Point2 normal{v[1] - u[1], u[0] - v[0]};  // outward, counter-clockwise polygon
    const double off = dot2(normal, {c[0] - u[0], c[1] - u[1]}), rate = dot2(normal, a);
    if (rate == 0) {
      if (off > 0) return false;
    } else if (rate > 0) {
      t1 = std::min(t1, -off / rate);
    } else {
      t0 = std::max(t0, -off / rate);
    }
  }
  if (!(t0 <= t1) || std::abs(t0) >= reach || std::abs(t1) >= reach) return false;
  const Point2 m = o.round ? Point2{-a[1], a[0]} : o.along;
  const double lo = o.round ? -polygon_support(o.poly, {-m[0], -m[1]}) : o.lo_along;
  const double hi = o.round ? polygon_support(o.poly, m) : o.hi_along;
  for (const double t : {t0, t1}) {
    const double s = dot2(m, {c[0] + t * a[0], c[1] + t * a[1]});
    if (s < lo + g.end_margin || s > hi - g.end_margin) return false;
  }
  return true;
}

// Every particle's outline (shared by those whose orientations are turns of one another) and
// its turn from it.
struct ParticleOutlines {
  std::vector<Outline> outlines;
  std::vector<std::size_t> which;
  std::vector<double> yaw;
};

// The outline `p`'s orientation is a turn of (made if none is) and the turn.
std::pair<std::size_t, double> outline_of(std::vector<Outline>& outlines,
                                          const kernels::ObjectShape& shape,
                                          const std::array<double, 4>& quat) {
  for (std::size_t k = 0; k < outlines.size(); ++k) {
    const PlanarTurn t = planar_turn(outlines[k].quat, quat);
    if (t.planar) return {k, t.yaw};
  }
  outlines.push_back(outline_at(shape, quat));
  return {outlines.size() - 1, 0.0};
}

ParticleOutlines particle_outlines(const Belief& b, const kernels::ObjectShape& shape) {
  ParticleOutlines po;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const auto [k, yaw] = outline_of(po.outlines, shape, b.pose(i).quat);
    po.which.push_back(k);
    po.yaw.push_back(yaw);
  }
  return po;
}

// The object's local_mean: yaws relative to particle c's orientation (modulo pi where the
// footprint looks the same turned by pi), the mean turned from it.
Pose object_local_mean(const Belief& b, std::span<const double> w, std::size_t c, bool half_turn) {
  const std::array<double, 4> q = b.pose(c).quat;
  return neighbourhood_mean(
      b, w, c,
      [&](std::size_t i) {
        const double turn = planar_turn(q, b.pose(i).quat).yaw;
        return half_turn ? wrap_half_turn(turn) : turn;
      },
      [&](double mean) { return with_yaw(mean, q); });
}

// The box overloads' path: ObjectShape::single_centred_box with its long side along x. Its half
// sizes, or none.
std::optional<std::array<double, 3>> box_path(const kernels::ObjectShape& s) {
  if (!s.single_centred_box()) return std::nullopt;
  const auto h = s.box_half_size();
  if (!(h[0] >= h[1])) return std::nullopt;
  return h;
}

GraspEstimate object_estimate(const Belief& b, const kernels::ObjectShape& shape,
                              const GraspConfig& g, const std::string& fn) {
  if (const auto half = box_path(shape)) return estimate(b, *half, g, fn);
  if (b.size() == 0) throw InputError(fn + ": the belief is empty");
  validate(b, fn + ": belief");
  const auto w = b.weights();
  ParticleOutlines po = particle_outlines(b, shape);
  constexpr std::size_t kMaxCentres = 200;
  const std::size_t stride = (b.size() + kMaxCentres - 1) / kMaxCentres;
  const bool half_turn = po.outlines[0].half_turn;
  GraspEstimate best{object_local_mean(b, w, 0, half_turn), -1.0};
  for (std::size_t c = 0; c < b.size(); c += stride) {
    const Pose est = object_local_mean(b, w, c, half_turn);
    const auto [k, yaw] = outline_of(po.outlines, shape, est.quat);
    const Line line = grasp_line(po.outlines[k], yaw, est, g);
    double p = 0;
    for (std::size_t i = 0; i < b.size(); ++i) {
      if (line_succeeds_on(line, po.outlines[po.which[i]], po.yaw[i], b.pose(i), g)) p += w[i];
    }
    p = std::clamp(p, 0.0, 1.0);
    if (p > best.probability) best = {est, p};
  }
  return best;
}

}  // namespace

GraspEstimate grasp_estimate(const Belief& b, const std::array<double, 3>& half,
                             const GraspConfig& g) {
  return estimate(b, half, g, "grasp_estimate");
}

bool grasp_succeeds_on(const Pose& est, const Pose& p, const std::array<double, 3>& half,
                       const GraspConfig& g) {
  validate(est, "grasp_succeeds_on: estimate");
  validate(p, "grasp_succeeds_on: particle");
  validate_half_size(half, "grasp_succeeds_on: half_size");
  return succeeds_on(est, p, half, g);
}

double grasp_success_probability(const Belief& b, const std::array<double, 3>& half,
                                 const GraspConfig& g) {
  return estimate(b, half, g, "grasp_success_probability").probability;
}

GraspEstimate grasp_estimate(const Belief& b, const kernels::ObjectShape& object,
                             const GraspConfig& g) {
  return object_estimate(b, object, g, "grasp_estimate");
}

bool grasp_succeeds_on(const Pose& est, const Pose& p, const kernels::ObjectShape& object,
                       const GraspConfig& g) {
  validate(est, "grasp_succeeds_on: estimate");
  validate(p, "grasp_succeeds_on: particle");
  if (const auto half = box_path(object)) return succeeds_on(est, p, *half, g);
  std::vector<Outline> outlines{outline_at(object, est.quat)};
  const Line line = grasp_line(outlines[0], 0.0, est, g);
  const auto [k, yaw] = outline_of(outlines, object, p.quat);
  return line_succeeds_on(line, outlines[k], yaw, p, g);
}

double grasp_success_probability(const Belief& b, const kernels::ObjectShape& object,
                                 const GraspConfig& g) {
  return object_estimate(b, object, g, "grasp_success_probability").probability;
}

GraspTarget grasp_target(const Pose& est, const GraspConfig& g) {
  validate(est, "grasp_target: estimate");
  return {{est.pos[0], est.pos[1], est.pos[2] + g.grasp_height}, yaw_of(est.quat)};
}

GraspTarget grasp_target(const Pose& est, const kernels::ObjectShape& object,
                         const GraspConfig& g) {
  if (box_path(object)) return grasp_target(est, g);
  validate(est, "grasp_target: estimate");
  const Line line = grasp_line(outline_at(object, est.quat), 0.0, est, g);
  return {{line.point[0], line.point[1], line.z}, std::atan2(-line.dir[0], line.dir[1])};
}

void check_graspable(const kernels::ObjectShape& object, const Pose& nominal,
                     const GraspConfig& g) {
  if (g.mode == GraspMode::none) return;
  validate(nominal, "check_graspable: nominal pose");
  const double width = narrowest_width(object, nominal).width;
  const double gap = g.open_width - 2 * g.finger_radius;
  if (width >= gap) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "object: the gripper cannot close on it in any direction: its narrowest "
                  "horizontal width %.4g m is at least open_width - 2 finger_radius = %.4g m (set "
                  "`grasp: none` to localise it without a grasp)",
                  width, gap);
    throw InputError(buf);
  }
}

std::string to_string(const GraspOutcome& g, char separator) {
  if (g.ik_failed) return "ik_failed";
  std::string s;
  for (std::size_t i = 0; i < g.motions.size(); ++i) {
    if (i > 0) s += separator;
    s += to_string(g.motions[i]);
  }
  return s;
}

}  // namespace tbe
