// The config (the YAML keys), the planner and its result, the particle filter, the grasp.
#include <cmath>
#include <memory>
#include <string>

#include "common.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/filter/particle_filter.hpp"
#include "tbe/engine/planning/planner.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/engine/task/grasp.hpp"
#include "tbe/engine/task/scenario.hpp"
#include "tbe/sim/simulated_config.hpp"

namespace tbe::python {

namespace {

// The YAML text of a mapping of config keys: each key and value as JSON, which is YAML's flow
// syntax, so tbe::parse_simulated_config checks every key and value as it checks a file.
std::string yaml_of(const py::dict& items) {
  const py::module_ json = py::module_::import("json");
  const py::cpp_function plain([](const py::object& o) -> py::object {
    if (py::hasattr(o, "tolist")) return o.attr("tolist")();  // numpy scalars and arrays
    throw py::type_error("not a number, word, boolean or list");
  });
  std::string text;
  for (const auto& [k, v] : items) {
    if (!py::isinstance<py::str>(k)) throw InputError("<config>: every key must be a string");
    const std::string key = k.cast<std::string>();
    std::string value;
    try {
      value = json.attr("dumps")(v, py::arg("default") = plain).cast<std::string>();
    } catch (const py::error_already_set&) {
      throw InputError("<config>: key '" + key + "' must be a number, word, boolean or list");
    }
    text += json.attr("dumps")(key).cast<std::string>() + ": " + value + "\n";
  }
  return text;
}

SimulatedEpisodeConfig config_of(const py::object& config, const py::kwargs& kwargs) {
  SimulatedEpisodeConfig base;
  if (!config.is_none()) {
    if (py::isinstance<SimulatedEpisodeConfig>(config)) {
      base = config.cast<SimulatedEpisodeConfig>();
    } else if (py::isinstance<py::dict>(config)) {
      base = parse_simulated_config(yaml_of(config.cast<py::dict>()), "<config>");
    } else {
      throw InputError("config must be a tbe.Config or a dict of YAML keys");
    }
  }
  if (kwargs.empty()) return base;
  return parse_simulated_config(yaml_of(kwargs), "<config>", base);
}

// The planner with what it points to: its scene and its rollout pool, owned here so that they
// outlive it whatever Python does with the objects it was made from.
struct PyPlanner {
  PandaScene scene;
  SimulatedEpisodeConfig config;
  std::unique_ptr<RolloutPool> pool;
  std::unique_ptr<Planner> planner;

  PyPlanner(PandaScene s, SimulatedEpisodeConfig c, int threads)
      : scene(std::move(s)), config(std::move(c)) {
    pool = std::make_unique<RolloutPool>(scene.model, threads);
    planner = std::make_unique<Planner>(scene, *pool, config.episode.planner, config.episode.world);
  }
};

struct PyFilter {
  PandaScene scene;
  std::unique_ptr<RolloutPool> pool;
  std::unique_ptr<ParticleFilter> filter;

  PyFilter(PandaScene s, const SimulatedEpisodeConfig& c, int threads) : scene(std::move(s)) {
    pool = std::make_unique<RolloutPool>(scene.model, threads);
    filter = std::make_unique<ParticleFilter>(scene, *pool, c.episode.filter, c.episode.world);
  }
};

// Runs f(work) on a copy of b and copies the result back into b's own columns, so that numpy
// views of b stay valid (resampling replaces a belief's vectors).
template <class F>
auto on_copy(Belief& b, F&& f) {
  Belief work = b;
  auto out = without_gil([&] { return f(work); });
  if (work.size() != b.size()) throw Error("the filter changed the number of particles");
  AlignedVector* to[] = {&b.x, &b.y, &b.z, &b.qw, &b.qx, &b.qy, &b.qz, &b.log_w};
  const AlignedVector* from[] = {&work.x,  &work.y,  &work.z,  &work.qw,
                                 &work.qx, &work.qy, &work.qz, &work.log_w};
  for (int c = 0; c < 8; ++c) std::copy(from[c]->begin(), from[c]->end(), to[c]->begin());
  return out;
}

py::array_t<double> rows7(const std::vector<double>& flat) {
  return copy_of(flat.data(), {static_cast<py::ssize_t>(flat.size() / kMaxArmDof), kMaxArmDof});
}

py::array_t<double> vector_array(const std::vector<double>& v) {
  return copy_of(v.data(), {static_cast<py::ssize_t>(v.size())});
}

template <class T>
py::array_t<std::int64_t> index_array(const std::vector<T>& items, std::size_t T::*field) {
  py::array_t<std::int64_t> out(static_cast<py::ssize_t>(items.size()));
  for (std::size_t i = 0; i < items.size(); ++i) {
    out.mutable_at(static_cast<py::ssize_t>(i)) = static_cast<std::int64_t>(items[i].*field);
  }
  return out;
}

JointTrajectory trajectory_of(const py::object& q, const py::object& dq, double dt,
                              double finger_width) {
  const py::array qa = doubles(q, "q", {-1, kMaxArmDof});
  JointTrajectory t;
  t.dt = dt;
  t.finger_width = finger_width;
  t.q.assign(data_of(qa), data_of(qa) + qa.size());
  if (dq.is_none()) {
    t.dq.assign(t.q.size(), 0.0);
  } else {
    const py::array da = doubles(dq, "dq", {qa.shape(0), kMaxArmDof});
    t.dq.assign(data_of(da), data_of(da) + da.size());
  }
  if (!(dt > 0) || !std::isfinite(dt)) throw InputError("dt must be positive");
  return t;
}

py::dict report_dict(const PredictReport& p) {
  return py::dict(py::arg("invalid") = p.invalid, py::arg("full_physics") = p.full_physics,
                  py::arg("touched") = p.touched, py::arg("physics_steps") = p.physics_steps,
                  py::arg("moved") = p.moved, py::arg("arm_only_failed") = p.arm_only_failed);
}
py::dict report_dict(const WeightUpdate& u) {
  return py::dict(py::arg("dropped") = u.dropped, py::arg("all_rejected") = u.all_rejected,
                  py::arg("ess_before") = u.ess_before, py::arg("ess_after") = u.ess_after);
}
py::dict report_dict(const ResampleReport& r) {
  return py::dict(py::arg("kind") = std::string(to_string(r.kind)),
                  py::arg("ess_before") = r.ess_before, py::arg("ess_after") = r.ess_after,
                  py::arg("replaced") = r.replaced, py::arg("moves_proposed") = r.moves_proposed,
                  py::arg("moves_accepted") = r.moves_accepted);
}

GraspConfig grasp_config(const py::object& config) {
  if (config.is_none()) return {};
  return config_of(config, py::kwargs()).episode.grasp;
}

}  // namespace

EpisodeConfig episode_config_of(const py::object& config) {
  if (config.is_none()) return {};
  return config_of(config, py::kwargs()).episode;
}

void bind_planning(py::module_& m) {
  py::class_<SimulatedEpisodeConfig> config_class(m, "Config",
                                                  R"(Every episode and simulated-robot parameter.

Config(mapping=None, **keys): the keys of tools/example_config.yaml (a dict, keyword arguments or
both; keywords win), read by the engine's own YAML loader, so an unknown key or a bad value is a
tbe.InputError naming it. Config.from_yaml(path) reads a file. Every key is a property.)");
  config_class
      .def(py::init([](const py::object& mapping, const py::kwargs& kw) {
             return config_of(mapping, kw);
           }),
           py::arg("mapping") = py::none())
      .def_static(
          "from_yaml", [](const py::object& path) { return load_simulated_config(path_arg(path)); },
          py::arg("path"), "Reads a YAML file of config keys (path: str, bytes or os.PathLike).")
      .def(
          "to_yaml",
          [](const SimulatedEpisodeConfig& c) {
            return knob_yaml(simulated_knobs(), c, "tbe.Config");
          },
          "every key at its value, as YAML (what tbe_sim --config reads)");
  // One property per key of the table of knobs (tools/example_config.yaml): read as a number,
  // bool, word or list; set through the engine's own checks, so a bad value is a tbe.InputError
  // naming the key.
  for (const auto& k : simulated_knobs()) {
    const std::string key(k.spec.key);
    config_class.def_property(
        key.c_str(),
        [key](const SimulatedEpisodeConfig& c) -> py::object {
          const auto& row = *find_knob(simulated_knobs(), key);
          const KnobValue v = row.get(c);
          if (const double* d = std::get_if<double>(&v)) {
            if (row.spec.kind == KnobKind::count) return py::int_(static_cast<long long>(*d));
            return py::float_(*d);
          }
          if (const bool* b = std::get_if<bool>(&v)) return py::bool_(*b);
          if (const std::string* w = std::get_if<std::string>(&v)) return py::str(*w);
          return py::cast(std::get<std::vector<double>>(v));
        },
        [key](SimulatedEpisodeConfig& c, const py::object& value) {
          py::dict one;
          one[py::str(key)] = value;
          c = parse_simulated_config(yaml_of(one), "<config>", c);
        },
        k.spec.doc.data());  // a literal of the table: it outlives the module
  }

  py::class_<PlanResult>(m, "PlanResult", "One planning iteration's answer (copies, numpy).")
      .def_readonly("chosen", &PlanResult::chosen)
      .def_readonly("prune_step", &PlanResult::prune_step)
      .def_property_readonly("expected_gain", &PlanResult::expected_gain)
      .def_property_readonly(
          "ranking",
          [](const PlanResult& r) {
            py::array_t<std::int64_t> out(static_cast<py::ssize_t>(r.ranking.size()));
            for (std::size_t i = 0; i < r.ranking.size(); ++i) {
              out.mutable_at(static_cast<py::ssize_t>(i)) = static_cast<std::int64_t>(r.ranking[i]);
            }
            return out;
          })
      .def_property_readonly(
          "screened_out",
          [](const PlanResult& r) {
            // With screen_particles or a planning budget: True where the candidate was not
            // predicted exactly (its gain curve is the screen's); empty otherwise.
            py::array_t<bool> out(static_cast<py::ssize_t>(r.screened_out.size()));
            for (std::size_t i = 0; i < r.screened_out.size(); ++i) {
              out.mutable_at(static_cast<py::ssize_t>(i)) = r.screened_out[i] != 0;
            }
            return out;
          })
      .def_property_readonly("candidate_particles",
                             [](const PlanResult& r) {
                               return index_array(r.candidates.candidates, &Candidate::particle);
                             })
      .def_property_readonly(
          "candidate_targets",
          [](const PlanResult& r) {
            const auto& cs = r.candidates.candidates;
            py::array_t<double> out({static_cast<py::ssize_t>(cs.size()), py::ssize_t{3}});
            auto o = out.mutable_unchecked<2>();
            for (std::size_t c = 0; c < cs.size(); ++c) {
              for (py::ssize_t k = 0; k < 3; ++k) {
                o(static_cast<py::ssize_t>(c), k) = cs[c].target[static_cast<std::size_t>(k)];
              }
            }
            return out;
          })
      .def_property_readonly("candidate_yaws",
                             [](const PlanResult& r) {
                               std::vector<double> v;
                               for (const auto& c : r.candidates.candidates) v.push_back(c.yaw);
                               return vector_array(v);
                             })
      .def_property_readonly("candidate_trajectories",
                             [](const PlanResult& r) {
                               py::list out;
                               for (const auto& c : r.candidates.candidates) {
                                 out.append(rows7(c.trajectory.q));
                               }
                               return out;
                             })
      .def_property_readonly("gain_curves",
                             [](const PlanResult& r) {
                               py::list out;
                               for (const auto& g : r.gains) out.append(vector_array(g.gain));
                               return out;
                             })
      .def_property_readonly("expected_hw",
                             [](const PlanResult& r) {
                               py::list out;
                               for (const auto& g : r.gains)
                                 out.append(vector_array(g.expected_hw));
                               return out;
                             })
      .def_property_readonly("h_omega",
                             [](const PlanResult& r) {
                               py::list out;
                               for (const auto& g : r.gains) out.append(vector_array(g.h_omega));
                               return out;
                             })
      .def_property_readonly("best_gains",
                             [](const PlanResult& r) {
                               std::vector<double> v;
                               for (const auto& g : r.gains) v.push_back(g.best_gain);
                               return vector_array(v);
                             })
      .def_property_readonly("trajectory",
                             [](const PlanResult& r) { return rows7(r.trajectory.q); })
      .def_property_readonly("trajectory_dq",
                             [](const PlanResult& r) { return rows7(r.trajectory.dq); })
      .def_property_readonly("trajectory_dt", [](const PlanResult& r) { return r.trajectory.dt; })
      .def_property_readonly("finger_width",
                             [](const PlanResult& r) { return r.trajectory.finger_width; })
      .def_property_readonly(
          "budget",
          [](const PlanResult& r) {
            const PlanBudgetReport& b = r.budget;
            return py::dict(py::arg("end") = std::string(to_string(b.end)),
                            py::arg("cut") = b.cut(), py::arg("refined") = b.refined,
                            py::arg("screened") = b.screened, py::arg("unranked") = b.unranked,
                            py::arg("work_steps") = b.work);
          })
      .def_property_readonly("stats", [](const PlanResult& r) {
        const PlanStats& s = r.stats;
        const CandidateCounts& c = r.candidates.counts;
        return py::dict(py::arg("arm_only_rollouts") = s.arm_only_rollouts,
                        py::arg("full_rollouts") = s.full_rollouts,
                        py::arg("full_physics_steps") = s.full_physics_steps,
                        py::arg("arm_only_steps") = s.arm_only_steps,
                        py::arg("invalid_rollouts") = s.invalid_rollouts,
                        py::arg("attempted") = c.attempted, py::arg("ik_failed") = c.ik_failed,
                        py::arg("limit_violation") = c.limit_violation,
                        py::arg("table_collision") = c.table_collision);
      });

  py::class_<PyPlanner>(m, "Planner", R"(The information-gathering planner (Alg. 1).

Planner(scene, config=None, *, threads=0, budget_s=None, budget_steps=None, **keys): `scene` is
the planning model (e.g. PandaScene.load().with_timestep(0.004), as the episode does); config a
tbe.Config or a dict of YAML keys, keyword arguments on top; budget_s and budget_steps, where
given, are the keys planning_budget_s and planning_budget_steps (a plan within that wall time or
work; PlanResult.budget says how it ended). The planner owns a copy of the scene and its rollout
pool (threads: 0 = all cores, at most 1024, checked first). plan() releases the GIL; one call at a
time per Planner.)")
      .def(py::init([](const PandaScene& scene, const py::object& config, const py::object& threads,
                       const py::object& budget_s, const py::object& budget_steps,
                       const py::kwargs& kw) {
             const int n = threads_arg(threads);
             py::kwargs keys;
             for (const auto& [k, v] : kw) keys[k] = v;
             if (!budget_s.is_none()) keys["planning_budget_s"] = budget_s;
             if (!budget_steps.is_none()) keys["planning_budget_steps"] = budget_steps;
             SimulatedEpisodeConfig c = config_of(config, keys);
             return std::make_unique<PyPlanner>(scene, std::move(c), n);
           }),
           py::arg("scene"), py::arg("config") = py::none(), py::kw_only(), py::arg("threads") = 0,
           py::arg("budget_s") = py::none(), py::arg("budget_steps") = py::none())
      .def(
          "plan",
          [](PyPlanner& p, const Belief& b, const std::optional<JointState>& robot,
             const Rng& rng) {
            const JointState start = robot ? *robot : home_state(p.scene);
            return without_gil([&] { return p.planner->plan(b, start, rng); });
          },
          py::arg("belief"), py::arg("robot_state") = py::none(), py::arg("rng"),
          "One planning iteration from `belief` with the robot at rest in robot_state (default: "
          "the scene's home).")
      .def_property_readonly("threads", [](const PyPlanner& p) { return p.pool->slots(); })
      .def_property_readonly("eval_every",
                             [](const PyPlanner& p) { return p.planner->eval_every(); });

  py::class_<ExecutedMotion>(m, "Motion", R"(What the robot did: the filter's input.

Motion(start, q, dq=None, dt, z, end=None, finger_width=0.08): start a JointState; q, dq
(steps, 7) set-points one per filter-model step (dt = the filter scene's timestep); z (K,) bool or
uint8 contact readings, K = steps / period steps; end the measured final JointState or None.)")
      .def(py::init([](const JointState& start, const py::object& q, const py::object& dq,
                       double dt, const py::object& z, const std::optional<JointState>& end,
                       double finger_width) {
             ExecutedMotion mo;
             mo.start = start;
             mo.commands = trajectory_of(q, dq, dt, finger_width);
             const py::array za = bytes(z, "z");
             const auto* zp = static_cast<const std::uint8_t*>(za.data());
             mo.z.assign(zp, zp + za.size());
             mo.end = end;
             return mo;
           }),
           py::arg("start"), py::arg("q"), py::arg("dq") = py::none(), py::arg("dt"), py::arg("z"),
           py::arg("end") = py::none(), py::arg("finger_width") = 0.08)
      .def_property_readonly("steps", [](const ExecutedMotion& mo) { return mo.commands.steps(); })
      .def_property_readonly("z", [](const ExecutedMotion& mo) {
        py::array_t<std::uint8_t> out(static_cast<py::ssize_t>(mo.z.size()));
        std::copy(mo.z.begin(), mo.z.end(), out.mutable_data());
        return out;
      });

  py::class_<PyFilter>(m, "ParticleFilter", R"(The particle filter (Appendix C).

ParticleFilter(scene, config=None, *, threads=0, **keys): scene the filter's model (the
planner's); the measurement period (config key measurement_period) must be a whole number of its
timesteps. predict/update/step change the belief in place (its numpy views stay valid) with the
GIL released. threads: as Planner's.)")
      .def(py::init([](const PandaScene& scene, const py::object& config, const py::object& threads,
                       const py::kwargs& kw) {
             const int n = threads_arg(threads);
             return std::make_unique<PyFilter>(scene, config_of(config, kw), n);
           }),
           py::arg("scene"), py::arg("config") = py::none(), py::kw_only(), py::arg("threads") = 0)
      .def_property_readonly("period_steps",
                             [](const PyFilter& f) { return f.filter->measurement().period_steps; })
      .def(
          "set_prior", [](PyFilter& f, const PriorConfig& p) { f.filter->set_prior(p); },
          py::arg("prior"))
      .def(
          "predict",
          [](PyFilter& f, Belief& b, const ExecutedMotion& mo) {
            return report_dict(on_copy(b, [&](Belief& w) { return f.filter->predict(w, mo); }));
          },
          py::arg("belief"), py::arg("motion"))
      .def(
          "update",
          [](PyFilter& f, Belief& b, const ExecutedMotion& mo) {
            return report_dict(on_copy(b, [&](Belief& w) { return f.filter->update(w, mo); }));
          },
          py::arg("belief"), py::arg("motion"))
      .def(
          "step",
          [](PyFilter& f, Belief& b, const ExecutedMotion& mo, const Rng& rng) {
            const FilterReport r =
                on_copy(b, [&](Belief& w) { return f.filter->step(w, mo, rng); });
            return py::dict(py::arg("predict") = report_dict(r.predict),
                            py::arg("update") = report_dict(r.update),
                            py::arg("resample") = report_dict(r.resample));
          },
          py::arg("belief"), py::arg("motion"), py::arg("rng"),
          "predict, update, then resample if triggered (randomness from rng).");

  m.def(
      "grasp_estimate",
      [](const Belief& b, std::array<double, 3> half_size, const py::object& config) {
        const GraspConfig g = grasp_config(config);
        const GraspEstimate e = without_gil([&] { return grasp_estimate(b, half_size, g); });
        return py::make_tuple(e.pose, e.probability);
      },
      py::arg("belief"), py::arg("half_size"), py::arg("config") = py::none(),
      "(pose, P(grasp success)): where the open-loop grasp goes on this belief.");
  m.def(
      "grasp_probability",
      [](const Belief& b, std::array<double, 3> half_size, const py::object& config) {
        const GraspConfig g = grasp_config(config);
        return without_gil([&] { return grasp_success_probability(b, half_size, g); });
      },
      py::arg("belief"), py::arg("half_size"), py::arg("config") = py::none());
  m.def(
      "grasp_succeeds_on",
      [](const Pose& estimate, const Pose& particle, std::array<double, 3> half_size,
         const py::object& config) {
        return grasp_succeeds_on(estimate, particle, half_size, grasp_config(config));
      },
      py::arg("estimate"), py::arg("particle"), py::arg("half_size"),
      py::arg("config") = py::none());
  // The same on any rigid object (tbe.ObjectShape) instead of the box's half sizes.
  m.def(
      "grasp_estimate",
      [](const Belief& b, const kernels::ObjectShape& object, const py::object& config) {
        const GraspConfig g = grasp_config(config);
        const GraspEstimate e = without_gil([&] { return grasp_estimate(b, object, g); });
        return py::make_tuple(e.pose, e.probability);
      },
      py::arg("belief"), py::arg("object"), py::arg("config") = py::none());
  m.def(
      "grasp_probability",
      [](const Belief& b, const kernels::ObjectShape& object, const py::object& config) {
        const GraspConfig g = grasp_config(config);
        return without_gil([&] { return grasp_success_probability(b, object, g); });
      },
      py::arg("belief"), py::arg("object"), py::arg("config") = py::none());
  m.def(
      "grasp_succeeds_on",
      [](const Pose& estimate, const Pose& particle, const kernels::ObjectShape& object,
         const py::object& config) {
        return grasp_succeeds_on(estimate, particle, object, grasp_config(config));
      },
      py::arg("estimate"), py::arg("particle"), py::arg("object"), py::arg("config") = py::none());
  m.def(
      "grasp_target",
      [](const Pose& estimate, const kernels::ObjectShape& object, const py::object& config) {
        const GraspTarget t = grasp_target(estimate, object, grasp_config(config));
        return py::make_tuple(t.position, t.yaw);
      },
      py::arg("estimate"), py::arg("object"), py::arg("config") = py::none(),
      "(tcp position, hand yaw): where the hand closes, across the object's narrowest width.");
  m.def(
      "check_graspable",
      [](const kernels::ObjectShape& object, const Pose& nominal, const py::object& config) {
        check_graspable(object, nominal, grasp_config(config));
      },
      py::arg("object"), py::arg("nominal"), py::arg("config") = py::none(),
      "tbe.InputError when the gripper cannot close on the object in any direction.");
}

}  // namespace tbe::python
