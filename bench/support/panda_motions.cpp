#include "support/panda_motions.hpp"

#include <algorithm>

#include "support/panda_paths.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"

namespace tbe::bench {

std::vector<std::uint8_t> truth_contacts(const Motion& mo) {
  RolloutPool pool(test::panda_scene().model, 1);
  PandaRollouts ro(test::panda_scene(), pool);
  PandaRolloutBuffers out;
  const PandaRolloutSpec truth{&mo.tr, 0, mo.start, kTruth};
  ro.run({&truth, 1}, {}, out);
  std::vector<std::uint8_t> z;
  for (std::size_t j = 1; j < out.samples; ++j) z.push_back(out.contact_at(0, j) ? 1 : 0);
  return z;
}

const Motion& motion(int which) {
  static const std::vector<std::array<double, 3>> path{
      {0.25, 0.0, 0.25}, {0.38, 0.0, 0.03}, {0.53, 0.0, 0.05}};
  static const Motion push = [] {
    Motion r;
    r.tr = test::cartesian_path(path, {1.25, 1.25}, 0.0, r.start).prefix(2000);
    return r;
  }();
  static const Motion touch = [] {
    Motion r;
    r.tr = test::cartesian_path(path, {1.25, 1.6}, 0.0, r.start);
    const auto z = truth_contacts(r);
    const auto first = static_cast<std::size_t>(std::find(z.begin(), z.end(), 1) - z.begin());
    r.tr = r.tr.prefix(std::min(r.tr.steps(), (first + 1 + 5) * 10));
    return r;
  }();
  return which == 0 ? push : touch;
}

Belief paper_prior(std::size_t n) {
  PriorConfig cfg;
  cfg.modes = {Pose{{0.5, 0.0, 0.03}, {1, 0, 0, 0}}, Pose{{0.5, 0.15, 0.03}, {1, 0, 0, 0}}};
  return sample_prior(cfg, n, Rng(2024));
}

std::vector<PandaRolloutSpec> particle_specs(const Motion& mo, const Belief& b) {
  std::vector<PandaRolloutSpec> specs;
  for (std::size_t i = 0; i < b.size(); ++i) specs.push_back({&mo.tr, 0, mo.start, b.pose(i)});
  return specs;
}

}  // namespace tbe::bench
