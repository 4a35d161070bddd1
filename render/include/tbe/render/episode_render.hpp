// A logged episode (tbe::render::EpisodeReplay) as pictures: frames at a fixed rate through the
// whole episode and one key frame at the end of each iteration.
//
// Each picture shows the Panda and the true object where the truth world had them (the replay
// row at or before the frame's time), the belief as the object's own shape once per particle
// (belief_overlays: every geom of the object, translucent orange, at the particle's pose; during
// a motion the belief before it, in a key frame the one after the filter), the chosen
// candidate's tcp path as a line, the contact readings so far as red markers, and a caption:
// iteration, P(grasp), the contact measured (the grasp: its result).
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

// The period of yaw in which two particles look the same for merge_near_particles: a half turn
// for the box scene's object (one box geom centred on the body origin, SceneObject::is_box),
// else a full turn.
double belief_yaw_period(const SceneObject& object);

// The belief `belief` drawn for `object` (a SceneObject of model `m`): particles within 5 mm and
// 0.05 rad (modulo belief_yaw_period) of each other drawn once with their summed weight
// (merge_near_particles); for each drawn particle, in order, and each of the object's geoms, in
// order: the geom as a solid (its MuJoCo type and geom_size; a mesh: the model's mesh) at the
// particle's pose, of opacity 0.3 share / particles drawn, then its outline as lines of opacity
// 0.05 + 0.45 share (share = weight / the largest): a box's twelve edges, a cylinder's and a
// capsule's two rims, a sphere's and an ellipsoid's equator in its geom frame (16 segments
// each), a mesh hull's edges between faces of different planes. A particle (x y z yaw) stands
// for the body at (x, y, z) with the nominal orientation turned about the vertical to yaw_of =
// yaw; for the box scene the overlays are the box and its edges exactly as before issue 34.
std::vector<Overlay> belief_overlays(const mjModel& m, const SceneObject& object,
                                     const std::vector<ReplayParticle>& belief);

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
