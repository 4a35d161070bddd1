// The main job: one blind-grasp episode on a scene, printed a line per iteration.
#pragma once

#include <string>

namespace tbe::cli {

struct MainOptions {
  std::string scene;
  int particles = 100;
  int candidates = 20;
  unsigned long long seed = 1;
  int episode = -1;  // >= 0: the randomness of that episode of `experiment grasp --seed seed`
  int threads = 0;
  std::string method = "proposed";
  std::string rollout = "lazy";
  int max_iterations = 15;
  std::string log;
  bool json = false;
  std::string config;  // YAML file; the flags below that were given on the command line win
  bool particles_given = false, candidates_given = false, method_given = false,
       rollout_given = false, max_iterations_given = false;
};

// Returns the process exit status: 0 when the box was grasped and lifted, 1 when the episode ran
// but the grasp failed.
int run_main_job(const MainOptions& o);

}  // namespace tbe::cli
