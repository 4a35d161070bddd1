#pragma once
// Signed distance between the robot's hand-side collision primitives and N boxes (issue 3,
// kernel 5): for each box, the minimum over primitives of the primitive-to-box signed distance.
//
// Geometry (exact, in double precision; see box_distance.cpp for the derivation):
//  - sphere : box  = signed distance from the centre to the box - radius;
//  - capsule : box = distance from the axis segment to the box - radius;
//  - box : box     = min over the 12 edges of each box of the edge-segment-to-other-box distance.
//    For disjoint convex polyhedra one point of a closest pair always lies on an edge of one of
//    them, so this is the exact Euclidean distance when separated, and 0 or less otherwise.
// The segment-to-box distance is exact: the squared distance along the segment is a convex,
// piecewise-quadratic C1 function of the segment parameter whose derivative is piecewise linear
// with at most six kinks; the kernel brackets the derivative's root between two consecutive kinks
// and solves the linear piece, so there is no iteration and no tolerance.
//
// Sign convention: positive = separated (exact Euclidean distance, m); 0 or negative = touching
// or penetrating. In penetration the value is not the penetration depth in general: it is
// min(0, signed distance of the sphere centre / capsule end points / box vertices) - radius,
// i.e. negative by at least the depth of the deepest such point (and by the radius), 0 when the
// core (point, segment, box) touches or crosses the box with no end point or vertex inside.
//
// Conventions are MuJoCo's (so that geom_xpos, geom_xmat and geom_size can be copied as they
// are): a primitive's local-to-world rotation is a row-major 3x3 matrix, a capsule's axis is its
// local z, a box quaternion (w, x, y, z) rotates box-local coordinates into the world.
//
// All functions are allocation-free and thread-safe (no shared mutable state). They throw
// std::invalid_argument on inputs that fail the checks listed below, before writing any output.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "tbe/kernels/isa.hpp"

namespace tbe::kernels {

enum class PrimitiveType : std::uint8_t {
  sphere = 0,   // size[0] = radius
  capsule = 1,  // size[0] = radius, size[1] = half-length of the axis segment along local z
  box = 2,      // size[0..2] = half-sizes along local x, y, z
};

// One collision primitive of the robot, posed in the world (MuJoCo geom conventions).
// Plain arrays on purpose: the SIMD bodies are compiled with per-instruction-set flags and must
// not share non-template inline functions (std::array accessors) with the baseline code.
struct Primitive {
  PrimitiveType type = PrimitiveType::sphere;
  double size[3] = {0.0, 0.0, 0.0};                               // (3) m, see PrimitiveType
  double pos[3] = {0.0, 0.0, 0.0};                                // (3) centre in world, m
  double mat[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};  // (3 x 3) row-major, local->world
};

// N box poses as structure-of-arrays columns, all of the same length n.
struct BoxPoses {
  std::span<const double> x;   // (n) centre x, m
  std::span<const double> y;   // (n) centre y, m
  std::span<const double> z;   // (n) centre z, m
  std::span<const double> qw;  // (n) orientation quaternion, box-local -> world; need not be unit
  std::span<const double> qx;  // (n)   (it is normalised), must not be zero
  std::span<const double> qy;  // (n)
  std::span<const double> qz;  // (n)
};

// For each box, the minimum over primitives of the signed primitive-to-box distance.
//
// primitives: (P) robot primitives; P = 0 gives +infinity for every box.
// half_size:  (3) half-sizes of every box, m, finite and >= 0.
// boxes:      the n box poses.
// distance:   (n) output, m.
// isa:        Isa::best (default) runs the SIMD kernel, vectorised across boxes, on the widest
//             instruction set of this CPU (xsimd::dispatch over avx512f, fma3<avx2>, avx2,
//             sse2); Isa::scalar runs the scalar reference; the others force one set.
// Throws std::invalid_argument if a column of boxes or distance has a length other than n, if
// half_size is negative or not finite, if a primitive has an unknown type, a negative or
// non-finite size, a non-finite position, or a matrix that is not a rotation (to 1e-6), or if
// !isa_available(isa). Non-finite box poses are not checked (O(n)); they give unspecified values.
void box_distance(std::span<const Primitive> primitives, const std::array<double, 3>& half_size,
                  const BoxPoses& boxes, std::span<double> distance, Isa isa = Isa::best);

// The scalar reference, one box at a time: box_distance(..., Isa::scalar).
void box_distance_scalar(std::span<const Primitive> primitives,
                         const std::array<double, 3>& half_size, const BoxPoses& boxes,
                         std::span<double> distance);

}  // namespace tbe::kernels
