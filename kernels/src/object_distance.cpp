// Robot primitives to an object made of geoms: validation, the hulls, the scalar reference and
// the run-time dispatch of the SIMD kernel (simd::ObjectDistanceKernel). The geometry is in
// simd/object_geometry.hpp, written once on a lane type: the scalar reference runs it on double,
// the SIMD kernel on xsimd batches, so both take the same steps and round alike.
//
// Why each value is exact (core = the primitive's point or segment; value = core value - radius,
// which is the exact distance when positive because a sphere or capsule is its core grown by r).
//  * Box: the box kernel's point and segment formulas (box_distance.cpp), exact.
//  * Sphere, capsule: the distance from the core to the geom's centre or axis segment, minus the
//    geom's radius. Segment to segment takes the least of the four end-point-to-segment distances
//    and of the pair at the clamped common perpendicular: every candidate is a real pair of
//    points, and a closest pair has an end point of one segment or lies on the common
//    perpendicular of both, so the least candidate is the distance.
//  * Cylinder (point): the closed-form signed distance |max(q, 0)| + min(max q, 0) with
//    q = (|xy| - R, |z| - a).
//  * Ellipsoid (point): outside, the closest point x_i = a_i^2 p_i / (t + a_i^2) with t the root
//    of phi(t) = (sum (a_i p_i / (t + a_i^2))^2)^(-1/2) = 1; phi is increasing and concave for
//    t >= 0, so Newton from 0 rises monotonically to the root without passing it, and the fixed
//    step count converges it to rounding (tests check 1e-10 m against an independent oracle).
//    Inside: (|p / a| - 1) a_min <= 0.
//  * Cylinder and ellipsoid (segment): the signed distance of a convex set is convex along the
//    segment (for the ellipsoid, the inside proxy joins the outside distance convexly: its
//    gradient at the surface is the normal scaled by a_min |x / a^2| <= 1). Its minimum is at an
//    end where the slope there points inward, else found by bisection on the sign of the slope
//    (a subgradient's component along the segment) for ceil(log2(L / 1e-12)) halvings; the
//    value at the last midpoint is within L 2^-(k+1) <= 5e-13 m of the minimum (the distance is
//    1-Lipschitz) and never below it (it is the value at a real point). Only the slope's sign
//    is needed: for the ellipsoid it comes from a short Newton solve warm-started at the previous
//    point's root (the values at the ends and the last midpoint solve from t = 0). A cylinder
//    needs no bisection where the segment's nearest approach to the axis line has |z| <= a and
//    |xy| >= R: the signed distance is >= |xy| - R everywhere and equals it there.
//  * Convex hull (point): inside, max over faces of n . p - d (<= 0); outside, the least distance
//    to a triangle that p projects into or to a hull edge, which is the distance to the surface.
//    Segment: clipped by every face plane, it meets the hull iff an interval remains (value
//    min(0, its ends' plane values)); otherwise the closest pair has an end point against a face
//    or a segment point against an edge (a segment parallel to a face slides to one of these),
//    so the least end-to-face and segment-to-edge distance is exact.
//  * Union: min over geoms. Culling: each geom lies in a capsule of radius rho around a segment S
//    inside it (the axis of a capsule, cylinder, box or ellipsoid along its longest axis; the
//    vertex centroid of a hull, a point). With q the distance from the core to S,
//    value <= q - r (S is in the geom) and value >= q - r - rho, the lower bound also in
//    penetration: every negative core value above is minus the depth of a point p of the core
//    (or the ellipsoid's proxy, which is above it), and the ball of radius delta = depth around p
//    lies in the capsule, so dist(p, S) + delta <= rho.

#include "tbe/kernels/object_distance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "convex_hull.hpp"
#include "distance_checks.hpp"
#include "simd/dispatch.hpp"
#include "simd/object_geometry.hpp"

namespace tbe::kernels {
namespace {

const char* type_name(ShapeType t) {
  switch (t) {
    case ShapeType::box:
      return "box";
    case ShapeType::sphere:
      return "sphere";
    case ShapeType::capsule:
      return "capsule";
    case ShapeType::cylinder:
      return "cylinder";
    case ShapeType::ellipsoid:
      return "ellipsoid";
    case ShapeType::convex:
      return "convex";
  }
  return "unknown";
}

[[noreturn]] void fail_geom(std::size_t index, const ObjectGeom& g, const std::string& what) {
  throw std::invalid_argument("ObjectShape: geom " + std::to_string(index) + " (" +
                              type_name(g.type) + "): " + what);
}

int sizes_used(ShapeType t) {
  switch (t) {
    case ShapeType::box:
    case ShapeType::ellipsoid:
      return 3;
    case ShapeType::capsule:
    case ShapeType::cylinder:
      return 2;
    case ShapeType::sphere:
      return 1;
    case ShapeType::convex:
      return 0;
  }
  return -1;
}

void check_geom(std::size_t index, const ObjectGeom& g) {
  const int n_sizes = sizes_used(g.type);
  if (n_sizes < 0) {
    throw std::invalid_argument("ObjectShape: geom " + std::to_string(index) + ": unknown type");
  }
  for (int i = 0; i < n_sizes; ++i) {
    if (!(std::isfinite(g.size[static_cast<std::size_t>(i)]) &&
          g.size[static_cast<std::size_t>(i)] > 0.0)) {
      fail_geom(index, g, "size[" + std::to_string(i) + "] must be finite and > 0");
    }
  }
  for (const double v : g.pos) {
    if (!std::isfinite(v)) {
      fail_geom(index, g, "pos must be finite");
    }
  }
  double q2 = 0.0;
  for (const double v : g.quat) {
    if (!std::isfinite(v)) {
      fail_geom(index, g, "quat must be finite");
    }
    q2 += v * v;
  }
  if (!(std::abs(std::sqrt(q2) - 1.0) <= 1e-6)) {
    fail_geom(index, g, "quat must be a unit quaternion (to 1e-6)");
  }
  if (g.type == ShapeType::convex) {
    if (g.vertices.size() % 3 != 0) {
      fail_geom(index, g, "vertices must hold 3 coordinates per point");
    }
    for (const double v : g.vertices) {
      if (!std::isfinite(v)) {
        fail_geom(index, g, "vertices must be finite");
      }
    }
  }
}

double length3(double x, double y, double z) {
  return std::sqrt(x * x + y * y + z * z);
}

}  // namespace

ObjectShape::ObjectShape(std::vector<ObjectGeom> geoms) : geoms_(std::move(geoms)) {
  if (geoms_.empty()) {
    throw std::invalid_argument("ObjectShape: no geoms");
  }
  for (std::size_t i = 0; i < geoms_.size(); ++i) {
    check_geom(i, geoms_[i]);
  }
  for (std::size_t i = 0; i < geoms_.size(); ++i) {
    const ObjectGeom& g = geoms_[i];
    detail::PreparedGeom pg;
    pg.type = g.type;
    for (int k = 0; k < 3; ++k) {
      pg.size[k] = g.size[static_cast<std::size_t>(k)];
      pg.pos[k] = g.pos[static_cast<std::size_t>(k)];
    }
    // Rotation of the (normalised) quaternion, row-major, geom -> body.
    const double w = g.quat[0];
    const double x = g.quat[1];
    const double y = g.quat[2];
    const double z = g.quat[3];
    const double s = 2.0 / (w * w + x * x + y * y + z * z);
    const double rot[9] = {
        1.0 - s * (y * y + z * z), s * (x * y - w * z),       s * (x * z + w * y),
        s * (x * y + w * z),       1.0 - s * (x * x + z * z), s * (y * z - w * x),
        s * (x * z - w * y),       s * (y * z + w * x),       1.0 - s * (x * x + y * y)};
    std::copy(rot, rot + 9, pg.rot);
    const double* sz = pg.size;
    // The bounding capsule's axis along local axis k from -half to +half.
    const auto along_axis = [&pg](int k, double half) {
      pg.axis0[k] = -half;
      pg.axis[k] = 2.0 * half;
    };
    const auto longest = [sz]() {
      return sz[0] >= sz[1] ? (sz[0] >= sz[2] ? 0 : 2) : (sz[1] >= sz[2] ? 1 : 2);
    };
    switch (g.type) {
      case ShapeType::box: {
        const int k = longest();
        along_axis(k, sz[k]);
        pg.radius = std::hypot(sz[(k + 1) % 3], sz[(k + 2) % 3]);
        break;
      }
      case ShapeType::sphere:
        pg.radius = sz[0];
        break;
      case ShapeType::capsule:
      case ShapeType::cylinder:
        along_axis(2, sz[1]);
        pg.radius = sz[0];
        break;
      case ShapeType::ellipsoid: {
        const int k = longest();
        along_axis(k, sz[k]);
        pg.radius = std::max(sz[(k + 1) % 3], sz[(k + 2) % 3]);
        break;
      }
      case ShapeType::convex: {
        std::string why;
        auto hull = detail::convex_hull(g.vertices, why);
        if (!hull) {
          fail_geom(i, g, why);
        }
        const std::vector<double>& v = hull->vertices;
        const std::size_t n_vertices = v.size() / 3;
        for (std::size_t j = 0; j < n_vertices; ++j) {
          for (int k = 0; k < 3; ++k) {
            pg.axis0[k] += v[3 * j + static_cast<std::size_t>(k)] / static_cast<double>(n_vertices);
          }
        }
        for (std::size_t j = 0; j < n_vertices; ++j) {
          pg.radius =
              std::max(pg.radius, length3(v[3 * j] - pg.axis0[0], v[3 * j + 1] - pg.axis0[1],
                                          v[3 * j + 2] - pg.axis0[2]));
        }
        // Face records, and each undirected edge once.
        pg.face_begin = hull_faces_.size() / detail::kFaceRecord;
        pg.edge_begin = hull_edges_.size() / detail::kEdgeRecord;
        const std::vector<int>& tri = hull->triangles;
        const std::size_t n_tri = tri.size() / 3;
        std::vector<std::pair<int, int>> edges;
        for (std::size_t t = 0; t < n_tri; ++t) {
          const double* nd = &hull->planes[4 * t];
          hull_faces_.insert(hull_faces_.end(), nd, nd + 4);
          for (int k = 0; k < 3; ++k) {
            const int a = tri[3 * t + static_cast<std::size_t>(k)];
            const int b = tri[3 * t + static_cast<std::size_t>((k + 1) % 3)];
            const double* pa = &v[3 * static_cast<std::size_t>(a)];
            const double* pb = &v[3 * static_cast<std::size_t>(b)];
            const double e[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
            const double m[3] = {nd[1] * e[2] - nd[2] * e[1], nd[2] * e[0] - nd[0] * e[2],
                                 nd[0] * e[1] - nd[1] * e[0]};
            hull_faces_.insert(hull_faces_.end(),
                               {m[0], m[1], m[2], m[0] * pa[0] + m[1] * pa[1] + m[2] * pa[2]});
            if (a < b) {
              edges.emplace_back(a, b);
            } else {
              edges.emplace_back(b, a);
            }
          }
        }
        std::sort(edges.begin(), edges.end());
        edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
        for (const auto& [a, b] : edges) {
          const double* pa = &v[3 * static_cast<std::size_t>(a)];
          const double* pb = &v[3 * static_cast<std::size_t>(b)];
          const double e[3] = {pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]};
          hull_edges_.insert(hull_edges_.end(), {pa[0], pa[1], pa[2], e[0], e[1], e[2],
                                                 1.0 / (e[0] * e[0] + e[1] * e[1] + e[2] * e[2])});
        }
        pg.n_faces = n_tri;
        pg.n_edges = edges.size();
        hulls_.push_back(std::move(*hull));
        break;
      }
    }
    prepared_.push_back(pg);
  }
}

ObjectShape ObjectShape::box(const std::array<double, 3>& half_size) {
  ObjectGeom g;
  g.type = ShapeType::box;
  g.size = half_size;
  return ObjectShape({g});
}

bool ObjectShape::single_centred_box() const {
  if (geoms_.size() != 1 || geoms_[0].type != ShapeType::box) {
    return false;
  }
  const ObjectGeom& g = geoms_[0];
  const bool centred = g.pos[0] == 0.0 && g.pos[1] == 0.0 && g.pos[2] == 0.0;
  const bool identity = (g.quat[0] == 1.0 || g.quat[0] == -1.0) && g.quat[1] == 0.0 &&
                        g.quat[2] == 0.0 && g.quat[3] == 0.0;
  return centred && identity;
}

std::array<double, 3> ObjectShape::box_half_size() const {
  if (!single_centred_box()) {
    throw std::logic_error("ObjectShape::box_half_size: not a single centred box");
  }
  return geoms_[0].size;
}

namespace {

simd::ObjectDistanceArgs make_args(std::span<const Primitive> primitives, const ObjectShape& shape,
                                   const ObjectPoses& poses, std::span<double> distance) {
  const std::size_t n = distance.size();
  detail::check_pose_columns("object_distance", poses, n);
  detail::check_primitives("object_distance", primitives);
  for (std::size_t k = 0; k < primitives.size(); ++k) {
    if (primitives[k].type == PrimitiveType::box) {
      throw std::invalid_argument("object_distance: primitive " + std::to_string(k) +
                                  ": a box primitive needs an object that is a single centred box");
    }
  }
  simd::ObjectDistanceArgs args;
  args.primitives = primitives.data();
  args.n_primitives = primitives.size();
  args.geoms = shape.prepared().data();
  args.n_geoms = shape.prepared().size();
  args.faces = shape.hull_faces().data();
  args.edges = shape.hull_edges().data();
  detail::set_pose_columns(args, poses, distance);
  return args;
}

void run_scalar(const simd::ObjectDistanceArgs& args) {
  for (std::size_t i = 0; i < args.n; ++i) {
    const simd::body::Frame<double> f = simd::body::make_frame<double>(
        args.x[i], args.y[i], args.z[i], args.qw[i], args.qx[i], args.qy[i], args.qz[i]);
    args.distance[i] = simd::body::object_lanes<double>(args, f);
  }
}

}  // namespace

void object_distance(std::span<const Primitive> primitives, const ObjectShape& shape,
                     const ObjectPoses& poses, std::span<double> distance, Isa isa) {
  if (shape.single_centred_box()) {
    box_distance(primitives, shape.box_half_size(), poses, distance, isa);
    return;
  }
  const simd::ObjectDistanceArgs args = make_args(primitives, shape, poses, distance);
  if (isa == Isa::scalar) {
    run_scalar(args);
    return;
  }
  simd::call<simd::ObjectDistanceKernel>(isa, "object_distance", args);
}

void object_distance_scalar(std::span<const Primitive> primitives, const ObjectShape& shape,
                            const ObjectPoses& poses, std::span<double> distance) {
  object_distance(primitives, shape, poses, distance, Isa::scalar);
}

}  // namespace tbe::kernels
