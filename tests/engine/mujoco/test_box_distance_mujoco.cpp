// Kernel 5 against MuJoCo 2.2's own collision detection.
//
// MuJoCo 2.2 has no distance query (mj_geomDistance came later). With a margin on the geoms,
// mj_collision reports every pair closer than the margin, with mjContact::dist the signed
// distance its pair routine computed. We give the box and the hand-side geoms a 0.05 m margin,
// place the box at 10^4 random poses near the hand, and compare, per (box, hand geom) pair, the
// smallest reported dist with the kernel run on that one primitive:
//  * sphere-box (mjc_SphereBox) and capsule-box (mjc_CapsuleBox: it picks a point on the capsule
//    segment and calls the sphere-box routine there) report exact Euclidean distances: every pair
//    MuJoCo reports as separated must match to 1e-6 m, every pair it reports penetrating must be
//    <= 0 for the kernel, and every pair it does not report must be at least the margin away.
//  * box-box (mjc_BoxBox) is a separating-axis routine, and in 2.2.2 it is not a distance:
//    - when its best axis is a face normal ("face path") it reports exactly HALF the signed
//      distance, for separated and penetrating pairs alike (measured here; its source reads
//      con.dist from the contact point's height after halving it to place the point mid-way);
//      the kernel must equal 2 x MuJoCo there, to 1e-6;
//    - when its best axis is an edge-edge cross product ("edge path") and the closest points are
//      separated along that axis (crossed edges), it is exact: kernel = MuJoCo to 1e-6;
//    - when the closest points are not separated along any of the 15 axes (vertex or edge off the
//      other box's faces; "off-axis"), MuJoCo's number is neither the distance nor a bound (seen
//      both below and above it), so only the kernel's own bound is checked: it is at least the
//      best separating-axis separation (computed here, independently of the kernel).
//    Which path MuJoCo takes and whether a pair is off-axis is decided here from the boxes alone
//    (pairs where the face and edge separations tie to 1e-9 are left out); the counts print.
// The scene test runs on scenes/panda_box.xml (hand side: capsules only there); the inline world
// below adds boxes and spheres to the hand side so that every routine is exercised.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <doctest/doctest.h>
#include <mujoco/mujoco.h>

#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/kernels/box_distance.hpp"

namespace {

using tbe::kernels::BoxPoses;
using tbe::kernels::Primitive;
using tbe::kernels::PrimitiveType;

constexpr double kMargin = 0.05;  // m, MuJoCo geom margin used to see separated pairs
constexpr double kTol = 1e-6;     // m

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};

// The hand-side geoms: every geom of the bodies link5, link6, link7, hand, left_finger,
// right_finger.
std::vector<int> hand_side_geoms(const mjModel& m) {
  std::vector<int> geoms;
  for (const char* name : {"link5", "link6", "link7", "hand", "left_finger", "right_finger"}) {
    const int body = mj_name2id(&m, mjOBJ_BODY, name);
    REQUIRE_MESSAGE(body >= 0, "body " << name << " missing");
    for (int g = 0; g < m.ngeom; ++g) {
      if (m.geom_bodyid[g] == body) {
        geoms.push_back(g);
      }
    }
  }
  return geoms;
}

// Geom g as a kernel primitive, from the world pose after mj_kinematics.
Primitive to_primitive(const mjModel& m, const mjData& d, int g) {
  Primitive p;
  switch (m.geom_type[g]) {
    case mjGEOM_SPHERE:
      p.type = PrimitiveType::sphere;
      break;
    case mjGEOM_CAPSULE:
      p.type = PrimitiveType::capsule;
      break;
    case mjGEOM_BOX:
      p.type = PrimitiveType::box;
      break;
    default:
      FAIL("hand-side geom " << g << " has type " << m.geom_type[g]
                             << ", which the kernel does not model");
  }
  std::copy_n(m.geom_size + 3 * g, 3, p.size);
  std::copy_n(d.geom_xpos + 3 * g, 3, p.pos);
  std::copy_n(d.geom_xmat + 9 * g, 9, p.mat);
  return p;
}

// An oriented box: centre, axes (columns of the rotation), half-sizes.
struct OBox {
  std::array<double, 3> c{};
  std::array<std::array<double, 3>, 3> axis{};
  std::array<double, 3> half{};
};

OBox obox(const double* pos, const double* mat, const double* half) {
  OBox b;
  for (int i = 0; i < 3; ++i) {
    b.c[i] = pos[i];
    b.half[i] = half[i];
    for (int k = 0; k < 3; ++k) {
      b.axis[k][i] = mat[3 * i + k];
    }
  }
  return b;
}

// The best separating-axis separation of two boxes, split into face normals and edge crosses.
struct Separation {
  double face = -std::numeric_limits<double>::infinity();
  double edge = -std::numeric_limits<double>::infinity();
  double best() const { return std::max(face, edge); }
};

double dot3(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// Separation of the two boxes along axis n (unit).
double separation_along(const OBox& a, const OBox& b, const std::array<double, 3>& n) {
  const std::array<double, 3> delta{b.c[0] - a.c[0], b.c[1] - a.c[1], b.c[2] - a.c[2]};
  double ra = 0.0;
  double rb = 0.0;
  for (int k = 0; k < 3; ++k) {
    ra += a.half[k] * std::abs(dot3(a.axis[k], n));
    rb += b.half[k] * std::abs(dot3(b.axis[k], n));
  }
  return std::abs(dot3(delta, n)) - ra - rb;
}

// Largest separation of the two boxes along the 15 separating axes (a lower bound of their
// distance when positive, equal to it exactly when the closest points differ along such an axis).
Separation sat_separation(const OBox& a, const OBox& b) {
  Separation s;
  for (int i = 0; i < 3; ++i) {
    s.face = std::max(s.face, separation_along(a, b, a.axis[i]));
    s.face = std::max(s.face, separation_along(a, b, b.axis[i]));
    for (int j = 0; j < 3; ++j) {
      const auto& u = a.axis[i];
      const auto& v = b.axis[j];
      std::array<double, 3> n{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                              u[0] * v[1] - u[1] * v[0]};
      const double len = std::sqrt(dot3(n, n));
      if (len > 1e-6) {
        for (double& x : n) {
          x /= len;
        }
        s.edge = std::max(s.edge, separation_along(a, b, n));
      }
    }
  }
  return s;
}

struct Stats {
  int reported_separated = 0;    // MuJoCo dist in (0, margin), kernel = MuJoCo to 1e-6
  int reported_penetrating = 0;  // MuJoCo dist <= 0, kernel must be <= 0
  int not_reported = 0;          // kernel must be >= margin
  double max_error = 0.0;        // over the exact comparisons, m
  // box-box only (see the file comment)
  int face_path_half = 0;              // kernel = 2 x MuJoCo to 1e-6
  int off_axis = 0;                    // MuJoCo not comparable; kernel >= separating-axis bound
  int ambiguous = 0;                   // touching, or face and edge separations tie
  double max_error_half = 0.0;         // max |kernel - 2 x MuJoCo| on the face path, m
  int off_axis_missed = 0;             // off-axis, closer than the margin, not reported by MuJoCo
  int off_axis_false_penetration = 0;  // off-axis (disjoint), reported penetrating by MuJoCo
};

// One box-box pair (see the file comment): kernel value kd, MuJoCo's smallest dist md (inf if it
// reported none), the separating-axis separations.
void compare_box_pair(double kd, double md, const Separation& sep, Stats& s) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  // The kernel is never below a separating-axis bound, whatever MuJoCo says.
  CHECK(kd >= sep.best() - 1e-12);
  if (std::abs(sep.best()) <= 1e-9 || std::abs(sep.face - sep.edge) <= 1e-9) {
    ++s.ambiguous;  // touching, or MuJoCo's path undecidable here
    return;
  }
  if (sep.best() < 0.0) {
    // No separating axis: the boxes overlap. Both must say so.
    ++s.reported_penetrating;
    CHECK(kd <= 1e-12);
    CHECK(md <= 0.0);
    return;
  }
  if (md == inf && kd >= kMargin - kTol) {
    ++s.not_reported;  // beyond the margin for both
    return;
  }
  if (std::abs(kd - sep.best()) > 1e-9) {
    // Disjoint, closest points off the 15 axes: MuJoCo 2.2.2's value is not comparable.
    ++s.off_axis;
    if (md == inf) {
      s.off_axis_missed += kd < kMargin ? 1 : 0;
    } else if (md <= 0.0) {
      ++s.off_axis_false_penetration;
    }
    return;
  }
  CHECK(md != inf);  // on-axis and within the margin: MuJoCo must see it
  if (sep.face > sep.edge) {
    ++s.face_path_half;
    s.max_error_half = std::max(s.max_error_half, std::abs(kd - 2.0 * md));
    CHECK(std::abs(kd - 2.0 * md) <= kTol);
    return;
  }
  ++s.reported_separated;
  s.max_error = std::max(s.max_error, std::abs(kd - md));
  CHECK(std::abs(kd - md) <= kTol);
}

// Places the box at the given poses (arm fixed at the current qpos) and compares, pair by pair.
void compare(mjModel* m, mjData* d, int box_geom, int box_qpos, const std::vector<int>& hand,
             const BoxPoses& poses, std::array<Stats, 3>& stats) {
  const std::size_t n = poses.x.size();
  const std::array<double, 3> half{m->geom_size[3 * box_geom], m->geom_size[3 * box_geom + 1],
                                   m->geom_size[3 * box_geom + 2]};
  mj_kinematics(m, d);
  std::vector<Primitive> prims;
  for (int g : hand) {
    prims.push_back(to_primitive(*m, *d, g));
  }
  // Kernel: each primitive alone over all poses (SIMD), and the minimum over all of them.
  std::vector<std::vector<double>> per(prims.size(), std::vector<double>(n));
  for (std::size_t k = 0; k < prims.size(); ++k) {
    tbe::kernels::box_distance(std::span<const Primitive>(&prims[k], 1), half, poses, per[k]);
  }
  std::vector<double> all(n);
  tbe::kernels::box_distance(prims, half, poses, all);
  std::vector<double> all_scalar(n);
  tbe::kernels::box_distance_scalar(prims, half, poses, all_scalar);

  std::vector<double> mj_dist(hand.size());
  for (std::size_t i = 0; i < n; ++i) {
    double* q = d->qpos + box_qpos;
    q[0] = poses.x[i];
    q[1] = poses.y[i];
    q[2] = poses.z[i];
    q[3] = poses.qw[i];
    q[4] = poses.qx[i];
    q[5] = poses.qy[i];
    q[6] = poses.qz[i];
    mj_kinematics(m, d);
    mj_collision(m, d);
    REQUIRE(d->warning[mjWARN_CONTACTFULL].number == 0);
    std::fill(mj_dist.begin(), mj_dist.end(), std::numeric_limits<double>::infinity());
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      const int other =
          con.geom1 == box_geom ? con.geom2 : (con.geom2 == box_geom ? con.geom1 : -1);
      const auto it = std::find(hand.begin(), hand.end(), other);
      if (it != hand.end()) {
        const auto k = static_cast<std::size_t>(it - hand.begin());
        mj_dist[k] = std::min(mj_dist[k], con.dist);
      }
    }
    for (std::size_t k = 0; k < hand.size(); ++k) {
      const double kd = per[k][i];
      const double md = mj_dist[k];
      Stats& s = stats[static_cast<int>(prims[k].type)];
      CAPTURE(i);
      CAPTURE(k);
      CAPTURE(md);
      CAPTURE(kd);
      if (prims[k].type == PrimitiveType::box) {
        const OBox hand_box = obox(d->geom_xpos + 3 * hand[k], d->geom_xmat + 9 * hand[k],
                                   m->geom_size + 3 * hand[k]);
        const OBox target = obox(d->geom_xpos + 3 * box_geom, d->geom_xmat + 9 * box_geom,
                                 m->geom_size + 3 * box_geom);
        compare_box_pair(kd, md, sat_separation(hand_box, target), s);
        continue;
      }
      if (md == std::numeric_limits<double>::infinity()) {
        ++s.not_reported;
        CHECK(kd >= kMargin - kTol);
        continue;
      }
      if (md <= 0.0) {
        ++s.reported_penetrating;
        CHECK(kd <= kTol);
        continue;
      }
      ++s.reported_separated;
      s.max_error = std::max(s.max_error, std::abs(kd - md));
      CHECK(std::abs(kd - md) <= kTol);
    }
    // The minimum over primitives is the minimum of the per-primitive values, on both paths.
    double per_min = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < hand.size(); ++k) {
      per_min = std::min(per_min, per[k][i]);
    }
    CHECK(all[i] == per_min);
    CHECK(std::abs(all[i] - all_scalar[i]) <= 1e-12);
    if (i == 0) {
      // The box geom sits at its body's origin: the kernel's pose is the geom's pose.
      CHECK(std::abs(d->geom_xpos[3 * box_geom] - poses.x[0]) < 1e-12);
      CHECK(std::abs(d->geom_xpos[3 * box_geom + 2] - poses.z[0]) < 1e-12);
    }
  }
}

// Random box poses around the hand-side geoms: centres in their bounding box grown by 0.08 m,
// orientations uniform.
struct PoseSet {
  std::vector<double> x, y, z, qw, qx, qy, qz;
  BoxPoses view() const { return {x, y, z, qw, qx, qy, qz}; }
};

PoseSet poses_near(const mjModel& m, const mjData& d, const std::vector<int>& hand, std::size_t n,
                   std::mt19937_64& rng) {
  std::array<double, 3> lo{1e9, 1e9, 1e9};
  std::array<double, 3> hi{-1e9, -1e9, -1e9};
  for (int g : hand) {
    for (int i = 0; i < 3; ++i) {
      lo[i] = std::min(lo[i], d.geom_xpos[3 * g + i] - m.geom_rbound[g]);
      hi[i] = std::max(hi[i], d.geom_xpos[3 * g + i] + m.geom_rbound[g]);
    }
  }
  PoseSet p;
  std::normal_distribution<double> normal;
  for (std::size_t k = 0; k < n; ++k) {
    std::uniform_real_distribution<double> ux(lo[0] - 0.08, hi[0] + 0.08);
    std::uniform_real_distribution<double> uy(lo[1] - 0.08, hi[1] + 0.08);
    std::uniform_real_distribution<double> uz(lo[2] - 0.08, hi[2] + 0.08);
    p.x.push_back(ux(rng));
    p.y.push_back(uy(rng));
    p.z.push_back(uz(rng));
    std::array<double, 4> q{normal(rng), normal(rng), normal(rng), normal(rng)};
    const double s = 1.0 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    p.qw.push_back(q[0] * s);
    p.qx.push_back(q[1] * s);
    p.qy.push_back(q[2] * s);
    p.qz.push_back(q[3] * s);
  }
  return p;
}

// Copies the model, gives the box and the hand-side geoms the margin, and returns the copy. The
// copy collides by MuJoCo's broadphase, whose pairs take the geoms' margins (a scene's predefined
// pairs, panda_box.xml's, carry their own).
std::unique_ptr<mjModel, ModelDeleter> with_margin(const mjModel& m0, int box_geom,
                                                   const std::vector<int>& hand) {
  std::unique_ptr<mjModel, ModelDeleter> m(mj_copyModel(nullptr, &m0));
  REQUIRE(m != nullptr);
  m->opt.collision = mjCOL_DYNAMIC;
  m->geom_margin[box_geom] = kMargin;
  m->geom_gap[box_geom] = 0.0;
  for (int g : hand) {
    m->geom_margin[g] = kMargin;
    m->geom_gap[g] = 0.0;
  }
  return m;
}

std::string sci(double v) {
  std::ostringstream out;
  out << std::scientific << std::setprecision(2) << v;
  return out.str();
}

void report(const char* world, const std::array<Stats, 3>& stats) {
  const char* names[3] = {"sphere", "capsule", "box"};
  for (int t = 0; t < 3; ++t) {
    const Stats& s = stats[t];
    std::string line = std::string(world) + ": " + names[t] +
                       "-box pairs: " + std::to_string(s.reported_separated) +
                       " separated within the margin, equal to MuJoCo (max error " +
                       sci(s.max_error) + " m); " + std::to_string(s.reported_penetrating) +
                       " penetrating; " + std::to_string(s.not_reported) + " beyond the margin";
    if (t == static_cast<int>(PrimitiveType::box)) {
      line += "; face path, kernel = 2 x MuJoCo: " + std::to_string(s.face_path_half) +
              " (max error " + sci(s.max_error_half) +
              " m); off-axis within the margin: " + std::to_string(s.off_axis) +
              " (MuJoCo reported " + std::to_string(s.off_axis_false_penetration) +
              " of them as penetrating and missed " + std::to_string(s.off_axis_missed) +
              "); ambiguous: " + std::to_string(s.ambiguous);
    }
    MESSAGE(line);
  }
}

// An arm-like hand side with every primitive type the kernel handles, and a free box.
constexpr const char* kInlineWorld = R"(
<mujoco model="hand_side_primitives">
  <worldbody>
    <body name="link5" pos="0 0 0.5">
      <geom name="link5_capsule" type="capsule" fromto="0 0 0 0 0 0.1" size="0.04"/>
      <body name="link6" pos="0 0 0.16" euler="0.3 0.2 0.1">
        <geom name="link6_box" type="box" size="0.04 0.03 0.05"/>
        <body name="link7" pos="0.05 0 0.08" euler="0 0.7 0">
          <geom name="link7_capsule" type="capsule" fromto="0 -0.03 0 0 0.03 0.02" size="0.03"/>
          <geom name="link7_sphere" type="sphere" pos="0.03 0 0.03" size="0.025"/>
          <body name="hand" pos="0 0 0.08" euler="0.2 0 0.4">
            <geom name="hand_box" type="box" size="0.02 0.09 0.025"/>
            <body name="left_finger" pos="0 0.03 0.06">
              <geom name="left_finger_box" type="box" size="0.01 0.008 0.025"/>
            </body>
            <body name="right_finger" pos="0 -0.03 0.06">
              <geom name="right_finger_capsule" type="capsule" fromto="0 0 -0.02 0 0 0.02"
                    size="0.009"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="box" pos="0.3 0 0.5">
      <freejoint name="box_joint"/>
      <geom name="box_geom" type="box" size="0.05 0.025 0.03"/>
    </body>
  </worldbody>
</mujoco>
)";

}  // namespace

TEST_CASE("box_distance vs MuJoCo 2.2 collision: inline world with capsules, boxes, spheres") {
  const tbe::ModelPtr m0 = tbe::load_model_from_string(kInlineWorld, "hand_side_primitives");
  const int box_geom = mj_name2id(m0.get(), mjOBJ_GEOM, "box_geom");
  const int box_joint = mj_name2id(m0.get(), mjOBJ_JOINT, "box_joint");
  REQUIRE(box_geom >= 0);
  REQUIRE(box_joint >= 0);
  const std::vector<int> hand = hand_side_geoms(*m0);
  REQUIRE(hand.size() == 7);
  auto m = with_margin(*m0, box_geom, hand);
  const tbe::DataPtr d = tbe::make_data(*m);
  mj_kinematics(m.get(), d.get());
  std::mt19937_64 rng(2024);
  const PoseSet poses = poses_near(*m, *d, hand, 10000, rng);
  std::array<Stats, 3> stats{};
  compare(m.get(), d.get(), box_geom, m->jnt_qposadr[box_joint], hand, poses.view(), stats);
  report("inline", stats);
  for (const Stats& s : stats) {
    CHECK(s.reported_separated > 200);
    CHECK(s.reported_penetrating > 50);
  }
}

TEST_CASE("box_distance vs MuJoCo 2.2 collision: scenes/panda_box.xml") {
  const std::filesystem::path path = std::filesystem::path(TBE_SCENE_DIR) / "panda_box.xml";
  if (!std::filesystem::exists(path)) {
    MESSAGE("skipped: " << path << " does not exist yet");
    return;
  }
  const tbe::ModelPtr m0 = tbe::load_model(path);
  const int box_geom = mj_name2id(m0.get(), mjOBJ_GEOM, "box_geom");
  const int box_joint = mj_name2id(m0.get(), mjOBJ_JOINT, "box_joint");
  REQUIRE(box_geom >= 0);
  REQUIRE(box_joint >= 0);
  const std::vector<int> hand = hand_side_geoms(*m0);
  REQUIRE(!hand.empty());
  auto m = with_margin(*m0, box_geom, hand);
  const tbe::DataPtr d = tbe::make_data(*m);
  std::mt19937_64 rng(2025);
  std::array<Stats, 3> stats{};
  // Five arm configurations (the home keyframe and four random ones within the joint limits),
  // 2000 box poses each.
  for (int config = 0; config < 5; ++config) {
    const int home = mj_name2id(m.get(), mjOBJ_KEY, "home");
    mj_resetData(m.get(), d.get());
    if (home >= 0) {
      std::copy_n(m->key_qpos + home * m->nq, m->nq, d->qpos);
    }
    if (config > 0) {
      for (int j = 1; j <= 7; ++j) {
        const int jid = mj_name2id(m.get(), mjOBJ_JOINT, ("joint" + std::to_string(j)).c_str());
        REQUIRE(jid >= 0);
        std::uniform_real_distribution<double> u(m->jnt_range[2 * jid], m->jnt_range[2 * jid + 1]);
        d->qpos[m->jnt_qposadr[jid]] = u(rng);
      }
    }
    mj_kinematics(m.get(), d.get());
    const PoseSet poses = poses_near(*m, *d, hand, 2000, rng);
    compare(m.get(), d.get(), box_geom, m->jnt_qposadr[box_joint], hand, poses.view(), stats);
  }
  report("panda_box.xml", stats);
  const Stats& capsules = stats[static_cast<int>(PrimitiveType::capsule)];
  CHECK(capsules.reported_separated > 500);
  CHECK(capsules.reported_penetrating > 100);
}
