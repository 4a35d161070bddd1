// Kernel 5 (hand-side primitives to N boxes): SIMD against the scalar reference in the same run.
//
// "panda": the real hand-side set of scenes/panda_box.xml (every geom of link5, link6, link7,
// hand, left_finger, right_finger; capsules there) at the home keyframe. "mixed": a hand side
// with boxes too (3 boxes, 3 capsules, 1 sphere), for the box-box path. Box poses: the scene's
// box (half-sizes from box_geom) with centres uniform within 0.12 m of the hand-side centroid and
// uniform random orientations, so that most boxes are within a few centimetres of some primitive
// (the planner's near-contact regime; far boxes are culled and cheaper). Counters: items/s = boxes
// per second. Compare the SIMD and scalar rows of one run (same machine, same data); with
// --benchmark_repetitions=N the "min" rows are the least disturbed by other load.
//
// BM_ObjectDistance (issue 34): the same panda hand side and poses against objects of every other
// geom type (object_distance), each about the box's size: a standing cylinder, a sphere, a
// capsule, an ellipsoid, a wedge (a convex mesh of 6 points), a 40-point random hull, a box off
// its body origin (the object kernel's box path), and a bottle of two cylinders (a union).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <random>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"
#include "tbe/engine/rollouts/rollout_pool.hpp"
#include "tbe/engine/task/scenario.hpp"
#include "tbe/kernels/box_distance.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace {

using tbe::kernels::Isa;
using tbe::kernels::ObjectGeom;
using tbe::kernels::ObjectShape;
using tbe::kernels::Primitive;
using tbe::kernels::PrimitiveType;
using tbe::kernels::ShapeType;

struct HandSide {
  std::vector<Primitive> primitives;
  std::array<double, 3> half{};
  std::array<double, 3> centroid{};
};

HandSide panda_hand_side() {
  // The engine's own conversion of the hand-side geoms (PandaRollouts::primitives_for_state).
  const tbe::PandaScene scene =
      tbe::PandaScene::load(std::filesystem::path(TBE_SCENE_DIR) / "panda_box.xml");
  tbe::RolloutPool pool(scene.model, 1);
  tbe::PandaRollouts rollouts(scene, pool);
  HandSide h;
  h.half = scene.index.object.bound_half;
  h.primitives.resize(rollouts.primitive_count());
  rollouts.primitives_for_state(tbe::home_state(scene), h.primitives);
  for (const Primitive& p : h.primitives) {
    for (int i = 0; i < 3; ++i) h.centroid[i] += p.pos[i];
  }
  for (double& c : h.centroid) {
    c /= static_cast<double>(h.primitives.size());
  }
  return h;
}

// Boxes, capsules and a sphere along a short chain, about hand-sized.
HandSide mixed_hand_side() {
  HandSide h;
  h.half = {0.05, 0.025, 0.03};
  auto rot = [](double angle, Primitive& p) {  // about the axis (1, 1, 0) / sqrt 2
    const double c = std::cos(angle);
    const double s = std::sin(angle);
    const double k = 1.0 / std::sqrt(2.0);
    const double x = k;
    const double y = k;
    const double t = 1.0 - c;
    const double m[9] = {t * x * x + c, t * x * y, s * y, t * x * y, t * y * y + c,
                         -s * x,        -s * y,    s * x, c};
    for (int i = 0; i < 9; ++i) {
      p.mat[i] = m[i];
    }
  };
  const double sizes[7][3] = {{0.04, 0.05, 0.0}, {0.04, 0.03, 0.05},  {0.03, 0.03, 0.0},
                              {0.025, 0.0, 0.0}, {0.02, 0.09, 0.025}, {0.01, 0.008, 0.025},
                              {0.009, 0.02, 0.0}};
  const PrimitiveType types[7] = {
      PrimitiveType::capsule, PrimitiveType::box, PrimitiveType::capsule, PrimitiveType::sphere,
      PrimitiveType::box,     PrimitiveType::box, PrimitiveType::capsule};
  for (int k = 0; k < 7; ++k) {
    Primitive p;
    p.type = types[k];
    for (int i = 0; i < 3; ++i) {
      p.size[i] = sizes[k][i];
    }
    p.pos[0] = 0.5 + 0.01 * k;
    p.pos[1] = 0.005 * k;
    p.pos[2] = 0.45 - 0.04 * k;
    rot(0.35 * k, p);
    h.primitives.push_back(p);
    for (int i = 0; i < 3; ++i) {
      h.centroid[i] += p.pos[i] / 7.0;
    }
  }
  return h;
}

const HandSide& hand_side(bool mixed) {
  static const HandSide panda = panda_hand_side();
  static const HandSide other = mixed_hand_side();
  return mixed ? other : panda;
}

struct Poses {
  std::vector<double> x, y, z, qw, qx, qy, qz;
};

Poses poses_near(const HandSide& h, std::size_t n) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.12, 0.12);
  std::normal_distribution<double> g;
  Poses p;
  for (std::size_t i = 0; i < n; ++i) {
    p.x.push_back(h.centroid[0] + u(rng));
    p.y.push_back(h.centroid[1] + u(rng));
    p.z.push_back(h.centroid[2] + u(rng));
    std::array<double, 4> q{g(rng), g(rng), g(rng), g(rng)};
    const double s = 1.0 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    p.qw.push_back(q[0] * s);
    p.qx.push_back(q[1] * s);
    p.qy.push_back(q[2] * s);
    p.qz.push_back(q[3] * s);
  }
  return p;
}

// Runs kernel(poses, out) over distinct pose sets near the hand side h, cycled through, about
// 2^14 poses in all: the kernel never sees the same data twice in a row in the planner, and
// repeating one small set would let the branch predictor learn the scalar path's branches.
template <class Kernel>
void run_poses(benchmark::State& state, Isa isa, const HandSide& h, const Kernel& kernel) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const std::size_t n_sets = std::max<std::size_t>(1, 16384 / std::max<std::size_t>(n, 1));
  const Poses p = poses_near(h, n * n_sets);
  std::vector<tbe::kernels::BoxPoses> views;
  for (std::size_t k = 0; k < n_sets; ++k) {
    const std::size_t o = k * n;
    auto col = [&](const std::vector<double>& c) {
      return std::span<const double>(c).subspan(o, n);
    };
    views.push_back({col(p.x), col(p.y), col(p.z), col(p.qw), col(p.qx), col(p.qy), col(p.qz)});
  }
  std::vector<double> out(n);
  std::size_t k = 0;
  for (auto _ : state) {
    kernel(views[k], out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
    k = k + 1 == n_sets ? 0 : k + 1;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(n));
  state.SetLabel(std::string(isa == Isa::best ? tbe::kernels::dispatched_isa_name()
                                              : tbe::kernels::isa_name(isa)) +
                 ", " + std::to_string(h.primitives.size()) + " primitives");
}

void BM_BoxDistance(benchmark::State& state, Isa isa, bool mixed) {
  const HandSide& h = hand_side(mixed);
  run_poses(state, isa, h, [&](const tbe::kernels::BoxPoses& poses, std::vector<double>& out) {
    tbe::kernels::box_distance(h.primitives, h.half, poses, out, isa);
  });
}

ObjectGeom geom(ShapeType type, std::array<double, 3> size, std::array<double, 3> pos = {}) {
  ObjectGeom g;
  g.type = type;
  g.size = size;
  g.pos = pos;
  return g;
}

// The objects of the BM_ObjectDistance rows, by name.
std::vector<std::pair<std::string, ObjectShape>> bench_objects() {
  std::vector<std::pair<std::string, ObjectShape>> out;
  const auto add = [&out](const char* name, std::vector<ObjectGeom> geoms) {
    out.emplace_back(name, ObjectShape(std::move(geoms)));
  };
  add("cylinder", {geom(ShapeType::cylinder, {0.03, 0.06, 0.0})});
  add("sphere", {geom(ShapeType::sphere, {0.04, 0.0, 0.0})});
  add("capsule", {geom(ShapeType::capsule, {0.03, 0.04, 0.0})});
  add("ellipsoid", {geom(ShapeType::ellipsoid, {0.05, 0.03, 0.04})});
  ObjectGeom wedge = geom(ShapeType::convex, {});
  for (const double z : {-0.03, 0.03}) {
    wedge.vertices.insert(wedge.vertices.end(),
                          {-0.05, -0.025, z, 0.05, -0.025, z, -0.05, 0.025, z});
  }
  add("wedge", {wedge});
  ObjectGeom cloud = geom(ShapeType::convex, {});
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.04, 0.04);
  for (int i = 0; i < 40; ++i) {
    cloud.vertices.insert(cloud.vertices.end(), {u(rng), u(rng), u(rng)});
  }
  add("hull40", {cloud});
  add("box_offset", {geom(ShapeType::box, {0.05, 0.025, 0.03}, {0.0, 0.0, 0.01})});
  add("bottle", {geom(ShapeType::cylinder, {0.035, 0.06, 0.0}),
                 geom(ShapeType::cylinder, {0.012, 0.03, 0.0}, {0.0, 0.0, 0.09})});
  return out;
}

void BM_ObjectDistance(benchmark::State& state, Isa isa, const ObjectShape& shape) {
  const HandSide& h = hand_side(false);
  run_poses(state, isa, h, [&](const tbe::kernels::ObjectPoses& poses, std::vector<double>& out) {
    tbe::kernels::object_distance(h.primitives, shape, poses, out, isa);
  });
}

double min_of(const std::vector<double>& v) {
  return *std::min_element(v.begin(), v.end());
}

// Rows: scalar, the dispatched SIMD set ("simd"), and each compiled SIMD set this CPU runs;
// each with a "min" statistic over repetitions (robust on a shared machine).
const bool registered = [] {
  std::vector<std::pair<std::string, Isa>> paths{{"scalar", Isa::scalar}, {"simd", Isa::best}};
  for (Isa isa : tbe::kernels::compiled_simd_isas()) {
    if (tbe::kernels::isa_available(isa)) {
      paths.emplace_back(tbe::kernels::isa_name(isa), isa);
    }
  }
  static const std::vector<std::pair<std::string, ObjectShape>> objects = bench_objects();
  for (const auto& [object, shape] : objects) {
    // Scalar and the dispatched set only: the per-set rows are the box's.
    for (const auto& [name, isa] : {paths[0], paths[1]}) {
      const std::string label = "BM_ObjectDistance/" + object + "_" + name;
      benchmark::RegisterBenchmark(label.c_str(),
                                   [isa = isa, &shape = shape](benchmark::State& state) {
                                     BM_ObjectDistance(state, isa, shape);
                                   })
          ->Arg(15)
          ->Arg(100)
          ->Arg(1000)
          ->ComputeStatistics("min", min_of);
    }
  }
  for (bool mixed : {false, true}) {
    for (const auto& [name, isa] : paths) {
      const std::string label =
          std::string("BM_BoxDistance/") + (mixed ? "mixed_" : "panda_") + name;
      benchmark::RegisterBenchmark(
          label.c_str(),
          [isa = isa, mixed](benchmark::State& state) { BM_BoxDistance(state, isa, mixed); })
          ->Arg(15)
          ->Arg(100)
          ->Arg(1000)
          ->ComputeStatistics("min", min_of);
    }
  }
  return true;
}();

}  // namespace
