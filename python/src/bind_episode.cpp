// run_simulated_episode: one blind-grasp episode against the simulated Panda, as `tbe_sim` runs
// it, with the per-iteration record of its --log handed to a Python callback.
#include <optional>
#include <string>

#include "common.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/experiments/entropy_validation.hpp"
#include "tbe/experiments/episode_log.hpp"
#include "tbe/sim/simulated_episode.hpp"

namespace tbe::python {

namespace {

EntropyFamily family_of(const std::string& name) {
  for (const EntropyFamily f : kEntropyFamilies) {
    if (name == to_string(f)) return f;
  }
  throw InputError("family must be gaussian, gamma or gaussian_mixture, not '" + name + "'");
}

void bind_experiments(py::module_& parent) {
  py::module_ m = parent.def_submodule("experiments", "The paper's Fig. 4 (tbe::experiments).");
  m.def(
      "entropy_validation",
      [](std::size_t particles, std::size_t seeds, const std::optional<std::vector<double>>& betas,
         std::size_t rho, std::uint64_t seed) {
        EntropyValidationConfig c;
        c.particles = particles;
        c.seeds = seeds;
        if (betas) c.betas = *betas;
        c.rho = rho;
        c.seed = seed;
        const EntropyValidationResult r = without_gil([&] { return run_entropy_validation(c); });
        const auto n = static_cast<py::ssize_t>(r.rows.size());
        py::array_t<double> beta(n), truth(n), upper(n), planner(n);
        py::array_t<std::int64_t> seed_index(n);
        py::list family;
        for (py::ssize_t i = 0; i < n; ++i) {
          const EntropyValidationRow& row = r.rows[static_cast<std::size_t>(i)];
          family.append(std::string(to_string(row.family)));
          beta.mutable_at(i) = row.beta;
          seed_index.mutable_at(i) = static_cast<std::int64_t>(row.seed);
          truth.mutable_at(i) = row.ground_truth;
          upper.mutable_at(i) = row.h_upper;
          planner.mutable_at(i) = row.h_w_plus_h_omega;
        }
        py::dict summaries;
        for (const EntropyValidationSummary& s : r.summaries) {
          summaries[py::str(std::string(to_string(s.family)))] =
              py::dict(py::arg("rows") = s.rows, py::arg("spearman") = s.spearman,
                       py::arg("spearman_of_means") = s.spearman_of_means,
                       py::arg("spearman_h_w_plus_h_omega") = s.spearman_h_w_plus_h_omega);
        }
        return py::dict(py::arg("family") = family, py::arg("beta") = beta,
                        py::arg("seed") = seed_index, py::arg("ground_truth") = truth,
                        py::arg("h_upper") = upper, py::arg("h_w_plus_h_omega") = planner,
                        py::arg("summaries") = summaries);
      },
      py::arg("particles") = 100, py::arg("seeds") = 10, py::arg("betas") = py::none(),
      py::arg("rho") = 6, py::arg("seed") = 1,
      "Fig. 4's rows (family, beta, seed index, ground truth, H_upper, H_w + H_Omega) as "
      "arrays, and each family's Spearman correlations.");
  m.def(
      "sample_family",
      [](const std::string& family, double beta, Rng& rng, std::size_t n) {
        std::vector<double> xs(n), ys(n);
        sample_family(family_of(family), EntropyFamilyParams{}, beta, rng, xs, ys);
        return py::make_tuple(copy_of(xs.data(), {static_cast<py::ssize_t>(n)}),
                              copy_of(ys.data(), {static_cast<py::ssize_t>(n)}));
      },
      py::arg("family"), py::arg("beta"), py::arg("rng"), py::arg("n"),
      "n points of a Fig. 4 family at beta, drawn from rng as the experiment draws them.");
  m.def(
      "ground_truth_entropy",
      [](const std::string& family, double beta) {
        return ground_truth_entropy(family_of(family), EntropyFamilyParams{}, beta);
      },
      py::arg("family"), py::arg("beta"));
  m.def("default_betas", &default_entropy_betas);
}

}  // namespace

void bind_episode(py::module_& m) {
  py::class_<EpisodeResult>(m, "EpisodeResult", "How an episode ended.")
      .def_readonly("success", &EpisodeResult::success)
      .def_readonly("iterations", &EpisodeResult::iterations)
      .def_readonly("grasp_probability", &EpisodeResult::grasp_probability)
      .def_readonly("planning_latency_s", &EpisodeResult::planning_latency_s)
      .def_readonly("true_pose", &EpisodeResult::true_pose)
      .def_readonly("true_pose_at_grasp", &EpisodeResult::true_pose_at_grasp)
      .def_readonly("estimate", &EpisodeResult::estimate)
      .def_readonly("initial_belief", &EpisodeResult::initial_belief)
      .def_property_readonly("grasp_end",
                             [](const EpisodeResult& r) { return to_string(r.grasp_end); });

  m.def(
      "random_true_pose",
      [](const PandaScene& scene, const Rng& rng,
         const std::optional<SimulatedEpisodeConfig>& cfg) {
        return random_true_pose(scene, cfg ? cfg->episode : EpisodeConfig{}, rng);
      },
      py::arg("scene"), py::arg("rng"), py::arg("config") = py::none(),
      "The true box of an episode drawn from rng, as the config's scenario says (default: the "
      "default config's).");

  // The module's run_simulated_episode (tbe/__init__.py) wraps this: record is called with the
  // iteration's --log line as a dict (tbe::EpisodeLog, every field of the CLI's line).
  m.def(
      "_run_simulated_episode",
      [](const PandaScene& scene, const SimulatedEpisodeConfig& cfg, std::uint64_t seed,
         int episode, const py::object& threads, const py::object& record) {
        const int n = threads_arg(threads);
        validate(cfg.episode);  // run_episode refuses an object or robot the scene lacks
        const Rng rng =
            episode >= 0 ? Rng(seed).split(static_cast<std::uint64_t>(episode)) : Rng(seed);
        const Pose truth = random_true_pose(scene, cfg.episode, rng);
        std::optional<EpisodeLog> log;
        if (!record.is_none()) log.emplace(scene, truth, cfg.episode);
        const py::module_ json = py::module_::import("json");
        const auto on_iteration = [&](const IterationRecord& r) {
          const std::string line = log ? log->iteration(r).dump() : std::string();
          py::gil_scoped_acquire gil;
          if (log) record(json.attr("loads")(line));
          // Ctrl-C (or any pending signal's exception) ends the episode here.
          if (PyErr_CheckSignals() != 0) throw py::error_already_set();
        };
        py::gil_scoped_release release;
        return run_simulated_episode(scene, cfg, truth, rng, n, on_iteration,
                                     log ? &log->trace() : nullptr);
      },
      py::arg("scene"), py::arg("config"), py::arg("seed"), py::arg("episode"), py::arg("threads"),
      py::arg("record"));
  // run_simulated_episode checks threads with this before it reads the config keys, as Planner
  // and ParticleFilter do.
  m.def(
      "_threads_arg", [](const py::object& threads) { return threads_arg(threads); },
      py::arg("threads"));
  bind_experiments(m);
}

}  // namespace tbe::python
