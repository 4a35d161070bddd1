// The MJCF scenes in scenes/: they load and step without a MuJoCo warning, carry the names of
// docs/design.md, "Scene conventions", and the Panda matches Franka's published tables: the flange
// and tcp poses against an independent modified-DH forward kinematics, the joint limits and the
// torque limits. Plain MuJoCo API only, so these tests do not depend on the engine's scene loader.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <mujoco/mujoco.h>
#include <Eigen/Dense>
#include "support/ur5e_dh.hpp"
#include "tbe/engine/mujoco/data.hpp"

namespace {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
using UniqueModel = std::unique_ptr<mjModel, ModelDeleter>;

std::string scene_path(const std::string& file) {
  return std::string(TBE_SCENE_DIR) + "/" + file;
}

// Loads a scene; `message` receives MuJoCo's error or warning text ("" when clean).
UniqueModel load_scene(const std::string& file, std::string& message) {
  std::array<char, 1024> buffer{};
  mjModel* m =
      mj_loadXML(scene_path(file).c_str(), nullptr, buffer.data(), static_cast<int>(buffer.size()));
  message = buffer.data();
  return UniqueModel(m);
}

// Loads a scene and requires that it compiled with no error and no warning.
UniqueModel require_scene(const std::string& file) {
  std::string message;
  UniqueModel m = load_scene(file, message);
  INFO("scene: ", file, ", MuJoCo says: ", message);
  REQUIRE(m != nullptr);
  REQUIRE(message.empty());
  return m;
}

int total_warnings(const mjData& d) {
  int n = 0;
  for (int i = 0; i < mjNWARNING; ++i) {
    n += d.warning[i].number;
  }
  return n;
}

const std::array<std::string, 6> kScenes = {"panda.xml", "panda_box.xml", "planar_box.xml",
                                            "ur5e.xml",  "ur5e_box.xml",  "ur5e_cylinder.xml"};
const std::array<std::string, 2> kPandaScenes = {"panda.xml", "panda_box.xml"};

// Franka's published tables (Franka Control Interface documentation, robot and interface
// specifications).
constexpr std::array<double, 7> kQMin = {-2.8973, -1.7628, -2.8973, -3.0718,
                                         -2.8973, -0.0175, -2.8973};  // rad
constexpr std::array<double, 7> kQMax = {2.8973, 1.7628, 2.8973, -0.0698,
                                         2.8973, 3.7525, 2.8973};        // rad
constexpr std::array<double, 7> kTauMax = {87, 87, 87, 87, 12, 12, 12};  // Nm
constexpr std::array<double, 7> kDqMax = {2.1750, 2.1750, 2.1750, 2.1750,
                                          2.6100, 2.6100, 2.6100};  // rad/s

// Modified (Craig) DH rows: frame i = frame i-1 * RotX(alpha) * TransX(a) * RotZ(theta) *
// TransZ(d). Rows 0..6 are joint1..joint7 (theta = q_i), row 7 the flange (theta = 0).
struct DhRow {
  double a;      // m
  double d;      // m
  double alpha;  // rad
};
constexpr double kHalfPi = std::numbers::pi / 2;
constexpr std::array<DhRow, 8> kDh = {{{0, 0.333, 0},
                                       {0, 0, -kHalfPi},
                                       {0, 0.316, kHalfPi},
                                       {0.0825, 0, kHalfPi},
                                       {-0.0825, 0.384, -kHalfPi},
                                       {0, 0, kHalfPi},
                                       {0.088, 0, kHalfPi},
                                       {0, 0.107, 0}}};
constexpr double kTcpOffset = 0.1034;  // m, tcp beyond the flange along the flange z axis
constexpr double kHandYaw = -std::numbers::pi / 4;  // rad, hand about the flange z axis

Eigen::Isometry3d dh_transform(const DhRow& row, double theta) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.rotate(Eigen::AngleAxisd(row.alpha, Eigen::Vector3d::UnitX()));
  t.translate(Eigen::Vector3d(row.a, 0, 0));
  t.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
  t.translate(Eigen::Vector3d(0, 0, row.d));
  return t;
}

// Frames of link1..link7 and the flange (8 entries) in the link0 frame, from the DH table.
std::array<Eigen::Isometry3d, 8> dh_frames(const std::array<double, 7>& q) {
  std::array<Eigen::Isometry3d, 8> frames;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 8; ++i) {
    t = t * dh_transform(kDh[i], i < 7 ? q[i] : 0.0);
    frames[i] = t;
  }
  return frames;
}

// Rotation angle of a^T b, accurate near zero (atan2 of the skew and symmetric parts).
double rotation_angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Matrix3d r = a.transpose() * b;
  const Eigen::Vector3d skew(r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1));
  return std::atan2(0.5 * skew.norm(), 0.5 * (r.trace() - 1.0));
}

// The worst position and angle errors of model frames against their expected poses.
struct FrameErrors {
  double position = 0;  // m
  double angle = 0;     // rad
  void record(const Eigen::Isometry3d& expected, const Eigen::Vector3d& p,
              const Eigen::Matrix3d& r) {
    position = std::max(position, (expected.translation() - p).norm());
    angle = std::max(angle, rotation_angle_between(expected.linear(), r));
  }
};

Eigen::Vector3d site_position(const mjData& d, int site) {
  return Eigen::Vector3d(d.site_xpos[3 * site], d.site_xpos[3 * site + 1],
                         d.site_xpos[3 * site + 2]);
}
Eigen::Matrix3d site_rotation(const mjData& d, int site) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d.site_xmat + 9 * site);
}
Eigen::Vector3d body_position(const mjData& d, int body) {
  return Eigen::Vector3d(d.xpos[3 * body], d.xpos[3 * body + 1], d.xpos[3 * body + 2]);
}
Eigen::Matrix3d body_rotation(const mjData& d, int body) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d.xmat + 9 * body);
}

int id_of(const mjModel& m, mjtObj type, const std::string& name) {
  return mj_name2id(&m, type, name.c_str());
}

int joint_id(const mjModel& m, int i) {  // i = 1..7
  return id_of(m, mjOBJ_JOINT, "joint" + std::to_string(i));
}

// UR5e technical specifications: torque limits and joint ranges (symmetric).
constexpr std::array<double, 6> kUr5eTauMax = {150, 150, 150, 28, 28, 28};  // Nm
constexpr std::array<double, 6> kUr5eQMax = {6.2832, 6.2832, 3.1416, 6.2832, 6.2832, 6.2832};

using tbe::test::ur5e_frames;

}  // namespace

TEST_CASE("scenes: every scene loads without error or warning and steps without warnings") {
  for (const std::string& file : kScenes) {
    CAPTURE(file);
    UniqueModel m = require_scene(file);
    const tbe::DataPtr d = tbe::make_data(*m);
    REQUIRE(d != nullptr);
    if (m->nkey > 0) {
      mj_resetDataKeyframe(m.get(), d.get(), 0);
    }
    CHECK(m->opt.timestep == 0.001);
    for (int step = 0; step < 1000; ++step) {
      mj_step(m.get(), d.get());
    }
    CHECK(total_warnings(*d) == 0);
    for (int i = 0; i < m->nq; ++i) {
      CHECK(std::isfinite(d->qpos[i]));
    }
  }
}

TEST_CASE("scenes: the Panda scenes carry the names of the scene conventions") {
  for (const std::string& file : kPandaScenes) {
    CAPTURE(file);
    UniqueModel m = require_scene(file);
    for (const char* body : {"link0", "link1", "link2", "link3", "link4", "link5", "link6", "link7",
                             "hand", "left_finger", "right_finger"}) {
      CAPTURE(body);
      CHECK(id_of(*m, mjOBJ_BODY, body) >= 0);
    }
    for (int i = 1; i <= 7; ++i) {
      const int j = joint_id(*m, i);
      CAPTURE(i);
      REQUIRE(j >= 0);
      CHECK(m->jnt_type[j] == mjJNT_HINGE);
    }
    for (const char* finger : {"finger_joint1", "finger_joint2"}) {
      CAPTURE(finger);
      const int j = id_of(*m, mjOBJ_JOINT, finger);
      REQUIRE(j >= 0);
      CHECK(m->jnt_type[j] == mjJNT_SLIDE);
    }
    CHECK(id_of(*m, mjOBJ_SITE, "flange") >= 0);
    CHECK(id_of(*m, mjOBJ_SITE, "tcp") >= 0);

    // link0 at the origin of the world frame.
    const int link0 = id_of(*m, mjOBJ_BODY, "link0");
    CHECK(m->body_parentid[link0] == 0);
    for (int k = 0; k < 3; ++k) {
      CHECK(m->body_pos[3 * link0 + k] == 0.0);
    }
    CHECK(m->body_quat[4 * link0] == 1.0);

    // The hand-side collision geoms the distance kernel reads: capsules, contype 4.
    for (const char* geom : {"link5_c0", "link5_c1", "link6_c0", "link7_c0", "hand_c0",
                             "left_finger_c0", "right_finger_c0"}) {
      CAPTURE(geom);
      const int g = id_of(*m, mjOBJ_GEOM, geom);
      REQUIRE(g >= 0);
      CHECK(m->geom_type[g] == mjGEOM_CAPSULE);
      CHECK(m->geom_contype[g] == 4);
      CHECK(m->geom_conaffinity[g] == 1);
    }
    int hand_side_geoms = 0;
    for (const char* body : {"link5", "link6", "link7", "hand", "left_finger", "right_finger"}) {
      hand_side_geoms += m->body_geomnum[id_of(*m, mjOBJ_BODY, body)];
    }
    CHECK(hand_side_geoms == 7);
  }

  UniqueModel m = require_scene("panda_box.xml");
  const int box = id_of(*m, mjOBJ_BODY, "box");
  REQUIRE(box >= 0);
  REQUIRE(m->body_jntnum[box] == 1);
  CHECK(m->jnt_type[m->body_jntadr[box]] == mjJNT_FREE);
  const int box_geom = id_of(*m, mjOBJ_GEOM, "box_geom");
  REQUIRE(box_geom >= 0);
  CHECK(m->geom_type[box_geom] == mjGEOM_BOX);
  CHECK(m->geom_size[3 * box_geom + 1] == doctest::Approx(0.025));  // 5 cm wide
  CHECK(m->body_mass[box] == doctest::Approx(0.2));
  CHECK(id_of(*m, mjOBJ_GEOM, "table") >= 0);
  const int home = id_of(*m, mjOBJ_KEY, "home");
  REQUIRE(home >= 0);
  const std::array<double, 7> ready = {0, -0.785, 0, -2.356, 0, 1.571, 0.785};
  for (int i = 0; i < 7; ++i) {
    CHECK(m->key_qpos[home * m->nq + m->jnt_qposadr[joint_id(*m, i + 1)]] == ready[i]);
  }
}

TEST_CASE("scenes: the planar world has a probe and a box with x, y, yaw") {
  UniqueModel m = require_scene("planar_box.xml");
  CHECK(id_of(*m, mjOBJ_BODY, "box") >= 0);
  CHECK(id_of(*m, mjOBJ_BODY, "probe") >= 0);
  const std::array<std::pair<const char*, int>, 5> joints = {{{"box_x", mjJNT_SLIDE},
                                                              {"box_y", mjJNT_SLIDE},
                                                              {"box_yaw", mjJNT_HINGE},
                                                              {"probe_x", mjJNT_SLIDE},
                                                              {"probe_y", mjJNT_SLIDE}}};
  for (const auto& [name, type] : joints) {
    CAPTURE(name);
    const int j = id_of(*m, mjOBJ_JOINT, name);
    REQUIRE(j >= 0);
    CHECK(m->jnt_type[j] == type);
  }
  CHECK(m->nq == 5);
  CHECK(m->nu == 2);
  CHECK(id_of(*m, mjOBJ_GEOM, "box_geom") >= 0);
  CHECK(id_of(*m, mjOBJ_GEOM, "probe_geom") >= 0);
}

TEST_CASE("scenes: Panda link frames, flange and tcp equal the modified-DH kinematics") {
  constexpr int kConfigurations = 200;
  constexpr double kTolerance = 1e-9;  // m and rad
  for (const std::string& file : kPandaScenes) {
    CAPTURE(file);
    UniqueModel m = require_scene(file);
    const tbe::DataPtr d = tbe::make_data(*m);
    const int flange = id_of(*m, mjOBJ_SITE, "flange");
    const int tcp = id_of(*m, mjOBJ_SITE, "tcp");
    std::array<int, 7> link{};
    std::array<int, 7> qadr{};
    for (int i = 0; i < 7; ++i) {
      link[i] = id_of(*m, mjOBJ_BODY, "link" + std::to_string(i + 1));
      qadr[i] = m->jnt_qposadr[joint_id(*m, i + 1)];
    }
    // tcp = flange * RotZ(-pi/4) * TransZ(0.1034): the hand's orientation, Franka's F_T_EE.
    Eigen::Isometry3d flange_to_tcp = Eigen::Isometry3d::Identity();
    flange_to_tcp.rotate(Eigen::AngleAxisd(kHandYaw, Eigen::Vector3d::UnitZ()));
    flange_to_tcp.translate(Eigen::Vector3d(0, 0, kTcpOffset));

    std::mt19937_64 rng(20190704);
    FrameErrors worst;
    for (int sample = 0; sample < kConfigurations; ++sample) {
      std::array<double, 7> q{};
      for (int i = 0; i < 7; ++i) {
        q[i] = std::uniform_real_distribution<double>(kQMin[i], kQMax[i])(rng);
        d->qpos[qadr[i]] = q[i];
      }
      mj_kinematics(m.get(), d.get());
      const std::array<Eigen::Isometry3d, 8> frames = dh_frames(q);
      const Eigen::Isometry3d tcp_dh = frames[7] * flange_to_tcp;

      for (int i = 0; i < 7; ++i) {
        worst.record(frames[i], body_position(*d, link[i]), body_rotation(*d, link[i]));
      }
      worst.record(frames[7], site_position(*d, flange), site_rotation(*d, flange));
      worst.record(tcp_dh, site_position(*d, tcp), site_rotation(*d, tcp));
    }
    MESSAGE(file, ": worst position error ", worst.position, " m, worst angle ", worst.angle,
            " rad over ", kConfigurations, " configurations");
    CHECK(worst.position < kTolerance);
    CHECK(worst.angle < kTolerance);
  }
}

TEST_CASE("scenes: Panda joint limits and actuators equal Franka's published tables") {
  for (const std::string& file : kPandaScenes) {
    CAPTURE(file);
    UniqueModel m = require_scene(file);
    for (int i = 0; i < 7; ++i) {
      CAPTURE(i + 1);
      const int j = joint_id(*m, i + 1);
      CHECK(m->jnt_limited[j] == 1);
      CHECK(m->jnt_range[2 * j] == kQMin[i]);
      CHECK(m->jnt_range[2 * j + 1] == kQMax[i]);

      // Exactly one actuator on the joint: a torque motor, gear 1, |ctrl|, |force| <= tau_max.
      int found = -1;
      int count = 0;
      for (int a = 0; a < m->nu; ++a) {
        if (m->actuator_trntype[a] == mjTRN_JOINT && m->actuator_trnid[2 * a] == j) {
          found = a;
          ++count;
        }
      }
      REQUIRE(count == 1);
      const int a = found;
      CHECK(m->actuator_gaintype[a] == mjGAIN_FIXED);
      CHECK(m->actuator_gainprm[mjNGAIN * a] == 1.0);
      CHECK(m->actuator_biastype[a] == mjBIAS_NONE);
      CHECK(m->actuator_gear[6 * a] == 1.0);
      CHECK(m->actuator_ctrllimited[a] == 1);
      CHECK(m->actuator_forcelimited[a] == 1);
      CHECK(m->actuator_ctrlrange[2 * a] == -kTauMax[i]);
      CHECK(m->actuator_ctrlrange[2 * a + 1] == kTauMax[i]);
      CHECK(m->actuator_forcerange[2 * a] == -kTauMax[i]);
      CHECK(m->actuator_forcerange[2 * a + 1] == kTauMax[i]);
    }
    for (const char* finger : {"finger_joint1", "finger_joint2"}) {
      CAPTURE(finger);
      const int j = id_of(*m, mjOBJ_JOINT, finger);
      CHECK(m->jnt_limited[j] == 1);
      CHECK(m->jnt_range[2 * j] == 0.0);
      CHECK(m->jnt_range[2 * j + 1] == 0.04);
    }
    const int dq_max = id_of(*m, mjOBJ_NUMERIC, "panda_dq_max");
    REQUIRE(dq_max >= 0);
    REQUIRE(m->numeric_size[dq_max] == 7);
    for (int i = 0; i < 7; ++i) {
      CHECK(m->numeric_data[m->numeric_adr[dq_max] + i] == kDqMax[i]);
    }
  }
}

TEST_CASE("scenes: gravity compensation holds the Panda at home and the box rests") {
  UniqueModel m = require_scene("panda_box.xml");
  const tbe::DataPtr d = tbe::make_data(*m);
  mj_resetDataKeyframe(m.get(), d.get(), id_of(*m, mjOBJ_KEY, "home"));
  std::array<int, 7> dof{};
  std::array<int, 7> qadr{};
  std::array<int, 7> actuator{};
  for (int i = 0; i < 7; ++i) {
    const int j = joint_id(*m, i + 1);
    dof[i] = m->jnt_dofadr[j];
    qadr[i] = m->jnt_qposadr[j];
    actuator[i] = id_of(*m, mjOBJ_ACTUATOR, "actuator" + std::to_string(i + 1));
    REQUIRE(actuator[i] >= 0);
  }
  const int box = id_of(*m, mjOBJ_BODY, "box");
  const int box_qpos = m->jnt_qposadr[m->body_jntadr[box]];
  std::vector<double> q_start(d->qpos, d->qpos + m->nq);  // (nq)
  mj_forward(m.get(), d.get());
  double arm_drift = 0;
  for (int step = 0; step < 2000; ++step) {  // 2 s
    for (int i = 0; i < 7; ++i) {
      d->ctrl[actuator[i]] = d->qfrc_bias[dof[i]];
    }
    mj_step(m.get(), d.get());
    for (int i = 0; i < 7; ++i) {
      arm_drift = std::max(arm_drift, std::abs(d->qpos[qadr[i]] - q_start[qadr[i]]));
    }
  }
  double box_shift = 0;
  for (int k = 0; k < 3; ++k) {
    box_shift = std::max(box_shift, std::abs(d->qpos[box_qpos + k] - q_start[box_qpos + k]));
  }
  MESSAGE("arm drift ", arm_drift, " rad, box shift ", box_shift, " m after 2 s");
  CHECK(total_warnings(*d) == 0);
  CHECK(arm_drift < 1e-6);
  CHECK(box_shift < 1e-5);
}

// panda_box.xml lists its contact pairs (<contact><pair>, option collision="predefined") so that
// MuJoCo skips its broadphase; the list must be exactly the geom pairs the broadphase would hand
// on, in its order (body pairs by ascending ids, then the geoms of each body in id order), with
// the parameters MuJoCo mixes from two geoms. A geom added to the scene without its pairs, a pair
// out of order or a pair parameter that the geoms would not give fails here.
TEST_CASE("scenes: panda_box.xml's predefined contact pairs are the broadphase's, in its order") {
  UniqueModel m = require_scene("panda_box.xml");
  CHECK(m->opt.collision == mjCOL_PAIR);
  CHECK(m->nexclude == 0);
  const bool filter_parent = (m->opt.disableflags & mjDSBL_FILTERPARENT) == 0;
  std::vector<std::pair<int, int>> expected;
  for (int b1 = 0; b1 < m->nbody; ++b1) {
    for (int b2 = b1 + 1; b2 < m->nbody; ++b2) {
      const int w1 = m->body_weldid[b1];
      const int w2 = m->body_weldid[b2];
      if (w1 == w2) continue;  // one rigid body
      // A parent and its child never collide (the world excepted).
      if (filter_parent && w1 != 0 && w2 != 0 &&
          (w1 == m->body_weldid[m->body_parentid[w2]] ||
           w2 == m->body_weldid[m->body_parentid[w1]])) {
        continue;
      }
      for (int g1 = m->body_geomadr[b1]; g1 < m->body_geomadr[b1] + m->body_geomnum[b1]; ++g1) {
        for (int g2 = m->body_geomadr[b2]; g2 < m->body_geomadr[b2] + m->body_geomnum[b2]; ++g2) {
          if ((m->geom_contype[g1] & m->geom_conaffinity[g2]) ||
              (m->geom_contype[g2] & m->geom_conaffinity[g1])) {
            expected.emplace_back(g1, g2);
          }
        }
      }
    }
  }
  REQUIRE(m->npair == static_cast<int>(expected.size()));
  for (int p = 0; p < m->npair; ++p) {
    const auto [g1, g2] = expected[static_cast<std::size_t>(p)];
    CAPTURE(p);
    INFO("expected ", std::string(mj_id2name(m.get(), mjOBJ_GEOM, g1)), " x ",
         std::string(mj_id2name(m.get(), mjOBJ_GEOM, g2)));
    REQUIRE(m->pair_geom1[p] == g1);
    REQUIRE(m->pair_geom2[p] == g2);
    CHECK(m->pair_dim[p] == std::max(m->geom_condim[g1], m->geom_condim[g2]));
    const double slide = std::max(m->geom_friction[3 * g1], m->geom_friction[3 * g2]);
    const double spin = std::max(m->geom_friction[3 * g1 + 1], m->geom_friction[3 * g2 + 1]);
    const double roll = std::max(m->geom_friction[3 * g1 + 2], m->geom_friction[3 * g2 + 2]);
    const std::array<double, 5> friction = {slide, slide, spin, roll, roll};
    for (int k = 0; k < 5; ++k) CHECK(m->pair_friction[5 * p + k] == friction[k]);
    const double mix = m->geom_solmix[g1] / (m->geom_solmix[g1] + m->geom_solmix[g2]);
    for (int k = 0; k < mjNREF; ++k) {
      CHECK(m->pair_solref[mjNREF * p + k] ==
            mix * m->geom_solref[mjNREF * g1 + k] + (1 - mix) * m->geom_solref[mjNREF * g2 + k]);
    }
    for (int k = 0; k < mjNIMP; ++k) {
      CHECK(m->pair_solimp[mjNIMP * p + k] ==
            mix * m->geom_solimp[mjNIMP * g1 + k] + (1 - mix) * m->geom_solimp[mjNIMP * g2 + k]);
    }
    CHECK(m->pair_margin[p] == std::max(m->geom_margin[g1], m->geom_margin[g2]));
    CHECK(m->pair_gap[p] == std::max(m->geom_gap[g1], m->geom_gap[g2]));
  }
}

// The same world stepped with the predefined pairs and with MuJoCo's broadphase (the same model,
// collision = dynamic) stays bit-identical through contacts of every kind: the hand driven
// straight down from home (gravity compensation and a Cartesian spring towards a point below the
// table) onto a box on the table, a finger first, then the arm let go.
TEST_CASE("scenes: panda_box.xml steps bit-identically with its pairs and with the broadphase") {
  UniqueModel pairs = require_scene("panda_box.xml");
  UniqueModel dynamic(mj_copyModel(nullptr, pairs.get()));
  REQUIRE(dynamic != nullptr);
  dynamic->opt.collision = mjCOL_DYNAMIC;
  const mjModel& m = *pairs;
  const tbe::DataPtr a = tbe::make_data(m);
  const tbe::DataPtr b = tbe::make_data(*dynamic);
  const int box = id_of(m, mjOBJ_BODY, "box");
  const int table = id_of(m, mjOBJ_GEOM, "table");
  const int left_finger = id_of(m, mjOBJ_BODY, "left_finger");
  const int right_finger = id_of(m, mjOBJ_BODY, "right_finger");
  const int tcp = id_of(m, mjOBJ_SITE, "tcp");
  const int box_qpos = m.jnt_qposadr[m.body_jntadr[box]];
  std::array<double, 3> target{};
  for (mjData* d : {a.get(), b.get()}) {
    mj_resetDataKeyframe(&m, d, id_of(m, mjOBJ_KEY, "home"));
    mj_forward(&m, d);
    target = {d->site_xpos[3 * tcp], 0.0, -0.05};
    d->qpos[box_qpos] = target[0];  // beneath the hand, under one finger
    d->qpos[box_qpos + 1] = 0.03;
    mj_forward(&m, d);
  }
  std::vector<double> jac(static_cast<std::size_t>(3 * m.nv));  // (3 x nv)
  int robot_box = 0, finger_box = 0, robot_table = 0, box_table = 0;
  int first_difference = -1;
  for (int step = 0; step < 3000 && first_difference < 0; ++step) {
    for (mjData* d : {a.get(), b.get()}) {
      mj_jacSite(&m, d, jac.data(), nullptr, tcp);
      std::array<double, 3> force{};  // N at the tcp
      for (int k = 0; k < 3; ++k) {
        double v = 0;
        for (int j = 0; j < m.nv; ++j)
          v += jac[static_cast<std::size_t>(k * m.nv + j)] * d->qvel[j];
        force[k] = 200 * (target[k] - d->site_xpos[3 * tcp + k]) - 40 * v;
      }
      for (int i = 0; i < 7; ++i) {
        const int dof = m.jnt_dofadr[joint_id(m, i + 1)];
        double tau = d->qfrc_bias[dof] - 0.5 * d->qvel[dof];
        for (int k = 0; k < 3; ++k) tau += jac[static_cast<std::size_t>(k * m.nv + dof)] * force[k];
        d->ctrl[id_of(m, mjOBJ_ACTUATOR, "actuator" + std::to_string(i + 1))] =
            step < 1500 ? tau : 0.0;  // 1.5 s pressed down, then let go
      }
    }
    mj_step(&m, a.get());
    mj_step(dynamic.get(), b.get());
    if (!std::equal(a->qpos, a->qpos + m.nq, b->qpos) ||
        !std::equal(a->qvel, a->qvel + m.nv, b->qvel) || a->ncon != b->ncon) {
      first_difference = step;
    }
    for (int c = 0; c < a->ncon; ++c) {
      const mjContact& con = a->contact[c];
      const int body1 = m.geom_bodyid[con.geom1];
      const int body2 = m.geom_bodyid[con.geom2];
      const bool has_box = body1 == box || body2 == box;
      const bool has_table = con.geom1 == table || con.geom2 == table;
      if (has_box && has_table) {
        ++box_table;
      } else if (has_box) {
        ++robot_box;
        const int other = body1 == box ? body2 : body1;
        if (other == left_finger || other == right_finger) ++finger_box;
      } else if (has_table) {
        ++robot_table;
      }
    }
  }
  MESSAGE("contacts: robot-box ", robot_box, " (fingers ", finger_box, "), robot-table ",
          robot_table, ", box-table ", box_table);
  CHECK(first_difference == -1);
  CHECK(finger_box > 0);
  CHECK(robot_box > finger_box);
  CHECK(robot_table > 0);
  CHECK(box_table > 0);
  CHECK(total_warnings(*a) == 0);
}

TEST_CASE("scenes: UR5e joint bodies, flange and tcp equal UR's DH kinematics") {
  constexpr int kConfigurations = 200;
  constexpr double kTolerance = 1e-9;  // m and rad
  const std::array<std::string, 6> bodies = {"shoulder_link", "upper_arm_link", "forearm_link",
                                             "wrist1_link",   "wrist2_link",    "wrist3_link"};
  for (const std::string file : {"ur5e.xml", "ur5e_box.xml"}) {
    CAPTURE(file);
    UniqueModel m = require_scene(file);
    const tbe::DataPtr d = tbe::make_data(*m);
    const int flange = id_of(*m, mjOBJ_SITE, "flange");
    const int tcp = id_of(*m, mjOBJ_SITE, "tcp");
    REQUIRE(flange >= 0);
    REQUIRE(tcp >= 0);
    std::array<int, 6> body{};
    std::array<int, 6> qadr{};
    for (int i = 0; i < 6; ++i) {
      body[i] = id_of(*m, mjOBJ_BODY, bodies[i]);
      REQUIRE(body[i] >= 0);
      qadr[i] = m->jnt_qposadr[joint_id(*m, i + 1)];
    }
    std::mt19937_64 rng(20240301);
    FrameErrors worst;
    for (int sample = 0; sample < kConfigurations; ++sample) {
      std::array<double, 6> q{};
      for (int i = 0; i < 6; ++i) {
        q[i] = std::uniform_real_distribution<double>(-kUr5eQMax[i], kUr5eQMax[i])(rng);
        d->qpos[qadr[i]] = q[i];
      }
      mj_kinematics(m.get(), d.get());
      const std::array<Eigen::Isometry3d, 7> frames = ur5e_frames(q);
      // tcp: 0.1034 m beyond the flange along its z axis, the hand not turned.
      const Eigen::Isometry3d tcp_dh = frames[6] * Eigen::Translation3d(0, 0, kTcpOffset);
      for (int i = 0; i < 6; ++i) {
        worst.record(frames[i], body_position(*d, body[i]), body_rotation(*d, body[i]));
      }
      worst.record(frames[6], site_position(*d, flange), site_rotation(*d, flange));
      worst.record(tcp_dh, site_position(*d, tcp), site_rotation(*d, tcp));
    }
    MESSAGE(file, ": worst position error ", worst.position, " m, worst angle ", worst.angle,
            " rad over ", kConfigurations, " configurations");
    CHECK(worst.position < kTolerance);
    CHECK(worst.angle < kTolerance);
  }
}

TEST_CASE("scenes: UR5e joint limits and actuators equal the UR5e's specifications") {
  UniqueModel m = require_scene("ur5e_box.xml");
  for (int i = 0; i < 6; ++i) {
    CAPTURE(i + 1);
    const int j = joint_id(*m, i + 1);
    REQUIRE(j >= 0);
    CHECK(m->jnt_type[j] == mjJNT_HINGE);
    CHECK(m->jnt_range[2 * j] == -kUr5eQMax[i]);
    CHECK(m->jnt_range[2 * j + 1] == kUr5eQMax[i]);
    const int a = id_of(*m, mjOBJ_ACTUATOR, "actuator" + std::to_string(i + 1));
    REQUIRE(a >= 0);
    CHECK(m->actuator_trnid[2 * a] == j);
    CHECK(m->actuator_biastype[a] == mjBIAS_NONE);
    CHECK(m->actuator_ctrlrange[2 * a + 1] == kUr5eTauMax[i]);
    CHECK(m->actuator_forcerange[2 * a] == -kUr5eTauMax[i]);
  }
  CHECK(id_of(*m, mjOBJ_JOINT, "joint7") == -1);
  const int dq_max = id_of(*m, mjOBJ_NUMERIC, "ur5e_dq_max");
  REQUIRE(dq_max >= 0);
  CHECK(m->numeric_size[dq_max] == 6);
  CHECK(m->numeric_data[m->numeric_adr[dq_max]] == 3.1416);
}

TEST_CASE("scenes: the UR5e holds still at home under joint impedance, the box rests") {
  UniqueModel m = require_scene("ur5e_box.xml");
  const tbe::DataPtr d = tbe::make_data(*m);
  const int home = id_of(*m, mjOBJ_KEY, "home");
  REQUIRE(home >= 0);
  mj_resetDataKeyframe(m.get(), d.get(), home);
  const std::vector<double> q0(d->qpos, d->qpos + 6);
  const int box = id_of(*m, mjOBJ_BODY, "box");
  const int box_z = m->jnt_qposadr[m->body_jntadr[box]] + 2;
  const double z0 = d->qpos[box_z];
  for (int step = 0; step < 1000; ++step) {
    mj_forward(m.get(), d.get());
    // Joint impedance around home plus gravity and Coriolis compensation.
    for (int i = 0; i < 6; ++i) {
      d->ctrl[i] = d->qfrc_bias[i] + 200.0 * (q0[i] - d->qpos[i]) - 20.0 * d->qvel[i];
    }
    mj_step(m.get(), d.get());
  }
  CHECK(total_warnings(*d) == 0);
  for (int i = 0; i < 6; ++i) {
    CHECK(std::abs(d->qpos[i] - q0[i]) < 1e-3);
  }
  // Only the box touches the table: the arm at home touches nothing.
  const int table = id_of(*m, mjOBJ_GEOM, "table");
  const int box_geom = id_of(*m, mjOBJ_GEOM, "box_geom");
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    CHECK(((con.geom1 == table && con.geom2 == box_geom) ||
           (con.geom1 == box_geom && con.geom2 == table)));
  }
  CHECK(std::abs(d->qpos[box_z] - z0) < 2e-4);
}
