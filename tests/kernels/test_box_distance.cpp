// Kernel 5 (primitive-to-box signed distance): SIMD against the scalar reference on every
// instruction set this CPU has, both against an independent oracle written here (piecewise-
// quadratic segment minimisation, separating-axis overlap test, edge-edge distances by golden
// section), analytic cases, and the argument checks.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "kernels/kernel_test_support.hpp"
#include "tbe/kernels/box_distance.hpp"

namespace {

using tbe::kernels::box_distance;
using tbe::kernels::box_distance_scalar;
using tbe::kernels::BoxPoses;
using tbe::kernels::Isa;
using tbe::kernels::Primitive;
using tbe::kernels::PrimitiveType;

constexpr double kPi = 3.14159265358979323846;

// ----------------------------------------------------------------------------------------------
// Small test-local geometry (independent of the kernel's code)

using tbe::kernels::test::comp;
using tbe::kernels::test::cross;
using tbe::kernels::test::dot;
using tbe::kernels::test::norm;
using tbe::kernels::test::V3;

using Quat = std::array<double, 4>;  // w, x, y, z

// Row-major local->world rotation of a unit quaternion.
std::array<double, 9> quat_mat(const Quat& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {
      w * w + x * x - y * y - z * z, 2 * (x * y - w * z),           2 * (x * z + w * y),
      2 * (x * y + w * z),           w * w - x * x + y * y - z * z, 2 * (y * z - w * x),
      2 * (x * z - w * y),           2 * (y * z + w * x),           w * w - x * x - y * y + z * z};
}

Quat axis_angle(V3 axis, double angle) {
  const double n = norm(axis);
  const double s = std::sin(angle / 2) / n;
  return {std::cos(angle / 2), s * axis.x, s * axis.y, s * axis.z};
}

// A posed box: centre, axes (columns of its rotation), half-sizes.
struct OBox {
  V3 c;
  V3 axis[3];
  V3 half;
  V3 to_local(V3 p) const {
    const V3 d = p - c;
    return {dot(axis[0], d), dot(axis[1], d), dot(axis[2], d)};
  }
  V3 vertex(int i) const {
    V3 v = c;
    for (int k = 0; k < 3; ++k) {
      v = v + (((i >> k) & 1) != 0 ? 1.0 : -1.0) * comp(half, k) * axis[k];
    }
    return v;
  }
};

OBox obox(V3 c, const std::array<double, 9>& m, V3 half) {
  return {c, {{m[0], m[3], m[6]}, {m[1], m[4], m[7]}, {m[2], m[5], m[8]}}, half};
}

// ----------------------------------------------------------------------------------------------
// Independent oracle

// Signed distance of local point p to the centred box h.
double oracle_point_box(V3 p, V3 h) {
  const V3 q{std::abs(p.x) - h.x, std::abs(p.y) - h.y, std::abs(p.z) - h.z};
  if (q.x <= 0 && q.y <= 0 && q.z <= 0) {
    return std::max(q.x, std::max(q.y, q.z));
  }
  return norm(V3{std::max(q.x, 0.0), std::max(q.y, 0.0), std::max(q.z, 0.0)});
}

// Minimum over the local segment a + t (b - a), t in [0, 1], of the squared outside distance
// to the centred box h: sort the face-crossing parameters, minimise the quadratic on each piece.
double oracle_segment_box_sq(V3 a, V3 b, V3 h) {
  const V3 d = b - a;
  std::vector<double> ts{0.0, 1.0};
  for (int i = 0; i < 3; ++i) {
    const double di = comp(d, i);
    if (di != 0.0) {
      for (double side : {-1.0, 1.0}) {
        const double t = (side * comp(h, i) - comp(a, i)) / di;
        if (t > 0.0 && t < 1.0) {
          ts.push_back(t);
        }
      }
    }
  }
  std::sort(ts.begin(), ts.end());
  auto sq_at = [&](double t) {
    double s = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double p = comp(a, i) + t * comp(d, i);
      const double e = p - std::clamp(p, -comp(h, i), comp(h, i));
      s += e * e;
    }
    return s;
  };
  double best = std::min(sq_at(0.0), sq_at(1.0));
  for (std::size_t k = 0; k + 1 < ts.size(); ++k) {
    const double lo = ts[k];
    const double hi = ts[k + 1];
    if (!(hi > lo)) {
      continue;
    }
    // Active faces at the middle of the piece; g(t) = sum (a_i + t d_i - s_i h_i)^2 there.
    const double mid = 0.5 * (lo + hi);
    double num = 0.0;
    double den = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double p = comp(a, i) + mid * comp(d, i);
      const double s = p > comp(h, i) ? 1.0 : (p < -comp(h, i) ? -1.0 : 0.0);
      if (s != 0.0) {
        num += comp(d, i) * (comp(a, i) - s * comp(h, i));
        den += comp(d, i) * comp(d, i);
      }
    }
    const double t = den > 0.0 ? std::clamp(-num / den, lo, hi) : lo;
    best = std::min(best, sq_at(t));
  }
  return best;
}

// Point to segment [a, b] distance (world).
double point_segment(V3 p, V3 a, V3 b) {
  const V3 d = b - a;
  const double dd = dot(d, d);
  const double t = dd > 0.0 ? std::clamp(dot(p - a, d) / dd, 0.0, 1.0) : 0.0;
  return norm(p - (a + t * d));
}

// Segment-segment distance by golden-section search over the first segment's parameter (the
// point-to-segment distance is convex along a segment).
double segment_segment(V3 a0, V3 a1, V3 b0, V3 b1) {
  auto f = [&](double s) { return point_segment(a0 + s * (a1 - a0), b0, b1); };
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double lo = 0.0;
  double hi = 1.0;
  double x1 = hi - g * (hi - lo);
  double x2 = lo + g * (hi - lo);
  double f1 = f(x1);
  double f2 = f(x2);
  for (int it = 0; it < 90; ++it) {
    if (f1 <= f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = f(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = f(x2);
    }
  }
  return std::min({f1, f2, f(0.0), f(1.0)});
}

// Separating-axis test on the 15 axes: true when the boxes overlap (or touch).
bool sat_overlap(const OBox& a, const OBox& b) {
  std::vector<V3> axes;
  for (int i = 0; i < 3; ++i) {
    axes.push_back(a.axis[i]);
    axes.push_back(b.axis[i]);
    for (int j = 0; j < 3; ++j) {
      const V3 c = cross(a.axis[i], b.axis[j]);
      if (norm(c) > 1e-9) {
        axes.push_back((1.0 / norm(c)) * c);
      }
    }
  }
  for (const V3& n : axes) {
    double ra = 0.0;
    double rb = 0.0;
    for (int k = 0; k < 3; ++k) {
      ra += comp(a.half, k) * std::abs(dot(a.axis[k], n));
      rb += comp(b.half, k) * std::abs(dot(b.axis[k], n));
    }
    if (std::abs(dot(b.c - a.c, n)) > ra + rb) {
      return false;
    }
  }
  return true;
}

// Box-box: separated -> exact distance (vertex-box and edge-edge); overlapping -> the kernel's
// documented penetration value, min(0, signed distances of all 16 vertices).
double oracle_box_box(const OBox& a, const OBox& b) {
  double vertex_min = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 8; ++i) {
    vertex_min = std::min(vertex_min, oracle_point_box(b.to_local(a.vertex(i)), b.half));
    vertex_min = std::min(vertex_min, oracle_point_box(a.to_local(b.vertex(i)), a.half));
  }
  if (sat_overlap(a, b)) {
    return std::min(0.0, vertex_min);
  }
  double best = vertex_min;
  for (int i = 0; i < 8; ++i) {
    for (int ka = 0; ka < 3; ++ka) {
      if (((i >> ka) & 1) != 0) {
        continue;
      }
      const V3 a0 = a.vertex(i);
      const V3 a1 = a.vertex(i | (1 << ka));
      for (int j = 0; j < 8; ++j) {
        for (int kb = 0; kb < 3; ++kb) {
          if (((j >> kb) & 1) == 0) {
            best = std::min(best, segment_segment(a0, a1, b.vertex(j), b.vertex(j | (1 << kb))));
          }
        }
      }
    }
  }
  return best;
}

// The oracle for one primitive and one box pose.
double oracle(const Primitive& p, V3 c, const Quat& q, V3 half) {
  const OBox target = obox(c, quat_mat(q), half);
  std::array<double, 9> m{};
  std::copy(p.mat, p.mat + 9, m.begin());
  const V3 pos{p.pos[0], p.pos[1], p.pos[2]};
  switch (p.type) {
    case PrimitiveType::sphere:
      return oracle_point_box(target.to_local(pos), half) - p.size[0];
    case PrimitiveType::capsule: {
      const V3 axis{m[2], m[5], m[8]};
      const V3 e0 = target.to_local(pos - p.size[1] * axis);
      const V3 e1 = target.to_local(pos + p.size[1] * axis);
      const double sq = oracle_segment_box_sq(e0, e1, half);
      if (sq > 0.0) {
        return std::sqrt(sq) - p.size[0];
      }
      return std::min({0.0, oracle_point_box(e0, half), oracle_point_box(e1, half)}) - p.size[0];
    }
    case PrimitiveType::box:
      return oracle_box_box(obox(pos, m, V3{p.size[0], p.size[1], p.size[2]}), target);
  }
  return std::numeric_limits<double>::quiet_NaN();
}

// ----------------------------------------------------------------------------------------------
// Builders

Primitive sphere(V3 pos, double r) {
  Primitive p;
  p.type = PrimitiveType::sphere;
  p.size[0] = r;
  p.pos[0] = pos.x;
  p.pos[1] = pos.y;
  p.pos[2] = pos.z;
  return p;
}

Primitive posed(PrimitiveType type, V3 pos, const Quat& q, V3 size) {
  Primitive p;
  p.type = type;
  p.size[0] = size.x;
  p.size[1] = size.y;
  p.size[2] = size.z;
  p.pos[0] = pos.x;
  p.pos[1] = pos.y;
  p.pos[2] = pos.z;
  const auto m = quat_mat(q);
  std::copy(m.begin(), m.end(), p.mat);
  return p;
}

Primitive capsule(V3 pos, const Quat& q, double r, double half_length) {
  return posed(PrimitiveType::capsule, pos, q, V3{r, half_length, 0.0});
}

Primitive box(V3 pos, const Quat& q, V3 half) {
  return posed(PrimitiveType::box, pos, q, half);
}

struct Boxes {
  std::vector<double> x, y, z, qw, qx, qy, qz;
  void add(V3 c, const Quat& q) {
    x.push_back(c.x);
    y.push_back(c.y);
    z.push_back(c.z);
    qw.push_back(q[0]);
    qx.push_back(q[1]);
    qy.push_back(q[2]);
    qz.push_back(q[3]);
  }
  std::size_t size() const { return x.size(); }
  BoxPoses view() const { return {x, y, z, qw, qx, qy, qz}; }
  V3 centre(std::size_t i) const { return {x[i], y[i], z[i]}; }
  Quat quat(std::size_t i) const { return {qw[i], qx[i], qy[i], qz[i]}; }
};

const Quat kIdentity{1.0, 0.0, 0.0, 0.0};

struct Rng {
  std::mt19937_64 engine;
  explicit Rng(std::uint64_t seed) : engine(seed) {}
  double uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(engine);
  }
  V3 point(double r) { return {uniform(-r, r), uniform(-r, r), uniform(-r, r)}; }
  Quat quat() {
    std::normal_distribution<double> n;
    Quat q{n(engine), n(engine), n(engine), n(engine)};
    const double s = 1.0 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (double& v : q) {
      v *= s;
    }
    return q;
  }
};

// A hand-like set: capsules, boxes and a sphere within a 0.3 m cube.
std::vector<Primitive> random_primitives(Rng& rng) {
  std::vector<Primitive> prims;
  for (int i = 0; i < 3; ++i) {
    prims.push_back(
        capsule(rng.point(0.15), rng.quat(), rng.uniform(0.005, 0.06), rng.uniform(0.0, 0.08)));
  }
  for (int i = 0; i < 2; ++i) {
    prims.push_back(
        box(rng.point(0.15), rng.quat(),
            V3{rng.uniform(0.005, 0.06), rng.uniform(0.005, 0.06), rng.uniform(0.005, 0.06)}));
  }
  prims.push_back(sphere(rng.point(0.15), rng.uniform(0.005, 0.05)));
  return prims;
}

Boxes random_boxes(Rng& rng, std::size_t n, double spread) {
  Boxes b;
  for (std::size_t i = 0; i < n; ++i) {
    b.add(rng.point(spread), rng.quat());
  }
  return b;
}

constexpr std::array<double, 3> kHalf{0.05, 0.025, 0.03};
const V3 kHalfV{0.05, 0.025, 0.03};

bool close(double a, double b, double tol) {
  if (std::isinf(a) || std::isinf(b)) {
    return a == b;
  }
  return std::abs(a - b) <= tol * std::max(1.0, std::max(std::abs(a), std::abs(b)));
}

// Every SIMD path this CPU runs: the dispatched one and each compiled instruction set.
std::vector<Isa> simd_paths() {
  std::vector<Isa> isas{Isa::best};
  for (Isa isa : tbe::kernels::compiled_simd_isas()) {
    if (tbe::kernels::isa_available(isa)) {
      isas.push_back(isa);
    }
  }
  return isas;
}

double single(const Primitive& p, V3 c, const Quat& q, Isa isa = Isa::scalar,
              const std::array<double, 3>& half = kHalf) {
  Boxes b;
  b.add(c, q);
  double out = 0.0;
  box_distance(std::span<const Primitive>(&p, 1), half, b.view(), std::span<double>(&out, 1), isa);
  return out;
}

}  // namespace

TEST_CASE("box_distance: SIMD equals scalar at every length from 0 to 2 x width + 1") {
  Rng rng(11);
  for (Isa isa : simd_paths()) {
    const std::size_t width = tbe::kernels::isa_lanes(isa);
    CAPTURE(tbe::kernels::isa_name(isa));
    for (std::size_t n = 0; n <= 2 * width + 1; ++n) {
      CAPTURE(n);
      const auto prims = random_primitives(rng);
      const Boxes boxes = random_boxes(rng, n, 0.25);
      std::vector<double> scalar(n, -1.0);
      std::vector<double> simd(n, -2.0);
      box_distance_scalar(prims, kHalf, boxes.view(), scalar);
      box_distance(prims, kHalf, boxes.view(), simd, isa);
      for (std::size_t i = 0; i < n; ++i) {
        CHECK(close(simd[i], scalar[i], 1e-12));
      }
    }
  }
}

TEST_CASE("box_distance: SIMD equals scalar on 10^4 random boxes") {
  Rng rng(12);
  for (Isa isa : simd_paths()) {
    CAPTURE(tbe::kernels::isa_name(isa));
    std::size_t checked = 0;
    std::size_t mismatches = 0;
    std::size_t penetrating = 0;
    for (int set = 0; set < 20; ++set) {
      const auto prims = random_primitives(rng);
      const Boxes boxes = random_boxes(rng, 500, 0.3);
      std::vector<double> scalar(boxes.size());
      std::vector<double> simd(boxes.size());
      box_distance_scalar(prims, kHalf, boxes.view(), scalar);
      box_distance(prims, kHalf, boxes.view(), simd, isa);
      for (std::size_t i = 0; i < boxes.size(); ++i) {
        ++checked;
        penetrating += scalar[i] <= 0.0 ? 1 : 0;
        mismatches += close(simd[i], scalar[i], 1e-12) ? 0 : 1;
      }
    }
    CHECK(checked == 10000);
    CHECK(mismatches == 0);
    // Both regimes are exercised.
    CHECK(penetrating > 500);
    CHECK(penetrating < 9500);
  }
}

TEST_CASE("box_distance: every primitive type against the independent oracle") {
  Rng rng(13);
  const std::vector<Isa> paths = simd_paths();
  for (PrimitiveType type : {PrimitiveType::sphere, PrimitiveType::capsule, PrimitiveType::box}) {
    CAPTURE(static_cast<int>(type));
    const int cases = type == PrimitiveType::box ? 1500 : 10000;
    int separated = 0;
    int failures = 0;
    for (int k = 0; k < cases; ++k) {
      Primitive p;
      const V3 size{rng.uniform(0.003, 0.06), rng.uniform(0.0, 0.1), rng.uniform(0.003, 0.06)};
      if (type == PrimitiveType::sphere) {
        p = sphere(rng.point(0.05), size.x);
      } else if (type == PrimitiveType::capsule) {
        p = capsule(rng.point(0.05), rng.quat(), size.x, size.y);
      } else {
        p = box(rng.point(0.05), rng.quat(), V3{size.x, std::max(size.y, 0.003), size.z});
      }
      const V3 c = rng.point(type == PrimitiveType::sphere ? 0.1 : 0.15);
      const Quat q = rng.quat();
      const double expected = oracle(p, c, q, kHalfV);
      separated += expected > 0.0 ? 1 : 0;
      const double got = single(p, c, q);
      const bool ok = close(got, expected, 1e-12);
      failures += ok ? 0 : 1;
      if (!ok && failures < 5) {
        CAPTURE(k);
        CHECK(got == doctest::Approx(expected).epsilon(1e-12));
      }
      // The SIMD paths agree on the single box too (a tail-only batch).
      for (Isa isa : paths) {
        CHECK(close(single(p, c, q, isa), got, 1e-12));
      }
    }
    MESSAGE("type " << static_cast<int>(type) << ": " << cases << " cases, " << separated
                    << " separated, " << failures << " off the oracle by more than 1e-12");
    CHECK(failures == 0);
    CHECK(separated > cases / 10);
    CHECK(separated < cases - cases / 10);
  }
}

TEST_CASE("box_distance: analytic cases") {
  const std::array<double, 3> half{0.1, 0.2, 0.3};
  const V3 origin{0.0, 0.0, 0.0};
  for (Isa isa : {Isa::scalar, Isa::best}) {
    CAPTURE(tbe::kernels::isa_name(isa));
    SUBCASE("sphere above a face, off a corner, inside") {
      CHECK(single(sphere({0.05, -0.1, 0.5}, 0.05), origin, kIdentity, isa, half) ==
            doctest::Approx(0.15).epsilon(1e-14));
      CHECK(single(sphere({0.4, 0.6, 0.7}, 0.01), origin, kIdentity, isa, half) ==
            doctest::Approx(std::sqrt(0.09 + 0.16 + 0.16) - 0.01).epsilon(1e-14));
      CHECK(single(sphere({0.0, 0.0, 0.25}, 0.01), origin, kIdentity, isa, half) ==
            doctest::Approx(-0.05 - 0.01).epsilon(1e-14));
    }
    SUBCASE("sphere against a rotated, shifted box") {
      // Box turned 90 degrees about z: its 0.2 half-size now lies along world x.
      const Quat qz = axis_angle({0, 0, 1}, kPi / 2);
      CHECK(single(sphere({1.0 + 0.5, 2.0, 3.0}, 0.1), {1.0, 2.0, 3.0}, qz, isa, half) ==
            doctest::Approx(0.5 - 0.2 - 0.1).epsilon(1e-13));
      CHECK(single(sphere({1.0, 2.0 + 0.5, 3.0}, 0.1), {1.0, 2.0, 3.0}, qz, isa, half) ==
            doctest::Approx(0.5 - 0.1 - 0.1).epsilon(1e-13));
    }
    SUBCASE("capsule parallel to an edge") {
      // Axis along world x at y = 0.3, z = 0.5: closest to the edge y = 0.2, z = 0.3.
      const Quat along_x = axis_angle({0, 1, 0}, kPi / 2);
      CHECK(single(capsule({0.0, 0.3, 0.5}, along_x, 0.02, 0.5), origin, kIdentity, isa, half) ==
            doctest::Approx(std::sqrt(0.01 + 0.04) - 0.02).epsilon(1e-13));
      // Shifted along the edge past the box's end: distance to the corner region is the same
      // as long as the segment still spans x in [-0.1, 0.1]...
      CHECK(single(capsule({0.55, 0.3, 0.5}, along_x, 0.02, 0.5), origin, kIdentity, isa, half) ==
            doctest::Approx(std::sqrt(0.01 + 0.04) - 0.02).epsilon(1e-13));
      // ... and grows once the segment's end passes the corner (end at x = 0.15).
      CHECK(single(capsule({0.65, 0.3, 0.5}, along_x, 0.02, 0.5), origin, kIdentity, isa, half) ==
            doctest::Approx(std::sqrt(0.0025 + 0.01 + 0.04) - 0.02).epsilon(1e-13));
    }
    SUBCASE("capsule crossing over a face diagonally, and through the box") {
      const Quat diag = axis_angle({1, -1, 0}, kPi / 2);  // axis in the x-y plane, diagonal
      CHECK(single(capsule({0.0, 0.0, 0.4}, diag, 0.01, 1.0), origin, kIdentity, isa, half) ==
            doctest::Approx(0.1 - 0.01).epsilon(1e-13));
      CHECK(single(capsule({0.0, 0.0, 0.0}, diag, 0.01, 1.0), origin, kIdentity, isa, half) ==
            doctest::Approx(-0.01).epsilon(1e-13));
      // End point inside at depth 0.05 below the top face.
      CHECK(single(capsule({0.0, 0.0, 0.45}, kIdentity, 0.01, 0.2), origin, kIdentity, isa, half) ==
            doctest::Approx(-0.05 - 0.01).epsilon(1e-13));
    }
    SUBCASE("box-box: face-face, edge-edge, vertex-vertex, contained") {
      const std::array<double, 3> cube{0.1, 0.1, 0.1};
      const V3 cube_v{0.1, 0.1, 0.1};
      CHECK(single(box({0.05, 0.02, 0.35}, kIdentity, cube_v), origin, kIdentity, isa, cube) ==
            doctest::Approx(0.15).epsilon(1e-13));
      // Crossed edges: the target cube stands on an edge along x (turned 45 deg about x), the
      // primitive cube hangs above on an edge along y (turned 45 deg about y).
      const double s2 = std::sqrt(2.0);
      const Quat on_x = axis_angle({1, 0, 0}, kPi / 4);
      const Quat on_y = axis_angle({0, 1, 0}, kPi / 4);
      CHECK(single(box({0.0, 0.0, 0.5}, on_y, cube_v), origin, on_x, isa, cube) ==
            doctest::Approx(0.5 - 0.2 * s2).epsilon(1e-13));
      CHECK(single(box({0.3, 0.3, 0.3}, kIdentity, cube_v), origin, kIdentity, isa, cube) ==
            doctest::Approx(0.1 * std::sqrt(3.0)).epsilon(1e-13));
      // A small cube (turned 45 deg about y) fully inside: every vertex has |y| = 0.02, and
      // the vertex (0.01 - 0.02 sqrt 2, y, 0) is 0.08 from the nearest face (y), the deepest.
      const double inside =
          single(box({0.01, 0.0, 0.0}, on_y, V3{0.02, 0.02, 0.02}), origin, kIdentity, isa, cube);
      CHECK(inside == doctest::Approx(-0.08).epsilon(1e-13));
      // Touching faces: 0.
      CHECK(std::abs(single(box({0.0, 0.0, 0.2}, kIdentity, cube_v), origin, kIdentity, isa,
                            cube)) < 1e-15);
    }
  }
}

TEST_CASE("box_distance: invariances and contract") {
  Rng rng(14);
  const auto prims = random_primitives(rng);
  Boxes boxes = random_boxes(rng, 37, 0.25);
  std::vector<double> ref(boxes.size());
  box_distance_scalar(prims, kHalf, boxes.view(), ref);

  SUBCASE("quaternions need not be unit, and q and -q are the same rotation") {
    Boxes scaled = boxes;
    for (std::size_t i = 0; i < scaled.size(); ++i) {
      const double s = i % 2 == 0 ? 3.5 : -0.2;
      scaled.qw[i] *= s;
      scaled.qx[i] *= s;
      scaled.qy[i] *= s;
      scaled.qz[i] *= s;
    }
    std::vector<double> out(boxes.size());
    for (Isa isa : simd_paths()) {
      box_distance(prims, kHalf, scaled.view(), out, isa);
      for (std::size_t i = 0; i < out.size(); ++i) {
        CHECK(close(out[i], ref[i], 1e-12));
      }
    }
  }
  SUBCASE("the result is the minimum over primitives") {
    std::vector<double> per(boxes.size());
    std::vector<double> mins(boxes.size(), std::numeric_limits<double>::infinity());
    for (const Primitive& p : prims) {
      box_distance_scalar(std::span<const Primitive>(&p, 1), kHalf, boxes.view(), per);
      for (std::size_t i = 0; i < per.size(); ++i) {
        mins[i] = std::min(mins[i], per[i]);
      }
    }
    for (std::size_t i = 0; i < ref.size(); ++i) {
      CHECK(mins[i] == ref[i]);
    }
  }
  SUBCASE("degenerate primitives: a zero-length capsule is a sphere, a flat box a rectangle") {
    const V3 c{0.02, -0.05, 0.11};
    const Quat q = rng.quat();
    const Primitive ball = sphere(c, 0.03);
    const Primitive pill = capsule(c, rng.quat(), 0.03, 0.0);
    std::vector<double> a(boxes.size());
    std::vector<double> b(boxes.size());
    for (Isa isa : simd_paths()) {
      box_distance(std::span<const Primitive>(&ball, 1), kHalf, boxes.view(), a, isa);
      box_distance(std::span<const Primitive>(&pill, 1), kHalf, boxes.view(), b, isa);
      for (std::size_t i = 0; i < a.size(); ++i) {
        CHECK(close(a[i], b[i], 1e-12));
      }
      const Primitive flat = box(c, q, V3{0.04, 0.0, 0.02});
      box_distance(std::span<const Primitive>(&flat, 1), kHalf, boxes.view(), a, isa);
      for (std::size_t i = 0; i < a.size(); ++i) {
        CHECK(close(a[i], oracle(flat, boxes.centre(i), boxes.quat(i), kHalfV), 1e-12));
      }
    }
  }
  SUBCASE("no primitives: +infinity") {
    std::vector<double> out(boxes.size(), 0.0);
    box_distance(std::span<const Primitive>(), kHalf, boxes.view(), out);
    for (double v : out) {
      CHECK(v == std::numeric_limits<double>::infinity());
    }
  }
  SUBCASE("argument errors") {
    std::vector<double> out(boxes.size());
    std::vector<double> wrong(boxes.size() + 1);
    CHECK_THROWS_AS(box_distance(prims, kHalf, boxes.view(), wrong), std::invalid_argument);
    BoxPoses short_view = boxes.view();
    short_view.qz = short_view.qz.subspan(1);
    CHECK_THROWS_AS(box_distance(prims, kHalf, short_view, out), std::invalid_argument);
    CHECK_THROWS_AS(box_distance(prims, {0.1, -0.1, 0.1}, boxes.view(), out),
                    std::invalid_argument);
    CHECK_THROWS_AS(box_distance_scalar(prims, {0.1, std::nan(""), 0.1}, boxes.view(), out),
                    std::invalid_argument);
    auto bad = prims;
    bad[0].mat[0] = 2.0;
    CHECK_THROWS_AS(box_distance(bad, kHalf, boxes.view(), out), std::invalid_argument);
    bad = prims;
    bad[1].size[0] = -0.01;
    CHECK_THROWS_AS(box_distance(bad, kHalf, boxes.view(), out), std::invalid_argument);
    bad = prims;
    bad[2].pos[1] = std::numeric_limits<double>::infinity();
    CHECK_THROWS_AS(box_distance(bad, kHalf, boxes.view(), out), std::invalid_argument);
    bad = prims;
    for (double& v : bad[0].mat) {
      v = -v;  // a reflection
    }
    CHECK_THROWS_AS(box_distance(bad, kHalf, boxes.view(), out), std::invalid_argument);
    bad = prims;
    bad[0].type = static_cast<PrimitiveType>(7);
    CHECK_THROWS_AS(box_distance_scalar(bad, kHalf, boxes.view(), out), std::invalid_argument);
    for (Isa isa : tbe::kernels::compiled_simd_isas()) {
      if (!tbe::kernels::isa_available(isa)) {
        CHECK_THROWS_AS(box_distance(prims, kHalf, boxes.view(), out, isa), std::invalid_argument);
      }
    }
  }
}
