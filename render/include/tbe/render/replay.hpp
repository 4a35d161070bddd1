// An episode as `tbe_sim --log` records it, read back for replay (tbe_sim render). No GL: this
// part is always built.
//
// The log is one JSON object per localising iteration. Besides what tools/plot_episode.py reads,
// each line holds the scene's identity ("scene": file and fingerprint), the measurement period,
// and "replay": the truth world sampled every few control cycles during that iteration
// (tbe::TruthTrace rows: t, q1..q7, the two finger joints, the box pose x y z qw qx qy qz). The
// first line also holds "initial_belief" (the prior), the last one "grasp" (the estimate, how the
// grasp ended, whether the box was lifted, and the grasp's own replay rows).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "tbe/engine/mujoco/scene.hpp"

namespace tbe::render {

// Numbers in one replay row: t (s), q1..q7 (rad), finger joints (m), box x y z (m) qw qx qy qz.
inline constexpr std::size_t kReplayWidth = 17;

struct ReplayParticle {
  double x = 0, y = 0, z = 0;  // m, the object's body origin (the box's centre)
  double yaw = 0;              // rad, yaw_of the body's orientation
  double weight = 0;           // normalised
};

// One stretch of the episode: a localising iteration (its motion, settling and withdrawal) or the
// final grasp and lift.
struct ReplaySegment {
  std::size_t iteration = 0;                       // 1-based; 0 for the grasp
  std::vector<double> rows;                        // (samples x kReplayWidth), time increasing
  std::vector<ReplayParticle> belief_before;       // the belief during the motion
  std::vector<ReplayParticle> belief_after;        // after the filter (the grasp: same as before)
  std::vector<std::array<double, 3>> chosen_path;  // m, the chosen candidate's tcp path
  // m, the tcp at each contact reading (z = 1) and its time (s since the motion started,
  // increasing)
  std::vector<std::array<double, 3>> contacts;
  std::vector<double> contact_times;
  double grasp_probability_before = 0;  // P(grasp) during the motion
  double grasp_probability = 0;         // after the filter
  bool contact = false;                 // any contact reading in the motion
  std::string grasp_end;                // the grasp only: how its motions ended
  bool lifted = false;                  // the grasp only: the box was lifted and held
};

struct EpisodeReplay {
  std::filesystem::path scene_file;       // as the log names it
  std::string fingerprint;                // scene_fingerprint of the scene the episode ran in
  std::array<double, 3> box_half_size{};  // m: the object's bounding box half sizes
  // The object the episode localised, by name (the log's scene.object; empty in an older log):
  // PandaScene::load(scene_file, object) finds it again.
  ObjectSelection object;
  // The robot the episode ran (the log's scene.robot as JSON text, every key of the config's
  // `robot:` section; empty in an older log, which ran the Panda by its own names).
  std::string robot_json;
  std::size_t iterations = 0;
  std::vector<ReplaySegment> segments;  // the iterations in order, then the grasp
};

// What a log may hold: each quantity that sets the work of reading or rendering it is bounded, so
// that any log is finite work (a bigger one is refused, naming the limit). tbe_sim's own logs stay
// well inside: its episode knobs allow at most 100000 particles and 1000 iterations.
struct LogLimits {
  static constexpr std::uintmax_t file_bytes = std::uintmax_t{1} << 30;  // the log file, 1 GiB
  static constexpr std::size_t line_bytes = std::size_t{64} << 20;       // one line, 64 MiB
  static constexpr std::size_t iterations = 1000;                        // localising iterations
  static constexpr std::size_t particles = 100000;                       // one belief's particles
  static constexpr std::size_t log_particles = 10000000;    // the particles of all its beliefs
  static constexpr std::size_t replay_rows = 500000;        // replay rows, all segments together
  static constexpr std::size_t path_points = 100000;        // one tcp path's points
  static constexpr std::size_t log_path_points = 10000000;  // the points of all its tcp paths
  static constexpr double time = 1e6;                       // s: replay times lie in [0, time]
  static constexpr double coordinate = 1e3;      // a particle's |x|, |y|, |z| (m) and |yaw| (rad)
  static constexpr std::size_t frames = 100000;  // frames of a render (frame_00000..frame_99999)
};

// Reads and checks a whole log. Throws tbe::InputError (one line naming the file, the line and
// the field) for a missing or unreadable file, one that is not a regular file (a FIFO, a device, a
// directory), an empty log, malformed JSON, a missing or ill-typed field, a row of the wrong
// width, non-finite numbers, replay times not increasing through the log, iterations out of
// order, a log written without the replay fields (an older tbe_sim), or a log beyond LogLimits.
EpisodeReplay read_episode_log(const std::filesystem::path& log);

// One picture of a render: segment `segment`'s replay row `row`, `t_motion` s after the segment's
// first row; `key`: the iteration's key frame (after its frames), else a frame.
struct PlannedPicture {
  std::size_t segment = 0;
  std::size_t row = 0;
  double t_motion = 0;
  bool key = false;
};

// The pictures of rendering `replay` at `fps` frames per second of episode time, in order: frame
// k shows the episode at t_first + k / fps (the last replay row at or before that time, within
// 1e-9 s), each iteration's frames followed by its key frame. Throws tbe::InputError for fps
// outside (0, 1000] or more than LogLimits::frames frames, before any picture is made.
std::vector<PlannedPicture> plan_pictures(const EpisodeReplay& replay, double fps);

// One drawn particle of the belief: particles within 5 mm (in each of x, y, z) and 0.05 rad (yaw,
// modulo `yaw_period`: pi for a box, which looks the same turned by a half turn, 2 pi for an
// object that may not) of an earlier drawn one are merged into the first such, which carries
// their summed weight (added in the particles' order); the others are drawn in the order of
// their first particle. Resampling leaves many near-copies, and stacked translucent shapes would
// hide the true object under an opaque cloud wherever the belief is right. Expected linear time
// (a hash grid); particles within LogLimits::coordinate, as read. `yaw_period`: pi or 2 pi
// (std::invalid_argument otherwise).
struct DrawnParticle {
  ReplayParticle p;   // the first particle of the drawn one
  double weight = 0;  // the summed weight
};
std::vector<DrawnParticle> merge_near_particles(const std::vector<ReplayParticle>& belief,
                                                double yaw_period = std::numbers::pi);

// Throws tbe::InputError unless `scene` is the scene the log's episode ran in (same fingerprint).
void check_same_scene(const EpisodeReplay& replay, const PandaScene& scene,
                      const std::filesystem::path& log);

}  // namespace tbe::render
