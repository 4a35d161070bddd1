#include "tbe/engine/mujoco/scene.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <mutex>
#include <system_error>

#include <mujoco/mjxmacro.h>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/guard.hpp"

namespace tbe {
namespace {

// mj_loadXML goes through MuJoCo's global virtual file system and parser state; serialise it.
std::mutex& loader_mutex() {
  static std::mutex m;
  return m;
}

std::string one_line(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

int require_id(const mjModel& m, mjtObj type, const char* what, const std::string& n,
               const std::string& scene) {
  const int id = mj_name2id(&m, type, n.c_str());
  if (id < 0) throw SceneError(scene + ": required " + what + " '" + n + "' is missing");
  return id;
}

int actuator_for_joint(const mjModel& m, int joint) {
  for (int a = 0; a < m.nu; ++a) {
    if (m.actuator_trntype[a] == mjTRN_JOINT && m.actuator_trnid[2 * a] == joint) return a;
  }
  return -1;
}

bool is_collision_geom(const mjModel& m, int g) {
  return m.geom_contype[g] != 0 || m.geom_conaffinity[g] != 0;
}

int first_box_geom(const mjModel& m, int body, const std::string& scene) {
  for (int g = 0; g < m.ngeom; ++g) {
    if (m.geom_bodyid[g] == body && m.geom_type[g] == mjGEOM_BOX && is_collision_geom(m, g)) {
      return g;
    }
  }
  throw SceneError(scene + ": body 'box' has no collision geom of type box");
}

// FNV-1a over raw bytes.
class Fnv {
 public:
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h_ ^= b[i];
      h_ *= 0x100000001b3ULL;
    }
  }
  template <class T>
  void array(const T* p, std::size_t n) {
    bytes(p, n * sizeof(T));
  }
  [[nodiscard]] std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
};

}  // namespace

std::string scene_fingerprint(const mjModel& m) {
  Fnv h;
  const int counts[] = {m.nq, m.nv, m.nu, m.nbody, m.njnt, m.ngeom, m.nsite, m.nmesh};
  h.array(counts, std::size(counts));
  h.array(m.names, static_cast<std::size_t>(m.nnames));
  h.array(m.body_parentid, static_cast<std::size_t>(m.nbody));
  h.array(m.body_pos, 3 * static_cast<std::size_t>(m.nbody));
  h.array(m.body_quat, 4 * static_cast<std::size_t>(m.nbody));
  h.array(m.jnt_type, static_cast<std::size_t>(m.njnt));
  h.array(m.geom_type, static_cast<std::size_t>(m.ngeom));
  h.array(m.geom_bodyid, static_cast<std::size_t>(m.ngeom));
  h.array(m.geom_size, 3 * static_cast<std::size_t>(m.ngeom));
  h.array(m.geom_pos, 3 * static_cast<std::size_t>(m.ngeom));
  h.array(m.geom_quat, 4 * static_cast<std::size_t>(m.ngeom));
  h.array(m.geom_rgba, 4 * static_cast<std::size_t>(m.ngeom));
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h.value()));
  return hex;
}

ModelPtr adopt_model(mjModel* m) {
  return ModelPtr(m, [](const mjModel* p) { mj_deleteModel(const_cast<mjModel*>(p)); });
}

void validate_finite(const mjModel& m, const std::string& name) {
  // Walk every real-valued array of mjModel through MuJoCo's own X-macro list of its buffers.
  auto check = [&](const char* field, const auto* data, long n) {
    for (long i = 0; i < n; ++i) {
      if (!std::isfinite(static_cast<double>(data[i]))) {
        throw SceneError(name + ": non-finite value in model field '" + field + "'");
      }
    }
  };
  const mjModel* mp = &m;
  MJMODEL_POINTERS_PREAMBLE(mp)
  const int njmax = m.njmax;
  (void)njmax;
#define TBE_CHECK_mjtNum(name_, nr, nc) check(#name_, m.name_, static_cast<long>(nr) * (nc));
#define TBE_CHECK_float(name_, nr, nc) check(#name_, m.name_, static_cast<long>(nr) * (nc));
#define TBE_CHECK_int(name_, nr, nc)
#define TBE_CHECK_mjtByte(name_, nr, nc)
#define TBE_CHECK_char(name_, nr, nc)
#define X(type, name_, nr, nc) TBE_CHECK_##type(name_, m.nr, nc)
  MJMODEL_POINTERS
#undef X
#undef TBE_CHECK_mjtNum
#undef TBE_CHECK_float
#undef TBE_CHECK_int
#undef TBE_CHECK_mjtByte
#undef TBE_CHECK_char
  const mjOption& o = m.opt;
#define X(type, name_) check(#name_, &o.name_, 1);
  MJOPTION_FLOATS
#undef X
#define X(name_, n) check(#name_, o.name_, n);
  MJOPTION_VECTORS
#undef X
  if (!(o.timestep > 0)) throw SceneError(name + ": option timestep must be positive");
}

ModelPtr load_model(const std::filesystem::path& path) {
  const std::string name = path.string();
  // The OS and MuJoCo read a path up to its first NUL: it would name another file, silently.
  if (name.find('\0') != std::string::npos) {
    throw SceneError("a scene path must not hold a NUL byte");
  }
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) throw SceneError(name + ": no such file");
  if (std::filesystem::is_directory(status)) throw SceneError(name + ": is a directory");
  // A FIFO or a device would block or never end: refused before it is opened.
  if (!std::filesystem::is_regular_file(status)) throw SceneError(name + ": not a regular file");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw SceneError(name + ": cannot be read");
    char first[4] = {};
    probe.read(first, sizeof(first));
    // A compiled .mjb model starts with the int 54321 (0x0000d431); MJCF is text.
    if (probe.gcount() == 4 && first[0] == '\x31' && first[1] == '\xd4' && first[2] == 0 &&
        first[3] == 0) {
      throw SceneError(name + ": is a binary .mjb model; tbe loads MJCF (.xml) scenes only");
    }
  }
  char error[1024] = "";
  mjModel* raw = nullptr;
  {
    std::lock_guard lock(loader_mutex());
    take_last_warning();  // drop a warning left over from an earlier call on this thread
    guarded([&] { raw = mj_loadXML(name.c_str(), nullptr, error, sizeof(error)); });
  }
  if (!raw) throw SceneError(name + ": " + one_line(error[0] ? error : "MuJoCo could not load it"));
  ModelPtr model = adopt_model(raw);
  if (error[0]) throw SceneError(name + ": MuJoCo warning: " + one_line(error));
  const std::string warning = take_last_warning();
  if (!warning.empty()) throw SceneError(name + ": MuJoCo warning: " + one_line(warning));
  validate_finite(*model, name);
  return model;
}

ModelPtr load_model_from_string(const std::string& xml, const std::string& name) {
  // MuJoCo 2.2 parses XML only from files or its VFS; the VFS keeps it in memory.
  char error[1024] = "";
  mjModel* raw = nullptr;
  {
    std::lock_guard lock(loader_mutex());
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    const char* file = "tbe_inline_model.xml";
    if (mj_makeEmptyFileVFS(vfs.get(), file, static_cast<int>(xml.size())) != 0) {
      throw SceneError(name + ": cannot stage the model in MuJoCo's VFS");
    }
    const int slot = mj_findFileVFS(vfs.get(), file);
    std::copy(xml.begin(), xml.end(), static_cast<char*>(vfs->filedata[slot]));
    take_last_warning();
    guarded([&] { raw = mj_loadXML(file, vfs.get(), error, sizeof(error)); });
    mj_deleteVFS(vfs.get());
  }
  if (!raw) throw SceneError(name + ": " + one_line(error[0] ? error : "MuJoCo could not load it"));
  ModelPtr model = adopt_model(raw);
  if (error[0]) throw SceneError(name + ": MuJoCo warning: " + one_line(error));
  const std::string warning = take_last_warning();
  if (!warning.empty()) throw SceneError(name + ": MuJoCo warning: " + one_line(warning));
  validate_finite(*model, name);
  return model;
}

namespace {

// The id of the object `n` of `type`, SceneError "SCENE: robot KEY 'n' is missing" if none.
int robot_id(const mjModel& m, mjtObj type, const char* key, const std::string& n,
             const std::string& scene) {
  const int id = mj_name2id(&m, type, n.c_str());
  if (id < 0) throw SceneError(scene + ": robot." + key + " '" + n + "' is missing");
  return id;
}

[[noreturn]] void robot_error(const std::string& scene, const char* key, const std::string& n,
                              const std::string& what) {
  throw SceneError(scene + ": robot." + key + " '" + n + "' " + what);
}

// Whether body b is `root` or below it.
bool in_subtree(const mjModel& m, int b, int root) {
  while (b > 0 && b != root) b = m.body_parentid[b];
  return b == root;
}

}  // namespace

PandaIndex index_panda_scene(const mjModel& m, const std::string& scene,
                             const ObjectSelection& object, const RobotDescription& robot) {
  validate(robot);
  PandaIndex ix;
  ix.robot = robot;
  ix.joints = static_cast<int>(robot.joints());
  ix.arm_joint.fill(-1);
  ix.arm_qpos.fill(-1);
  ix.arm_dof.fill(-1);
  ix.arm_actuator.fill(-1);
  for (int j = 0; j < ix.joints; ++j) {
    const std::string& jn = robot.arm_joints[j];
    const int id = robot_id(m, mjOBJ_JOINT, "arm_joints", jn, scene);
    if (m.jnt_type[id] != mjJNT_HINGE) robot_error(scene, "arm_joints", jn, "is not a hinge");
    ix.arm_joint[j] = id;
    ix.arm_qpos[j] = m.jnt_qposadr[id];
    ix.arm_dof[j] = m.jnt_dofadr[id];
    ix.q_min[j] = m.jnt_range[2 * id];
    ix.q_max[j] = m.jnt_range[2 * id + 1];
    if (!m.jnt_limited[id] || !(ix.q_min[j] < ix.q_max[j])) {
      robot_error(scene, "arm_joints", jn, "has no valid range");
    }
    if (j > 0 && !in_subtree(m, m.jnt_bodyid[id], m.jnt_bodyid[ix.arm_joint[j - 1]])) {
      robot_error(scene, "arm_joints", jn,
                  "is not below '" + robot.arm_joints[j - 1] + "' (list them base to tip)");
    }
    const std::string& an = robot.arm_actuators[j];
    const int act = robot_id(m, mjOBJ_ACTUATOR, "arm_actuators", an, scene);
    const double* gear = m.actuator_gear + 6 * act;
    if (m.actuator_trntype[act] != mjTRN_JOINT || m.actuator_trnid[2 * act] != id) {
      robot_error(scene, "arm_actuators", an, "does not drive joint '" + jn + "'");
    }
    if (m.actuator_dyntype[act] != mjDYN_NONE || m.actuator_gaintype[act] != mjGAIN_FIXED ||
        m.actuator_biastype[act] != mjBIAS_NONE || m.actuator_gainprm[10 * act] != 1 ||
        gear[0] != 1) {
      robot_error(scene, "arm_actuators", an, "is not a torque motor (motor, gear 1)");
    }
    ix.arm_actuator[j] = act;
    ix.tau_max[j] = m.actuator_ctrllimited[act] ? m.actuator_ctrlrange[2 * act + 1] : 0.0;
  }
  // The robot: the base (the first arm joint's body's parent) and every body below it.
  const int base = m.body_parentid[m.jnt_bodyid[ix.arm_joint[0]]];
  for (int b = 0; b < m.nbody; ++b) {
    if (b == base || (b > base && in_subtree(m, b, base))) ix.robot_bodies.push_back(b);
  }
  const int tip = m.jnt_bodyid[ix.arm_joint[ix.joints - 1]];
  for (int f = 0; f < 2; ++f) {
    const std::string& jn = robot.finger_joints[f];
    const int id = robot_id(m, mjOBJ_JOINT, "finger_joints", jn, scene);
    if (m.jnt_type[id] != mjJNT_SLIDE) robot_error(scene, "finger_joints", jn, "is not a slide");
    if (!in_subtree(m, m.jnt_bodyid[id], tip)) {
      robot_error(scene, "finger_joints", jn,
                  "is not below the last arm joint '" + robot.arm_joints.back() + "'");
    }
    ix.finger_joint[f] = id;
    ix.finger_qpos[f] = m.jnt_qposadr[id];
    ix.finger_dof[f] = m.jnt_dofadr[id];
    const std::string& an = robot.finger_actuators[f];
    const int a = robot_id(m, mjOBJ_ACTUATOR, "finger_actuators", an, scene);
    if (m.actuator_trntype[a] != mjTRN_JOINT || m.actuator_trnid[2 * a] != id) {
      robot_error(scene, "finger_actuators", an, "does not drive joint '" + jn + "'");
    }
    if (m.actuator_gaintype[a] != mjGAIN_FIXED || m.actuator_biastype[a] != mjBIAS_AFFINE) {
      robot_error(scene, "finger_actuators", an, "is not a position servo");
    }
    ix.finger_actuator.push_back(a);
  }
  std::vector<int> hand_side;
  for (const std::string& bn : robot.contact_bodies) {
    const int id = robot_id(m, mjOBJ_BODY, "contact_bodies", bn, scene);
    if (!in_subtree(m, id, base)) robot_error(scene, "contact_bodies", bn, "is not on the robot");
    hand_side.push_back(id);
  }
  ix.tcp_site = robot_id(m, mjOBJ_SITE, "tcp_site", robot.tcp_site, scene);
  ix.hand_body = m.site_bodyid[ix.tcp_site];
  if (!in_subtree(m, ix.hand_body, tip)) {
    robot_error(scene, "tcp_site", robot.tcp_site,
                "is not below the last arm joint '" + robot.arm_joints.back() + "'");
  }
  // Every joint from the base to the tcp is an arm joint: a list that leaves one out (the
  // Panda's joint7 of a 6-joint list) would let it swing free.
  for (int b = ix.hand_body; b != base; b = m.body_parentid[b]) {
    for (int k = 0; k < m.body_jntnum[b]; ++k) {
      const int jid = m.body_jntadr[b] + k;
      if (std::find(ix.arm_joint.begin(), ix.arm_joint.end(), jid) != ix.arm_joint.end()) continue;
      const char* jn = mj_id2name(&m, mjOBJ_JOINT, jid);
      throw SceneError(scene + ": robot.arm_joints does not list joint '" + (jn ? jn : "?") +
                       "', which moves the tcp");
    }
  }
  for (int g = 0; g < m.ngeom; ++g) {
    if (!is_collision_geom(m, g)) continue;
    for (int b : ix.robot_bodies) {
      if (m.geom_bodyid[g] == b) ix.robot_geoms.push_back(g);
    }
    for (int b : hand_side) {
      if (m.geom_bodyid[g] == b) ix.hand_side_geoms.push_back(g);
    }
  }
  if (ix.hand_side_geoms.empty())
    throw SceneError(scene + ": the robot's contact_bodies have no collision geoms");
  ix.flange_site = mj_name2id(&m, mjOBJ_SITE, "flange");
  if (!robot.home_keyframe.empty()) {
    ix.home_key = mj_name2id(&m, mjOBJ_KEY, robot.home_keyframe.c_str());
    if (ix.home_key < 0 && robot.home_keyframe != RobotDescription{}.home_keyframe) {
      throw SceneError(scene + ": robot.home_keyframe '" + robot.home_keyframe + "' is missing");
    }
  }
  ix.object = read_scene_object(m, scene, object, ix.robot_bodies.front(), ix.home_key);
  return ix;
}

PandaScene PandaScene::load(const std::filesystem::path& path, const ObjectSelection& object,
                            const RobotDescription& robot) {
  PandaScene s;
  s.model = load_model(path);
  s.index = index_panda_scene(*s.model, path.string(), object, robot);
  s.path = path;
  return s;
}

PandaScene with_timestep(const PandaScene& scene, double timestep) {
  if (!(timestep > 0 && timestep <= 0.02)) {
    throw InputError("physics timestep must be in (0, 0.02] s");
  }
  mjModel* copy = nullptr;
  guarded([&] { copy = mj_copyModel(nullptr, scene.model.get()); });
  if (!copy) throw MujocoError("mj_copyModel failed");
  copy->opt.timestep = timestep;
  PandaScene out = scene;
  out.model = adopt_model(copy);
  return out;
}

PlanarIndex index_planar_scene(const mjModel& m, const std::string& scene) {
  PlanarIndex ix;
  const char* probe_joints[] = {"probe_x", "probe_y"};
  for (int k = 0; k < 2; ++k) {
    const int id = require_id(m, mjOBJ_JOINT, "joint", probe_joints[k], scene);
    ix.probe_qpos[k] = m.jnt_qposadr[id];
    ix.probe_dof[k] = m.jnt_dofadr[id];
    ix.probe_actuator[k] = actuator_for_joint(m, id);
    if (ix.probe_actuator[k] < 0) {
      throw SceneError(scene + ": joint '" + probe_joints[k] + "' has no actuator");
    }
  }
  const char* box_joints[] = {"box_x", "box_y", "box_yaw"};
  for (int k = 0; k < 3; ++k) {
    const int id = require_id(m, mjOBJ_JOINT, "joint", box_joints[k], scene);
    ix.box_qpos[k] = m.jnt_qposadr[id];
    ix.box_dof[k] = m.jnt_dofadr[id];
  }
  const int probe = require_id(m, mjOBJ_BODY, "body", "probe", scene);
  for (int g = 0; g < m.ngeom && ix.probe_geom < 0; ++g) {
    if (m.geom_bodyid[g] == probe && is_collision_geom(m, g)) ix.probe_geom = g;
  }
  if (ix.probe_geom < 0) throw SceneError(scene + ": body 'probe' has no collision geom");
  const int box = require_id(m, mjOBJ_BODY, "body", "box", scene);
  ix.box_geom = first_box_geom(m, box, scene);
  for (int k = 0; k < 3; ++k) ix.box_half_size[k] = m.geom_size[3 * ix.box_geom + k];
  return ix;
}

PlanarScene PlanarScene::load(const std::filesystem::path& path) {
  PlanarScene s;
  s.model = load_model(path);
  s.index = index_planar_scene(*s.model, path.string());
  s.path = path;
  return s;
}

std::filesystem::path default_scene_dir() {
  if (const char* env = std::getenv("TBE_SCENE_DIR"); env && *env) return env;
  std::error_code ec;
  if (std::filesystem::is_directory(TBE_DEFAULT_SCENE_DIR, ec)) return TBE_DEFAULT_SCENE_DIR;
  return TBE_INSTALLED_SCENE_DIR;
}

}  // namespace tbe
