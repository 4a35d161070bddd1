// Poses, the random number generator, the robot's joint state, scenes, the belief and its priors.
#include <cmath>
#include <string>

#include "common.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/task/scenario.hpp"
#include "tbe/kernels/object_distance.hpp"

namespace tbe::python {

namespace {

// The columns of a Belief, in the order the views are named.
constexpr const char* kColumns[] = {"x", "y", "z", "qw", "qx", "qy", "qz", "log_w"};

AlignedVector& column(Belief& b, int c) {
  AlignedVector* cols[] = {&b.x, &b.y, &b.z, &b.qw, &b.qx, &b.qy, &b.qz, &b.log_w};
  return *cols[c];
}

// A belief from numpy arrays: position (n, 3); quaternion (n, 4) (normalised; w x y z) or yaw
// (n,); log_weights (n,) (-inf allowed: weight 0), default uniform.
Belief belief_from_arrays(const py::object& position, const py::object& quaternion,
                          const py::object& yaw, const py::object& log_weights) {
  const py::array pos = doubles(position, "position", {-1, 3});
  const std::size_t n = length(pos);
  if (quaternion.is_none() == yaw.is_none()) {
    throw InputError("Belief.from_arrays: give exactly one of quaternion (n, 4) and yaw (n,)");
  }
  Belief b(n);
  const double* p = data_of(pos);
  for (std::size_t i = 0; i < n; ++i) {
    b.x[i] = p[3 * i];
    b.y[i] = p[3 * i + 1];
    b.z[i] = p[3 * i + 2];
  }
  const auto n_ = static_cast<py::ssize_t>(n);
  if (!quaternion.is_none()) {
    const py::array q = doubles(quaternion, "quaternion", {n_, 4});
    const double* qd = data_of(q);
    for (std::size_t i = 0; i < n; ++i) {
      const double* r = qd + 4 * i;
      const auto u = normalised_quat({r[0], r[1], r[2], r[3]},
                                     "Belief.from_arrays: quaternion row " + std::to_string(i));
      b.qw[i] = u[0];
      b.qx[i] = u[1];
      b.qy[i] = u[2];
      b.qz[i] = u[3];
    }
  } else {
    const py::array y = doubles(yaw, "yaw", {n_});
    const double* yd = data_of(y);
    for (std::size_t i = 0; i < n; ++i) {
      const auto q = with_yaw(yd[i]);
      b.qw[i] = q[0];
      b.qx[i] = q[1];
      b.qy[i] = q[2];
      b.qz[i] = q[3];
    }
  }
  if (!log_weights.is_none()) {
    const py::array w = doubles(log_weights, "log_weights", {n_}, Finite::or_minus_inf);
    std::copy_n(data_of(w), n, b.log_w.begin());
  } else {
    std::fill(b.log_w.begin(), b.log_w.end(), -std::log(static_cast<double>(n)));
  }
  return b;
}

// A Pose from Python: a finite position and the quaternion normalised (any finite, non-zero
// norm); InputError naming `what` otherwise.
Pose checked_pose(const std::array<double, 3>& pos, const std::array<double, 4>& quat,
                  const std::string& what) {
  Pose p;
  p.pos = pos;
  p.quat = normalised_quat(quat, what);
  validate(p, what);
  return p;
}

// A JointState with `field` replaced by v, if validate(JointState) takes it.
template <class Array>
void set_checked(JointState& s, Array JointState::*field, const Array& v, const char* name) {
  JointState t = s;
  t.*field = v;
  validate(t, std::string("JointState.") + name);
  s = t;
}

}  // namespace

void bind_belief(py::module_& m) {
  py::class_<Pose>(m, "Pose", R"(A box pose: position (m, world) and unit quaternion (w x y z).

Every way in checks it: the position must be finite, the quaternion finite and non-zero (it is
normalised, whatever its scale); anything else is a tbe.InputError.)")
      .def(py::init<>())
      .def(py::init([](std::array<double, 3> pos, std::array<double, 4> quat) {
             return checked_pose(pos, quat, "Pose");
           }),
           py::arg("pos"), py::arg("quat") = std::array<double, 4>{1, 0, 0, 0})
      .def_static(
          "planar",
          [](double x, double y, double z, double yaw) {
            if (!std::isfinite(yaw)) {
              throw InputError("Pose.planar: yaw is " + std::to_string(yaw) + " (must be finite)");
            }
            Pose p;
            p.pos = {x, y, z};
            p.quat = with_yaw(yaw);
            validate(p, "Pose.planar");
            return p;
          },
          py::arg("x"), py::arg("y"), py::arg("z"), py::arg("yaw"),
          "A pose at (x, y, z) turned by yaw (rad) about world z.")
      .def_property(
          "pos", [](const Pose& p) { return p.pos; },
          [](Pose& p, const std::array<double, 3>& pos) {
            p = checked_pose(pos, p.quat, "Pose.pos");
          })
      .def_property(
          "quat", [](const Pose& p) { return p.quat; },
          [](Pose& p, const std::array<double, 4>& q) { p = checked_pose(p.pos, q, "Pose.quat"); })
      .def_property_readonly("yaw", [](const Pose& p) { return yaw_of(p.quat); })
      .def("__repr__", [](const Pose& p) {
        return "Pose(pos=(" + std::to_string(p.pos[0]) + ", " + std::to_string(p.pos[1]) + ", " +
               std::to_string(p.pos[2]) + "), yaw=" + std::to_string(yaw_of(p.quat)) + ")";
      });
  m.def(
      "yaw_of", [](std::array<double, 4> q) { return yaw_of(q); }, py::arg("quat"));

  py::enum_<RngPurpose>(m, "RngPurpose")
      .value("prior", RngPurpose::prior)
      .value("candidate_particle", RngPurpose::candidate_particle)
      .value("candidate_point", RngPurpose::candidate_point)
      .value("ik_restart", RngPurpose::ik_restart)
      .value("resample", RngPurpose::resample)
      .value("resample_noise", RngPurpose::resample_noise)
      .value("uninformed_choice", RngPurpose::uninformed_choice)
      .value("sensor_noise", RngPurpose::sensor_noise)
      .value("experiment", RngPurpose::experiment)
      .value("true_pose", RngPurpose::true_pose)
      .value("move", RngPurpose::move);
  py::class_<Rng>(m, "Rng", "The engine's counter-based, splittable generator (tbe::Rng).")
      .def(py::init<std::uint64_t>(), py::arg("seed"))
      .def("split", py::overload_cast<std::uint64_t>(&Rng::split, py::const_), py::arg("index"))
      .def("split", py::overload_cast<RngPurpose>(&Rng::split, py::const_), py::arg("purpose"))
      .def("uniform", py::overload_cast<>(&Rng::uniform))
      .def("normal", py::overload_cast<>(&Rng::normal))
      .def("next_u64", &Rng::next_u64)
      .def_property_readonly("key", &Rng::key);

  py::class_<JointState>(m, "JointState", R"(Arm q, dq (7 each, rad, rad/s), fingers (2 each, m).

Each assignment is checked (tbe.InputError naming the field): finite, |q| <= 2 pi rad,
|dq| <= 10 rad/s, finger_q in [-0.01, 0.05] m, |finger_dq| <= 1 m/s.)")
      .def(py::init<>())
      .def_property(
          "q", [](const JointState& s) { return s.q; },
          [](JointState& s, const std::array<double, kMaxArmDof>& v) {
            set_checked(s, &JointState::q, v, "q");
          })
      .def_property(
          "dq", [](const JointState& s) { return s.dq; },
          [](JointState& s, const std::array<double, kMaxArmDof>& v) {
            set_checked(s, &JointState::dq, v, "dq");
          })
      .def_property(
          "finger_q", [](const JointState& s) { return s.finger_q; },
          [](JointState& s, const std::array<double, 2>& v) {
            set_checked(s, &JointState::finger_q, v, "finger_q");
          })
      .def_property(
          "finger_dq", [](const JointState& s) { return s.finger_dq; },
          [](JointState& s, const std::array<double, 2>& v) {
            set_checked(s, &JointState::finger_dq, v, "finger_dq");
          });

  py::class_<PandaScene>(m, "PandaScene", "A validated MJCF scene of the Panda and one object.")
      .def_static(
          "load",
          [](const py::object& path, const py::object& config) {
            const std::filesystem::path p =
                path.is_none() ? default_scene_dir() / "panda_box.xml" : path_arg(path);
            const EpisodeConfig ep = episode_config_of(config);
            return without_gil([&] { return PandaScene::load(p, ep.object, ep.robot); });
          },
          py::arg("path") = py::none(), py::arg("config") = py::none(),
          "Loads `path` (str, bytes or os.PathLike; default: the shipped scenes/panda_box.xml). "
          "config (a tbe.Config or a dict of YAML keys): its `object: {body, support}` names the "
          "object and its support, as tbe_sim --config does (default: the scene's one body on a "
          "free joint, the plane under it), and its `robot:` section the arm by its names "
          "(default: the Panda's); a name the scene lacks is a tbe.SceneError.")
      .def(
          "with_timestep", [](const PandaScene& s, double dt) { return with_timestep(s, dt); },
          py::arg("dt"), "A copy whose model steps at dt seconds (0 < dt <= 0.02).")
      .def_property_readonly("path", [](const PandaScene& s) { return s.path.string(); })
      .def_property_readonly("timestep", [](const PandaScene& s) { return s.model->opt.timestep; })
      .def_property_readonly("box_half_size",
                             [](const PandaScene& s) { return s.index.object.bound_half; })
      .def_property_readonly(
          "object", [](const PandaScene& s) { return *s.index.object.shape; },
          "The object tbe localises (tbe.ObjectShape): its geoms, footprint and widths.")
      .def_property_readonly(
          "object_body", [](const PandaScene& s) { return s.index.object.body_name; },
          "The object's body name in the scene (\"\" if unnamed).")
      .def_property_readonly(
          "object_support", [](const PandaScene& s) { return s.index.object.support_name; },
          "The name of the plane geom the object rests on (\"\" if unnamed).")
      .def("nominal_box_pose", &nominal_box_pose)
      .def("home_state", &home_state);
  m.def("default_scene_dir", [] { return default_scene_dir().string(); });

  py::class_<Belief> belief(m, "Belief", R"(The particle belief, structure-of-arrays.

Columns x, y, z, qw, qx, qy, qz, log_w are writable numpy views of the engine's own arrays (no
copy; each keeps the Belief alive). They stay valid for the Belief's whole life: nothing in the
bindings reallocates its columns (there is no resize from Python, and ParticleFilter copies a
resampled belief back into the same storage). A write through a view is what the engine sees
next. Do not write through a view while another thread runs the engine on the same Belief.)");
  belief.def(py::init([](std::size_t n) { return Belief(n); }), py::arg("n"))
      .def_static("from_arrays", &belief_from_arrays, py::arg("position"),
                  py::arg("quaternion") = py::none(), py::arg("yaw") = py::none(),
                  py::arg("log_weights") = py::none())
      .def("__len__", &Belief::size)
      .def_property_readonly("size", &Belief::size)
      .def("copy", [](const Belief& b) { return b; })
      .def("pose",
           [](const Belief& b, std::size_t i) {
             if (i >= b.size()) throw py::index_error("particle index out of range");
             return b.pose(i);
           })
      .def("normalise", &Belief::normalise,
           "Shifts the log-weights to log-sum-exp 0; True if all were zero (reset to uniform).")
      .def("weights",
           [](const Belief& b) {
             const auto w = b.weights();
             return copy_of(w.data(), {static_cast<py::ssize_t>(w.size())});
           })
      .def(
          "yaw",
          [](const Belief& b) {
            py::array_t<double> out(static_cast<py::ssize_t>(b.size()));
            for (std::size_t i = 0; i < b.size(); ++i)
              out.mutable_at(static_cast<py::ssize_t>(i)) = b.yaw(i);
            return out;
          },
          "Every particle's yaw (rad), a new array.")
      .def(
          "position",
          [](const Belief& b) {
            py::array_t<double> out({static_cast<py::ssize_t>(b.size()), py::ssize_t{3}});
            auto o = out.mutable_unchecked<2>();
            for (std::size_t i = 0; i < b.size(); ++i) {
              const auto r = static_cast<py::ssize_t>(i);
              o(r, 0) = b.x[i];
              o(r, 1) = b.y[i];
              o(r, 2) = b.z[i];
            }
            return out;
          },
          "Positions (n, 3), a new array (the columns x, y, z are the views).")
      .def_property_readonly("effective_sample_size", &Belief::effective_sample_size)
      .def("weighted_mean", &Belief::weighted_mean);
  for (int c = 0; c < 8; ++c) {
    belief.def_property_readonly(kColumns[c], py::cpp_function([c](const py::object& self) {
                                   return column_view(column(self.cast<Belief&>(), c), self);
                                 }),
                                 "A writable view of this column (n,), no copy.");
  }

  py::class_<PriorConfig>(m, "PriorConfig",
                          "The Gaussian mixture prior: mode poses, their weights (empty: equal), "
                          "sigma_pos (m) and sigma_yaw (rad).")
      .def(py::init<>())
      .def_readwrite("modes", &PriorConfig::modes)
      .def_readwrite("weights", &PriorConfig::weights)
      .def_readwrite("sigma_pos", &PriorConfig::sigma_pos)
      .def_readwrite("sigma_yaw", &PriorConfig::sigma_yaw);
  m.def(
      "bimodal_prior",
      [](const Pose& centre, std::array<double, 2> offset, double sigma_pos, double sigma_yaw) {
        PriorModes modes;
        modes.offset = offset;
        return bimodal_prior(centre, modes, sigma_pos, sigma_yaw);
      },
      py::arg("centre"), py::arg("offset") = std::array<double, 2>{0.0, 0.1},
      py::arg("sigma_pos") = 0.05, py::arg("sigma_yaw") = 0.4,
      "The paper's prior: modes at centre +- offset (m, world x y).");
  m.def(
      "sample_prior",
      [](const PriorConfig& cfg, std::size_t n, const Rng& rng) {
        return without_gil([&] { return sample_prior(cfg, n, rng); });
      },
      py::arg("prior"), py::arg("n"), py::arg("rng"));
  m.def("prior_log_density", &prior_log_density, py::arg("prior"), py::arg("pose"));
}

}  // namespace tbe::python
