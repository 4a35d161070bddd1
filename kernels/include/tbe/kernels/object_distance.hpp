#pragma once
// Signed distance between the robot's hand-side collision primitives and N poses of one rigid
// object made of convex geoms (issue 34): for each pose, the minimum over primitives and over the
// object's geoms of the primitive-to-geom signed distance.
//
// An object is a union of geoms fixed in its body frame, each a MuJoCo geom type: box, sphere,
// capsule, cylinder, ellipsoid, or a convex mesh (MuJoCo collides a mesh through its convex hull,
// and so does this kernel). The poses are poses of the object's body frame in the world.
//
// A robot primitive is a sphere or a capsule (every geom of the shipped robots is one); a robot
// box primitive is accepted only against an object that is a single centred box (the box kernel).
// How each geom type is computed and why it is exact: kernels/src/object_distance.cpp and
// docs/design.md. Outside the box kernel's case, the scalar reference and the SIMD kernel run the
// same steps on every pose and give the same bits.
//
// Sign convention (as tbe::kernels::box_distance): positive = separated, the exact Euclidean
// distance in m (to floating-point rounding and, for the iterative shapes, to 1e-10 m); 0 or
// negative = touching or penetrating (the value is then not the penetration depth in general).
//
// An object that is a single box geom at its body origin with the identity orientation
// (ObjectShape::single_centred_box) is computed by box_distance itself: the same bits.
//
// Conventions are MuJoCo's: geom sizes as geom_size (box: half sizes; sphere: radius; capsule and
// cylinder: radius, half-length along local z; ellipsoid: semi-axes), quaternions (w, x, y, z)
// rotate geom-local coordinates into the body frame.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "tbe/kernels/box_distance.hpp"
#include "tbe/kernels/isa.hpp"

namespace tbe::kernels {

enum class ShapeType : std::uint8_t {
  box = 0,
  sphere = 1,
  capsule = 2,
  cylinder = 3,
  ellipsoid = 4,
  convex = 5
};

// One geom of the object, in the object's body frame.
struct ObjectGeom {
  ShapeType type = ShapeType::box;
  std::array<double, 3> size{};            // MuJoCo geom_size (unused for convex)
  std::array<double, 3> pos{};             // geom centre in the body frame, m
  std::array<double, 4> quat{1, 0, 0, 0};  // geom-local -> body frame, unit (w x y z)
  std::vector<double> vertices;            // convex only: (3 V) points in the geom frame, m;
                                           // the geom is their convex hull (V >= 4, not coplanar)
};

namespace detail {
// What the kernels read of one geom, derived once by ObjectShape (internal to tbe::kernels; plain
// arrays for the SIMD bodies, see Primitive). Offsets, not pointers, so that ObjectShape copies.
struct PreparedGeom {
  ShapeType type = ShapeType::box;
  double size[3] = {0.0, 0.0, 0.0};                               // geom_size
  double pos[3] = {0.0, 0.0, 0.0};                                // geom centre in the body frame
  double rot[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};  // geom -> body, row-major
  // Bounding capsule, in the geom frame: a segment inside the geom, axis0 + s axis, s in [0, 1]
  // (axis = 0: a point), and the radius around it that holds the whole geom.
  double axis0[3] = {0.0, 0.0, 0.0};
  double axis[3] = {0.0, 0.0, 0.0};
  double radius = 0.0;
  std::size_t face_begin = 0;  // convex: first face record in ObjectShape::hull_faces()
  std::size_t n_faces = 0;
  std::size_t edge_begin = 0;  // convex: first edge record in ObjectShape::hull_edges()
  std::size_t n_edges = 0;
};
// Record sizes of ObjectShape::hull_faces() and hull_edges(), in doubles.
inline constexpr std::size_t kFaceRecord = 16;  // n (3), d, then per edge k: m_k (3), c_k
inline constexpr std::size_t kEdgeRecord = 7;   // start (3), end - start (3), 1 / |end - start|^2
}  // namespace detail

// A validated object: its geoms and what the kernel derives from them once (hull faces, ...).
class ObjectShape {
 public:
  // Throws std::invalid_argument naming the geom and the reason: no geoms, an unknown type, a
  // size that is not finite and > 0 where the type uses it, a position that is not finite, a
  // non-unit or non-finite quaternion (to 1e-6), a convex geom whose vertices are not 3 finite
  // coordinates per point, with fewer than 4 points, or whose points are collinear or coplanar.
  // Message: "ObjectShape: geom I (TYPE): REASON", one line.
  explicit ObjectShape(std::vector<ObjectGeom> geoms);
  // A single box of these half sizes at the body origin, identity orientation.
  static ObjectShape box(const std::array<double, 3>& half_size);

  [[nodiscard]] std::span<const ObjectGeom> geoms() const { return geoms_; }
  // One box geom at the body origin with the identity orientation: box_distance's case.
  [[nodiscard]] bool single_centred_box() const;
  // The half sizes of that box (single_centred_box() only).
  [[nodiscard]] std::array<double, 3> box_half_size() const;

  // A convex geom's hull in its geom frame: outward face planes n.x <= d and triangles. Only
  // the points that are hull vertices are kept (points inside or on a face are dropped).
  struct Hull {
    std::vector<double> vertices;  // (3 V) the hull's vertices
    std::vector<int> triangles;    // (3 T) vertex indices, counter-clockwise seen from outside
    std::vector<double> planes;    // (4 T) unit outward normal and offset, one per triangle
  };
  [[nodiscard]] const std::vector<Hull>& hulls() const { return hulls_; }

  // The kernels' view (internal): one entry per geom, in geom order, and the hulls' features.
  // A face record: unit outward normal n and offset d (n.x <= d inside), then for each of the
  // triangle's edges k the inward edge normal m_k = n x (v_{k+1} - v_k) and c_k = m_k . v_k
  // (x projects into the triangle iff m_k . x >= c_k for all k). An edge record: each
  // undirected hull edge once, with its inverse squared length.
  [[nodiscard]] std::span<const detail::PreparedGeom> prepared() const { return prepared_; }
  [[nodiscard]] std::span<const double> hull_faces() const { return hull_faces_; }
  [[nodiscard]] std::span<const double> hull_edges() const { return hull_edges_; }

 private:
  std::vector<ObjectGeom> geoms_;
  std::vector<Hull> hulls_;  // one per convex geom, in geom order
  std::vector<detail::PreparedGeom> prepared_;
  std::vector<double> hull_faces_;  // (kFaceRecord per face) all hulls' faces, hull by hull
  std::vector<double> hull_edges_;  // (kEdgeRecord per edge) all hulls' edges, hull by hull
};

// N object body poses, structure-of-arrays (the box kernel's type).
using ObjectPoses = BoxPoses;

// For each pose, the minimum over primitives and geoms of the signed distance.
// primitives: (P) robot primitives (spheres and capsules; see above); P = 0 gives +infinity.
// poses: the n body poses; distance: (n) output, m.
// isa: Isa::best runs the SIMD kernel vectorised across poses, Isa::scalar the scalar reference.
// Throws std::invalid_argument on the checks of box_distance and on a robot box primitive against
// an object that is not a single centred box, before writing any output.
void object_distance(std::span<const Primitive> primitives, const ObjectShape& shape,
                     const ObjectPoses& poses, std::span<double> distance, Isa isa = Isa::best);

// The scalar reference: object_distance(..., Isa::scalar).
void object_distance_scalar(std::span<const Primitive> primitives, const ObjectShape& shape,
                            const ObjectPoses& poses, std::span<double> distance);

}  // namespace tbe::kernels
