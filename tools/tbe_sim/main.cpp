// tbe_sim: the command line of the tactile belief-space exploration engine.
//
// Exit status: 0 success, 1 the run finished but failed its goal (reserved for episodes),
// 2 bad input (flags, files, scenes, JSON), 3 an internal error.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "errors.hpp"
#include "tbe/engine/errors.hpp"
#include "tbe/engine/scene.hpp"

namespace {

constexpr int kExitBadInput = 2;
constexpr int kExitInternal = 3;

struct MainOptions {
  std::string scene;
  int particles = 100;
  int candidates = 20;
  unsigned long long seed = 1;
  int threads = 0;
};

int run_main_job(const MainOptions& o) {
  const auto path = o.scene.empty() ? tbe::default_scene_dir() / "panda_box.xml"
                                    : std::filesystem::path(o.scene);
  const tbe::PandaScene scene = tbe::PandaScene::load(path);
  const mjModel& m = *scene.model;
  const auto& ix = scene.index;
  fmt::print("scene {}: nq {} nv {} nu {} ngeom {}, timestep {} s\n", scene.path.string(), m.nq,
             m.nv, m.nu, m.ngeom, m.opt.timestep);
  fmt::print("box half-size {:.4f} {:.4f} {:.4f} m, {} hand-side collision geoms\n",
             ix.box_half_size[0], ix.box_half_size[1], ix.box_half_size[2],
             ix.hand_side_geoms.size());
  fmt::print("particles {}, candidates {}, seed {}\n", o.particles, o.candidates, o.seed);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "tbe_sim: tactile belief-space exploration with a simulated Franka Panda.\n"
      "Without a subcommand, runs the main job on the default scene."};
  app.set_version_flag("--version", std::string("tbe_sim ") + TBE_VERSION);
  MainOptions o;
  app.add_option("--scene", o.scene, "MJCF scene (default: scenes/panda_box.xml)");
  app.add_option("--particles", o.particles, "number of particles N_p")
      ->check(CLI::Range(1, 100000));
  app.add_option("--candidates", o.candidates, "number of candidate motions N_cand")
      ->check(CLI::Range(1, 10000));
  app.add_option("--seed", o.seed, "random seed");
  app.add_option("--threads", o.threads, "worker threads (0: all cores)")
      ->check(CLI::Range(0, 1024));

  try {
    app.parse(argc, argv);
    return run_main_job(o);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "tbe_sim: error: %s\n", e.what());
    return kExitBadInput;
  } catch (const tbe::cli::UsageError& e) {
    std::fprintf(stderr, "tbe_sim: error: %s\n", e.what());
    return kExitBadInput;
  } catch (const tbe::InputError& e) {
    std::fprintf(stderr, "tbe_sim: error: %s\n", e.what());
    return kExitBadInput;
  } catch (const tbe::SceneError& e) {
    std::fprintf(stderr, "tbe_sim: error: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tbe_sim: internal error: %s\n", e.what());
    return kExitInternal;
  }
}
