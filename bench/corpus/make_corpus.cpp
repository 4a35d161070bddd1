// tbe_bench_corpus: writes the in-episode planning corpus (bench/support/corpus.hpp).
//
//   tbe_bench_corpus --out bench/corpus/in_episode.txt [--seeds 1 6] [--per-episode 8]
//                    [--threads 2] [--config FILE.yaml] [--scene FILE.xml]
//
// Runs the main job's episode (tbe_sim --seed S: run_simulated_episode on scenes/panda_box.xml,
// or on --scene FILE as tbe_sim --scene FILE --seed S, whose name the corpus then records,
// the default SimulatedEpisodeConfig, 100 particles, 20 candidates, Rng(S); or tbe_sim --seed S
// --config FILE, whose lines the corpus then carries as its config records, so that the
// benchmarks plan with that robot's planner keys) for every seed and
// keeps, of an episode of n localising motions, min(per-episode, n) iterations evenly spaced
// from the first to the last (round(j (n - 1) / (k - 1))): the belief each planned on, the robot
// state it planned from, and the episode's choice. Episodes do not depend on the thread count,
// and the file holds no time or path, so a run gives the same bytes each time (on the same
// engine: a change to the filter or the episode changes the beliefs).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "support/corpus.hpp"
#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/engine/task/config.hpp"
#include "tbe/sim/simulated_config.hpp"
#include "tbe/sim/simulated_episode.hpp"

namespace {

int usage() {
  std::cerr << "usage: tbe_bench_corpus --out FILE [--seeds FIRST LAST] [--per-episode K] "
               "[--threads T] [--config FILE.yaml] [--scene FILE.xml]\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path, config_path, scene_path;
  std::uint64_t first = 1, last = 6;
  std::size_t per_episode = 8;
  int threads = 2;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    const auto value = [&]() -> std::string {
      if (a + 1 >= argc) std::exit(usage());
      return argv[++a];
    };
    if (arg == "--out") {
      out_path = value();
    } else if (arg == "--seeds") {
      first = std::stoull(value());
      last = std::stoull(value());
    } else if (arg == "--per-episode") {
      per_episode = std::stoul(value());
    } else if (arg == "--threads") {
      threads = std::stoi(value());
    } else if (arg == "--config") {
      config_path = value();
    } else if (arg == "--scene") {
      scene_path = value();
    } else {
      return usage();
    }
  }
  if (out_path.empty() || last < first || per_episode == 0) return usage();

  tbe::SimulatedEpisodeConfig cfg;  // tbe_sim's defaults: 100 particles, 20 candidates
  std::string config_text;
  if (!config_path.empty()) {
    try {
      cfg = tbe::load_simulated_config(config_path);
    } catch (const std::exception& e) {
      std::cerr << "tbe_bench_corpus: " << e.what() << "\n";
      return 1;
    }
    std::ifstream in(config_path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    config_text = text.str();
    // The benchmarks plan with 20 candidates on the 4 ms planning model (and take a corpus's
    // beliefs as they are where they plan with its number of particles).
    if (cfg.episode.planner.candidates.count != 20 || cfg.episode.world.time.planning_dt != 0.004) {
      std::cerr << "tbe_bench_corpus: the config must keep 20 candidates and planning_dt 0.004\n";
      return 1;
    }
  }
  const tbe::PandaScene scene = tbe::PandaScene::load(
      scene_path.empty() ? std::string(TBE_SCENE_DIR) + "/panda_box.xml" : scene_path,
      cfg.episode.object);
  std::ostringstream body;
  std::size_t entries = 0;
  double max_tilt = 0;
  // Boxes tilted by more than 1e-6 rad (stored by their quaternion) and by more than 1 rad.
  std::size_t particles = 0, tilted = 0, toppled = 0;
  for (std::uint64_t seed = first; seed <= last; ++seed) {
    std::vector<tbe::bench::CorpusEntry> its;
    tbe::run_simulated_episode(scene, cfg,
                               tbe::random_true_pose(scene, cfg.episode, tbe::Rng(seed)),
                               tbe::Rng(seed), threads, [&](const tbe::IterationRecord& r) {
                                 tbe::bench::CorpusEntry e;
                                 e.seed = seed;
                                 e.iteration = r.iteration;
                                 e.chosen = r.plan.chosen;
                                 e.expected_gain = r.expected_gain;
                                 e.start = r.start;
                                 e.belief = r.belief_before;
                                 its.push_back(std::move(e));
                               });
    const std::size_t n = its.size();
    const std::size_t k = std::min(per_episode, n);
    for (std::size_t j = 0; j < k; ++j) {
      const std::size_t idx = k == 1 ? 0 : (2 * j * (n - 1) + (k - 1)) / (2 * (k - 1));
      tbe::bench::CorpusEntry& e = its[idx];
      e.iterations = n;
      e.phase = tbe::bench::phase_of(e.iteration, n);
      const tbe::Belief& b = e.belief;
      particles += b.size();
      for (std::size_t i = 0; i < b.size(); ++i) {
        const double tilt = 2 * std::asin(std::min(1.0, std::hypot(b.qx[i], b.qy[i])));
        max_tilt = std::max(max_tilt, tilt);
        tilted += tilt > 1e-6 ? 1 : 0;
        toppled += tilt > 1.0 ? 1 : 0;
      }
      tbe::bench::write_entry(body, e);
      ++entries;
    }
    std::cerr << "seed " << seed << ": " << n << " iterations, " << k << " kept\n";
  }
  // The scene by its file name only, so that the bytes do not depend on where the tree is.
  const std::string scene_name =
      scene_path.empty() ? std::string() : std::filesystem::path(scene_path).filename().string();
  std::ofstream out(out_path, std::ios::binary);
  out << "# tbe in-episode planning corpus (format: bench/support/corpus.hpp).\n"
      << "# Made by: tbe_bench_corpus --out FILE --seeds " << first << ' ' << last
      << " --per-episode " << per_episode
      << (config_path.empty() ? std::string() : " --config " + config_path)
      << (scene_name.empty() ? std::string() : " --scene scenes/" + scene_name) << "\n"
      << "# " << entries << " entries: the beliefs and robot states of tbe_sim --seed S "
      << (config_path.empty() ? std::string() : "--config FILE (its lines below) ")
      << (scene_name.empty() ? std::string() : "--scene scenes/" + scene_name + " ") << "("
      << cfg.episode.particles << " particles, 20 candidates), iterations evenly spaced over "
      << "each episode.\n";
  std::istringstream config_lines(config_text);
  for (std::string l; std::getline(config_lines, l);) out << "config " << l << '\n';
  out << body.str();
  if (!out.flush()) {
    std::cerr << "tbe_bench_corpus: cannot write " << out_path << "\n";
    return 1;
  }
  std::cerr << "wrote " << entries << " entries to " << out_path << "; of " << particles
            << " particles " << tilted << " are tilted, " << toppled
            << " tilted by more than 1 rad (largest " << max_tilt << " rad)\n";
  return 0;
}
