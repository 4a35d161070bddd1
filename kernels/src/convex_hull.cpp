// Incremental 3D convex hull (see convex_hull.hpp).

#include "convex_hull.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <unordered_set>
#include <vector>

namespace tbe::kernels::detail {
namespace {

using P3 = std::array<double, 3>;

P3 sub(const P3& a, const P3& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
double dot(const P3& a, const P3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
P3 cross(const P3& a, const P3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const P3& a) {
  return std::sqrt(dot(a, a));
}

struct Face {
  int v[3];
  P3 n;  // unit outward normal
  double d = 0.0;
  bool alive = true;
};

}  // namespace

std::optional<ObjectShape::Hull> convex_hull(std::span<const double> points, std::string& why) {
  const std::size_t count = points.size() / 3;
  if (count < 4) {
    why = "a convex geom needs at least 4 points, has " + std::to_string(count);
    return std::nullopt;
  }
  std::vector<P3> p(count);
  for (std::size_t i = 0; i < count; ++i) {
    p[i] = {points[3 * i], points[3 * i + 1], points[3 * i + 2]};
  }
  P3 lo = p[0];
  P3 hi = p[0];
  for (const P3& q : p) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], q[k]);
      hi[k] = std::max(hi[k], q[k]);
    }
  }
  const double extent = norm(sub(hi, lo));
  const double eps = 1e-10 * extent;
  // First tetrahedron: an extreme point, the farthest from it, the farthest from their line,
  // the farthest from their plane.
  int i0 = 0;
  for (std::size_t i = 1; i < count; ++i) {
    if (p[i] < p[static_cast<std::size_t>(i0)]) {
      i0 = static_cast<int>(i);
    }
  }
  const auto farthest = [&](const auto& measure) {
    int best = -1;
    double best_value = -1.0;
    for (std::size_t i = 0; i < count; ++i) {
      const double m = measure(p[i]);
      if (m > best_value) {
        best_value = m;
        best = static_cast<int>(i);
      }
    }
    return std::pair<int, double>(best, best_value);
  };
  const P3 a = p[static_cast<std::size_t>(i0)];
  const auto [i1, d1] = farthest([&](const P3& q) { return norm(sub(q, a)); });
  if (!(d1 > eps) || !(extent > 0.0)) {
    why = "points are coincident";
    return std::nullopt;
  }
  const P3 b = p[static_cast<std::size_t>(i1)];
  const P3 ab = sub(b, a);
  const auto [i2, d2] =
      farthest([&](const P3& q) { return norm(cross(ab, sub(q, a))) / norm(ab); });
  if (!(d2 > eps)) {
    why = "points are collinear";
    return std::nullopt;
  }
  const P3 c = p[static_cast<std::size_t>(i2)];
  P3 n0 = cross(ab, sub(c, a));
  const double n0_len = norm(n0);
  n0 = {n0[0] / n0_len, n0[1] / n0_len, n0[2] / n0_len};
  const auto [i3, d3] = farthest([&](const P3& q) { return std::abs(dot(n0, sub(q, a))); });
  if (!(d3 > eps)) {
    why = "points are coplanar";
    return std::nullopt;
  }
  const P3 e = p[static_cast<std::size_t>(i3)];
  const P3 interior = {(a[0] + b[0] + c[0] + e[0]) / 4.0, (a[1] + b[1] + c[1] + e[1]) / 4.0,
                       (a[2] + b[2] + c[2] + e[2]) / 4.0};

  std::vector<Face> faces;
  const auto add_face = [&](int u, int v, int w) {
    Face f;
    f.v[0] = u;
    f.v[1] = v;
    f.v[2] = w;
    const P3& pu = p[static_cast<std::size_t>(u)];
    P3 n = cross(sub(p[static_cast<std::size_t>(v)], pu), sub(p[static_cast<std::size_t>(w)], pu));
    if (dot(n, sub(interior, pu)) > 0.0) {  // the interior must be behind every face
      std::swap(f.v[1], f.v[2]);
      n = {-n[0], -n[1], -n[2]};
    }
    const double len = norm(n);
    f.n = {n[0] / len, n[1] / len, n[2] / len};
    f.d = dot(f.n, pu);
    faces.push_back(f);
  };
  add_face(i0, i1, i2);
  add_face(i0, i1, i3);
  add_face(i0, i2, i3);
  add_face(i1, i2, i3);

  // The other points, farthest from the interior first (most inner points then see no face).
  std::vector<int> order;
  for (std::size_t i = 0; i < count; ++i) {
    const int k = static_cast<int>(i);
    if (k != i0 && k != i1 && k != i2 && k != i3) {
      order.push_back(k);
    }
  }
  std::stable_sort(order.begin(), order.end(), [&](int u, int v) {
    return norm(sub(p[static_cast<std::size_t>(u)], interior)) >
           norm(sub(p[static_cast<std::size_t>(v)], interior));
  });
  const auto key = [count](int u, int v) {
    return static_cast<std::uint64_t>(u) * static_cast<std::uint64_t>(count) +
           static_cast<std::uint64_t>(v);
  };
  std::vector<std::size_t> visible;
  std::unordered_set<std::uint64_t> directed;
  for (const int k : order) {
    const P3& q = p[static_cast<std::size_t>(k)];
    visible.clear();
    for (std::size_t f = 0; f < faces.size(); ++f) {
      if (faces[f].alive && dot(faces[f].n, q) - faces[f].d > eps) {
        visible.push_back(f);
      }
    }
    if (visible.empty()) {
      continue;
    }
    directed.clear();
    for (const std::size_t f : visible) {
      for (int j = 0; j < 3; ++j) {
        directed.insert(key(faces[f].v[j], faces[f].v[(j + 1) % 3]));
      }
    }
    // Horizon: edges of visible faces whose twin belongs to a face that stays.
    std::vector<std::array<int, 2>> horizon;
    for (const std::size_t f : visible) {
      faces[f].alive = false;
      for (int j = 0; j < 3; ++j) {
        const int u = faces[f].v[j];
        const int v = faces[f].v[(j + 1) % 3];
        if (directed.count(key(v, u)) == 0) {
          horizon.push_back({u, v});
        }
      }
    }
    for (const auto& edge : horizon) {
      add_face(edge[0], edge[1], k);
    }
    // A closed hull of V vertices has 2 V - 4 faces; far more means the rounding broke it.
    if (faces.size() > 8 * count + 64 &&
        2 * static_cast<std::size_t>(
                std::count_if(faces.begin(), faces.end(), [](const Face& f) { return f.alive; })) >
            4 * count + 16) {
      why = "the hull's construction failed (points too close to degenerate)";
      return std::nullopt;
    }
    if (faces.size() > 64 &&
        2 * static_cast<std::size_t>(
                std::count_if(faces.begin(), faces.end(), [](const Face& f) { return f.alive; })) <
            faces.size()) {
      faces.erase(
          std::remove_if(faces.begin(), faces.end(), [](const Face& f) { return !f.alive; }),
          faces.end());
    }
  }

  ObjectShape::Hull hull;
  std::vector<int> remap(count, -1);
  for (const Face& f : faces) {
    if (!f.alive) {
      continue;
    }
    for (const int v : f.v) {
      if (remap[static_cast<std::size_t>(v)] < 0) {
        remap[static_cast<std::size_t>(v)] = static_cast<int>(hull.vertices.size() / 3);
        const P3& q = p[static_cast<std::size_t>(v)];
        hull.vertices.insert(hull.vertices.end(), q.begin(), q.end());
      }
      hull.triangles.push_back(remap[static_cast<std::size_t>(v)]);
    }
    hull.planes.insert(hull.planes.end(), {f.n[0], f.n[1], f.n[2], f.d});
  }
  return hull;
}

}  // namespace tbe::kernels::detail
