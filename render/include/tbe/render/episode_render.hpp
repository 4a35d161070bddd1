// A logged episode (tbe::render::EpisodeReplay) as pictures: frames at a fixed rate through the
// whole episode and one key frame at the end of each iteration.
//
// Each picture shows the Panda and the true box where the truth world had them (the replay row
// at or before the frame's time), the belief as one translucent orange box per particle (during
// a motion the belief before it, in a key frame the one after the filter; particles within 5 mm
// and 0.05 rad of each other drawn as one box of their summed weight, merge_near_particles; a fill
// of opacity 0.3 share / boxes drawn, and edges of opacity 0.05 + 0.45 share, share = weight / the
// largest), the chosen candidate's tcp path as a line, the contact readings so far as red markers,
// and a caption: iteration, P(grasp), the contact measured (the grasp: its result).
#pragma once

#include <cstddef>
#include <functional>
#include <string>

#include "tbe/engine/mujoco/scene.hpp"
#include "tbe/render/offscreen.hpp"
#include "tbe/render/replay.hpp"

namespace tbe::render {

struct RenderOptions {
  int width = 640;   // pixels
  int height = 480;  // pixels
  double fps = 25;   // frames per second of episode time, (0, 1000]
  CameraView camera = CameraView::oblique;
  bool draw_belief = true;
};

struct RenderStats {
  std::size_t frames = 0;      // frame_NNNNN.png written
  std::size_t key_frames = 0;  // iteration_NN.png written
  double ms_per_frame = 0;     // wall time to render and read back one picture (no PNG encoding)
};

// Receives a picture's file name (frame_00000.png ..., iteration_01.png ...) and its PNG bytes.
using PictureSink = std::function<void(const std::string& name, const std::string& png)>;

// The pictures of one segment's moment: the replay row `row` (kReplayWidth numbers) of segment
// `seg`, `t_motion` s after the segment's first row; `key`: the iteration's key frame (belief
// after the filter, its P(grasp) and contact). `iterations` is the log's iteration count.
Image render_moment(OffscreenRenderer& r, const EpisodeReplay& replay, const ReplaySegment& seg,
                    const double* row, double t_motion, bool key, const RenderOptions& o);

// Renders every frame and key frame of `replay` (checked against `scene` by the caller, see
// check_same_scene) as plan_pictures plans them and hands each to `sink`, frames in order. Throws
// tbe::InputError for bad options or too many frames (before any picture), and whatever `sink`
// throws.
RenderStats render_episode(const EpisodeReplay& replay, const PandaScene& scene,
                           const RenderOptions& o, const PictureSink& sink);

}  // namespace tbe::render
