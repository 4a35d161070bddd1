// The in-episode planning corpus: beliefs and robot states that simulated episodes planned from
// (bench/corpus/in_episode.txt, made by tbe_bench_corpus), for timing the planner where it is
// slow (a concentrated belief, most candidate x particle pairs touching) rather than on the prior.
//
// File format (text, one record per line, '#' lines are comments):
//   config YAML-LINE                             (optional, before the first entry: the lines of
//                                                 the episodes' --config file, if they had one)
//   entry SEED ITERATION ITERATIONS PHASE N CHOSEN GAIN
//   start Q1..Q7 DQ1..DQ7 F1 F2 DF1 DF2          (tbe::flatten order: rad, rad/s, m, m/s)
//   X Y Z YAW LOG_W  or  X Y Z QW QX QY QZ LOG_W (N lines: m, rad, normalised log-weight)
// ITERATIONS is the episode's number of localising motions, PHASE early / middle / late (the
// iteration's third of its episode), CHOSEN and GAIN the episode's choice and its expected gain.
// A particle whose box is upright (tilted by at most 1e-6 rad: the prior's, and most resting
// boxes of the filter's rollouts) is stored by its yaw, any other (a box the filter's rollouts
// pushed, tilted or tipped over) by its quaternion (normalised again when read); numbers are
// rounded to 1e-6 (m, rad, nat, quaternion component).
#pragma once

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/core/joint_state.hpp"
#include "tbe/engine/core/rng.hpp"
#include "tbe/engine/filter/resampling.hpp"

namespace tbe::bench {

struct CorpusEntry {
  std::uint64_t seed = 0;      // tbe_sim --seed
  std::size_t iteration = 0;   // 1-based
  std::size_t iterations = 0;  // localising motions of the episode
  std::string phase;           // early, middle, late
  std::size_t chosen = 0;      // the episode's choice (at 20 candidates)
  double expected_gain = 0;    // and its expected gain
  JointState start;
  Belief belief;
};

// The third of its episode an iteration lies in: early, middle or late.
std::string phase_of(std::size_t iteration, std::size_t iterations);

// Writes one entry in the format above (deterministic: the same entry gives the same bytes).
void write_entry(std::ostream& out, const CorpusEntry& e);
// Reads every entry of a corpus file, and its config lines' YAML text into *config_yaml (empty
// without any). Throws std::runtime_error naming the file and line.
std::vector<CorpusEntry> read_corpus(const std::string& path, std::string* config_yaml = nullptr);

// The committed corpus: $TBE_BENCH_CORPUS if set, else bench/corpus/in_episode.txt (read once).
const std::vector<CorpusEntry>& in_episode_corpus();
// Its episodes' config (YAML text; empty: the defaults), for planning with their planner keys.
const std::string& in_episode_corpus_config();

// The standing cylinder's corpus (bench/corpus/in_episode_cylinder.txt, made by
// tbe_bench_corpus --scene scenes/panda_cylinder.xml; $TBE_BENCH_CYLINDER_CORPUS for another
// file), for the cylinder's rows beside the box's, and its episodes' config (empty: defaults).
const std::vector<CorpusEntry>& cylinder_corpus();
const std::string& cylinder_corpus_config();

// The Rng the episode's planner used at that iteration (tbe_sim --seed S: run_simulated_episode
// with Rng(S), whose episode plans iteration k with rng.split(experiment).split(k).split(1)).
Rng plan_rng(const CorpusEntry& e);

// Systematic resampling of `b` into n particles (one offset u ~ U[0, 1/n) from
// rng.split(RngPurpose::resample) over the cumulative weights), uniform weights; every copy but
// the first of an ancestor gets Gaussian `jitter` in x, y and yaw (copy j: stream
// rng.split(RngPurpose::resample_noise).split(j)), as tbe::systematic_resample does for n = N.
// Default jitter: the filter's ResampleConfig::systematic_jitter.
Belief resample_to(const Belief& b, std::size_t n, const Rng& rng,
                   const PoseNoise& jitter = ResampleConfig{}.systematic_jitter);

}  // namespace tbe::bench
