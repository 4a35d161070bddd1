// The main job: one blind-grasp episode on a scene, printed a line per iteration.
#pragma once

#include <memory>
#include <string>

#include "knob_flags.hpp"

namespace tbe::cli {

struct MainOptions {
  std::string scene;
  std::unique_ptr<KnobFlags> knobs;  // --particles, --candidates, ..., --set, --config
  unsigned long long seed = 1;
  int episode = -1;  // >= 0: the randomness of that episode of `experiment grasp --seed seed`
  int threads = 0;
  std::string log;
  bool json = false;
};

// Returns the process exit status: 0 when the box was grasped and lifted, 1 when the episode ran
// but the grasp failed.
int run_main_job(const MainOptions& o);

}  // namespace tbe::cli
