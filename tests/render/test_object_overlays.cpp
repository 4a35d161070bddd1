// The belief drawn as the object's own shape (issue 34, render::belief_overlays), checked a
// second way: each drawn particle's solids are the object's geoms as MuJoCo places them
// (mj_kinematics with the body at the particle's pose: geom_xpos, geom_xmat, geom_size,
// geom_type, the mesh id), and each outline line ends on its geom's surface. On the replays of
// the shipped cylinder, wedge and bottle scenes, on a scene of every primitive type with a turned
// nominal orientation (one of two free bodies, selected by name), and for the box scene against
// the box overlay render drew before issue 34, number for number. No GL context: none is made.
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <mujoco/mujoco.h>

#include "support/episode_log.hpp"
#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/render/episode_render.hpp"
#include "tbe/render/replay.hpp"

namespace fs = std::filesystem;
using tbe::render::Overlay;
using tbe::render::ReplayParticle;

namespace {

const fs::path kScenes = TBE_SCENE_DIR;

// The overlay kind of a MuJoCo geom type.
Overlay::Kind kind_of(int type) {
  const std::array<std::pair<int, Overlay::Kind>, 6> kinds = {
      {{mjGEOM_BOX, Overlay::Kind::box},
       {mjGEOM_SPHERE, Overlay::Kind::sphere},
       {mjGEOM_CAPSULE, Overlay::Kind::capsule},
       {mjGEOM_CYLINDER, Overlay::Kind::cylinder},
       {mjGEOM_ELLIPSOID, Overlay::Kind::ellipsoid},
       {mjGEOM_MESH, Overlay::Kind::mesh}}};
  for (const auto& [t, k] : kinds) {
    if (t == type) return k;
  }
  FAIL("not an object geom type: ", type);
  return Overlay::Kind::line;
}

// The outline lines each geom type has (a mesh: at least a tetrahedron's six edges).
std::size_t outline_lines(int type) {
  switch (type) {
    case mjGEOM_BOX:
      return 12;
    case mjGEOM_CAPSULE:
    case mjGEOM_CYLINDER:
      return 32;
    default:
      return 16;
  }
}

// Whether geom-frame point l lies on the outline geom g of model m draws (within 1e-9 m).
bool on_outline(const mjModel& m, int g, const std::array<double, 3>& l) {
  const double* h = m.geom_size + 3 * g;
  const auto is = [](double a, double b) { return std::abs(a - b) < 1e-9; };
  switch (m.geom_type[g]) {
    case mjGEOM_BOX:  // a corner
      return is(std::abs(l[0]), h[0]) && is(std::abs(l[1]), h[1]) && is(std::abs(l[2]), h[2]);
    case mjGEOM_SPHERE:  // the equator
      return is(std::hypot(l[0], l[1]), h[0]) && is(l[2], 0);
    case mjGEOM_CAPSULE:  // a rim of the cylindrical part
    case mjGEOM_CYLINDER:
      return is(std::hypot(l[0], l[1]), h[0]) && is(std::abs(l[2]), h[1]);
    case mjGEOM_ELLIPSOID:
      return is(std::hypot(l[0] / h[0], l[1] / h[1]), 1) && is(l[2], 0);
    case mjGEOM_MESH: {  // a vertex of the mesh
      const int mesh = m.geom_dataid[g];
      for (int v = m.mesh_vertadr[mesh]; v < m.mesh_vertadr[mesh] + m.mesh_vertnum[mesh]; ++v) {
        const float* p = m.mesh_vert + 3 * v;
        if (is(l[0], p[0]) && is(l[1], p[1]) && is(l[2], p[2])) return true;
      }
      return false;
    }
    default:
      return false;
  }
}

// Checks belief_overlays of `belief` against MuJoCo's placement of the object's geoms; returns
// the number of solids checked.
std::size_t check_overlays(const tbe::PandaScene& scene,
                           const std::vector<ReplayParticle>& belief) {
  const mjModel& m = *scene.model;
  const tbe::SceneObject& o = scene.index.object;
  const auto drawn = tbe::render::merge_near_particles(belief, tbe::render::belief_yaw_period(o));
  const std::vector<Overlay> ov = tbe::render::belief_overlays(m, o, belief);
  tbe::DataPtr d = tbe::make_data(m);
  std::size_t at = 0;
  std::size_t solids = 0;
  for (const auto& dp : drawn) {
    // The body where the particle says: the nominal orientation turned about the vertical.
    const tbe::Pose pose{{dp.p.x, dp.p.y, dp.p.z},
                         tbe::with_yaw(dp.p.yaw - tbe::yaw_of(o.nominal.quat), o.nominal.quat)};
    for (int k = 0; k < 3; ++k) d->qpos[o.qpos + k] = pose.pos[static_cast<std::size_t>(k)];
    for (int k = 0; k < 4; ++k) d->qpos[o.qpos + 3 + k] = pose.quat[static_cast<std::size_t>(k)];
    mj_kinematics(&m, d.get());
    for (const int g : o.geoms) {
      REQUIRE(at < ov.size());
      const Overlay& s = ov[at++];
      ++solids;
      CHECK(s.kind == kind_of(m.geom_type[g]));
      for (int k = 0; k < 3; ++k) {
        CHECK(s.size[static_cast<std::size_t>(k)] == m.geom_size[3 * g + k]);
        CHECK(std::abs(s.a[static_cast<std::size_t>(k)] - d->geom_xpos[3 * g + k]) < 1e-12);
      }
      for (int k = 0; k < 9; ++k) {
        CHECK(std::abs(s.mat[static_cast<std::size_t>(k)] - d->geom_xmat[9 * g + k]) < 1e-12);
      }
      if (m.geom_type[g] == mjGEOM_MESH) CHECK(s.mesh == m.geom_dataid[g]);
      CHECK(s.rgba[3] > 0);
      CHECK(s.rgba[3] < 1);  // translucent
      std::size_t lines = 0;
      for (; at < ov.size() && ov[at].kind == Overlay::Kind::line; ++at, ++lines) {
        for (const auto& e : {ov[at].a, ov[at].b}) {
          // Into the geom frame: R^T (e - x).
          std::array<double, 3> l{};
          for (int i = 0; i < 3; ++i) {
            for (int k = 0; k < 3; ++k) {
              l[static_cast<std::size_t>(i)] +=
                  d->geom_xmat[9 * g + 3 * k + i] *
                  (e[static_cast<std::size_t>(k)] - d->geom_xpos[3 * g + k]);
            }
          }
          CHECK_MESSAGE(on_outline(m, g, l), "geom ", g, ": ", l[0], " ", l[1], " ", l[2]);
        }
      }
      if (m.geom_type[g] == mjGEOM_MESH) {
        CHECK(lines >= 6);
      } else {
        CHECK(lines == outline_lines(m.geom_type[g]));
      }
    }
  }
  CHECK(at == ov.size());
  return solids;
}

}  // namespace

TEST_CASE("render: a cylinder's, a wedge's and a bottle's replay draw the object's own geoms") {
  for (const char* name : {"panda_cylinder.xml", "panda_wedge.xml", "panda_bottle.xml"}) {
    INFO(name);
    const fs::path dir =
        fs::temp_directory_path() / ("tbe_test_object_overlays_" + fs::path(name).stem().string());
    fs::remove_all(dir);
    const fs::path log = tbe::test::short_episode_log(dir, kScenes / name);
    const tbe::render::EpisodeReplay replay = tbe::render::read_episode_log(log);
    CHECK(!replay.object.body.empty());  // the log names the object
    const tbe::PandaScene scene = tbe::PandaScene::load(replay.scene_file, replay.object);
    tbe::render::check_same_scene(replay, scene, log);
    CHECK(!scene.index.object.is_box());
    CHECK(tbe::render::belief_yaw_period(scene.index.object) == 2 * std::numbers::pi);
    std::size_t solids = 0;
    for (const auto& seg : replay.segments) {
      solids += check_overlays(scene, seg.belief_before);
      solids += check_overlays(scene, seg.belief_after);
    }
    CHECK(solids > 0);
    if (std::string(name) == "panda_wedge.xml") {
      // A triangular prism: its nine edges, not the diagonals of its three rectangles.
      const auto ov = tbe::render::belief_overlays(*scene.model, scene.index.object,
                                                   {replay.segments[0].belief_before[0]});
      CHECK(ov.size() == 1 + 9);
    }
    if (std::string(name) == "panda_bottle.xml") {
      CHECK(scene.index.object.geoms.size() == 2);
    }
  }
}

TEST_CASE("render: every primitive of a turned object is drawn where MuJoCo puts it") {
  // `thing` (one of two free bodies): its body turned 0.7 rad about the vertical after a quarter
  // turn about x (body y up), a lying capsule, an offset sphere, a turned ellipsoid and box.
  const std::string xml = R"(<mujoco><include file="panda.xml"/><worldbody>
    <geom name="top" type="plane" size="0.6 0.6 0.05"/>
    <body name="decoy" pos="0.3 -0.3 0.03"><freejoint/>
      <geom type="box" size="0.02 0.02 0.03" mass="0.1"/></body>
    <body name="thing" pos="0.5 0.05 0.02"
          quat="0.664236815315985 0.664236815315985 0.242465364905749 0.242465364905749">
      <freejoint/>
      <geom name="rod" type="capsule" size="0.02 0.04" mass="0.1"/>
      <geom name="ball" type="sphere" size="0.012" pos="0.03 0.01 0" mass="0.02"/>
      <geom name="egg" type="ellipsoid" size="0.01 0.015 0.012" pos="-0.03 0.005 0"
            euler="20 30 40" mass="0.02"/>
      <geom name="cube" type="box" size="0.01 0.008 0.012" pos="0 0.02 0.03" euler="0 0 30"
            mass="0.02"/>
    </body></worldbody></mujoco>)";
  const fs::path dir = fs::temp_directory_path() / "tbe_test_object_overlays_primitives";
  fs::create_directories(dir);
  fs::copy_file(kScenes / "panda.xml", dir / "panda.xml", fs::copy_options::overwrite_existing);
  std::ofstream(dir / "thing.xml") << xml;
  const tbe::PandaScene scene = tbe::PandaScene::load(dir / "thing.xml", {"thing", ""});
  const tbe::SceneObject& o = scene.index.object;
  REQUIRE(o.geoms.size() == 4);
  CHECK(std::abs(tbe::yaw_of(o.nominal.quat) - 0.7) < 1e-9);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<ReplayParticle> belief;
  for (int i = 0; i < 40; ++i) {
    belief.push_back({o.nominal.pos[0] + 0.05 * u(rng), o.nominal.pos[1] + 0.05 * u(rng),
                      o.nominal.pos[2], std::numbers::pi * u(rng), 0.5 + 0.5 * u(rng)});
  }
  belief.push_back(belief.front());       // a copy: merged, drawn once
  belief.back().yaw += std::numbers::pi;  // turned by a half turn: not the same picture
  CHECK(check_overlays(scene, belief) == 4 * belief.size());
}

TEST_CASE("render: the box scene's belief is the box overlay render has always drawn") {
  const tbe::PandaScene scene = tbe::PandaScene::load(kScenes / "panda_box.xml");
  const tbe::SceneObject& o = scene.index.object;
  REQUIRE(o.is_box());
  CHECK(tbe::render::belief_yaw_period(o) == std::numbers::pi);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<ReplayParticle> belief;
  for (int i = 0; i < 60; ++i) {
    belief.push_back({0.5 + 0.05 * u(rng), 0.05 * u(rng), 0.03 + 0.001 * u(rng), 4 * u(rng),
                      0.5 + 0.5 * u(rng)});
  }
  const std::vector<Overlay> got = tbe::render::belief_overlays(*scene.model, o, belief);
  // The overlays as render drew them before issue 34: a fill of the box half sizes turned by the
  // yaw, then its twelve edges.
  const auto drawn = tbe::render::merge_near_particles(belief);
  const std::array<float, 3> orange{1.0F, 0.55F, 0.0F};
  std::vector<Overlay> want;
  double w_max = 0;
  for (const auto& d : drawn) w_max = std::max(w_max, d.weight);
  const auto& h = o.bound_half;
  for (const auto& d : drawn) {
    const double share = w_max > 0 ? d.weight / w_max : 1.0;
    const double c = std::cos(d.p.yaw);
    const double s = std::sin(d.p.yaw);
    Overlay b;
    b.kind = Overlay::Kind::box;
    b.a = {d.p.x, d.p.y, d.p.z};
    b.size = h;
    b.mat = {c, -s, 0, s, c, 0, 0, 0, 1};
    b.rgba = {orange[0], orange[1], orange[2],
              static_cast<float>(0.3 * share / static_cast<double>(drawn.size()))};
    want.push_back(b);
    const auto corner = [&](int i) {
      const double lx = (i & 1) != 0 ? h[0] : -h[0];
      const double ly = (i & 2) != 0 ? h[1] : -h[1];
      const double lz = (i & 4) != 0 ? h[2] : -h[2];
      return std::array<double, 3>{d.p.x + c * lx - s * ly, d.p.y + s * lx + c * ly, d.p.z + lz};
    };
    for (int i = 0; i < 8; ++i) {
      for (const int bit : {1, 2, 4}) {
        if ((i & bit) != 0) continue;
        Overlay e;
        e.kind = Overlay::Kind::line;
        e.a = corner(i);
        e.b = corner(i | bit);
        e.size = {1.5, 0, 0};
        e.rgba = {orange[0], orange[1], orange[2], static_cast<float>(0.05 + 0.45 * share)};
        want.push_back(e);
      }
    }
  }
  REQUIRE(got.size() == want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    INFO("overlay ", i);
    CHECK(got[i].kind == want[i].kind);
    CHECK(got[i].a == want[i].a);
    CHECK(got[i].b == want[i].b);
    CHECK(got[i].size == want[i].size);
    CHECK(got[i].rgba == want[i].rgba);
    if (want[i].kind == Overlay::Kind::box) {
      // +-0 aside, the same numbers (the renderer hands them to MuJoCo as they are).
      for (std::size_t k = 0; k < 9; ++k) CHECK(got[i].mat[k] == want[i].mat[k]);
    }
  }
}

TEST_CASE("render: tbe_sim render replays the object the log names among several free bodies") {
  // Two bodies on free joints: the episode's --config picks the can; render has no --config and
  // finds the can again through the log's scene.object.
  const fs::path dir = fs::temp_directory_path() / "tbe_test_object_overlays_two_bodies";
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::copy_file(kScenes / "panda.xml", dir / "panda.xml");
  std::ofstream(dir / "two.xml") << R"(<mujoco><include file="panda.xml"/><worldbody>
    <geom name="table" type="plane" size="0.6 0.6 0.05"/>
    <body name="block" pos="0.3 -0.3 0.03"><freejoint/>
      <geom type="box" size="0.02 0.02 0.03" mass="0.1"/></body>
    <body name="can" pos="0.5 0 0.04"><freejoint/>
      <geom name="can_shell" type="cylinder" size="0.025 0.04" mass="0.1"/></body>
    </worldbody></mujoco>)";
  std::ofstream(dir / "config.yaml") << "object: {body: can}\n";
  const fs::path log = dir / "episode.jsonl";
  const auto run = tbe::test::run_process(
      {TBE_SIM_EXE, "--scene", (dir / "two.xml").string(), "--config",
       (dir / "config.yaml").string(), "--particles", "10", "--candidates", "3", "--max-iterations",
       "1", "--seed", "3", "--threads", "2", "--log", log.string()},
      "", 300);
  REQUIRE_MESSAGE(run.status <= 1, run.err);
  CHECK(run.out.find("true can: x") != std::string::npos);  // the object by its body's name
  CHECK(run.out.find("can at grasp: x") != std::string::npos);
  CHECK(run.out.find("box") == std::string::npos);
  const tbe::render::EpisodeReplay replay = tbe::render::read_episode_log(log);
  CHECK(replay.object.body == "can");
  CHECK(replay.object.support == "table");
  const fs::path out = dir / "frames";
  const auto r = tbe::test::run_process({TBE_SIM_EXE, "render", log.string(), "--out", out.string(),
                                         "--width", "64", "--height", "48", "--fps", "1"},
                                        "", 300);
  CHECK_MESSAGE(r.status == 0, r.err);
  CHECK(fs::exists(out / "iteration_01.png"));
}
