#include "tbe/render/episode_render.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <fmt/core.h>

#include "tbe/engine/core/errors.hpp"

namespace tbe::render {
namespace {

constexpr std::array<float, 3> kBeliefColour{1.0F, 0.55F, 0.0F};           // orange
constexpr std::array<float, 4> kPathColour{0.85F, 0.1F, 0.85F, 1.0F};      // magenta
constexpr std::array<float, 4> kContactColour{0.95F, 0.05F, 0.05F, 1.0F};  // red

std::vector<Overlay> overlays_of(const EpisodeReplay& replay, const ReplaySegment& seg,
                                 double t_motion, bool key, const RenderOptions& o) {
  std::vector<Overlay> out;
  if (o.draw_belief) {
    // Near-copies of a particle drawn as one box (merge_near_particles).
    const std::vector<DrawnParticle> drawn =
        merge_near_particles(key ? seg.belief_after : seg.belief_before);
    double w_max = 0;
    for (const DrawnParticle& d : drawn) w_max = std::max(w_max, d.weight);
    for (const DrawnParticle& d : drawn) {
      const double share = w_max > 0 ? d.weight / w_max : 1.0;
      // A fill whose opacity sums to at most 0.3 over the whole belief, and the twelve edges: the
      // true box stays visible inside the belief.
      Overlay b;
      b.kind = Overlay::Kind::box;
      b.a = {d.p.x, d.p.y, d.p.z};
      b.size = replay.box_half_size;
      b.yaw = d.p.yaw;
      b.rgba = {kBeliefColour[0], kBeliefColour[1], kBeliefColour[2],
                static_cast<float>(0.3 * share / static_cast<double>(drawn.size()))};
      out.push_back(b);
      const auto& h = replay.box_half_size;
      const double c = std::cos(d.p.yaw);
      const double s = std::sin(d.p.yaw);
      const auto corner = [&](int i) {
        const double lx = (i & 1) != 0 ? h[0] : -h[0];
        const double ly = (i & 2) != 0 ? h[1] : -h[1];
        const double lz = (i & 4) != 0 ? h[2] : -h[2];
        return std::array<double, 3>{d.p.x + c * lx - s * ly, d.p.y + s * lx + c * ly, d.p.z + lz};
      };
      for (int i = 0; i < 8; ++i) {
        for (const int bit : {1, 2, 4}) {
          if ((i & bit) != 0) continue;  // each edge once: from the corner without the bit
          Overlay e;
          e.kind = Overlay::Kind::line;
          e.a = corner(i);
          e.b = corner(i | bit);
          e.size = {1.5, 0, 0};
          e.rgba = {kBeliefColour[0], kBeliefColour[1], kBeliefColour[2],
                    static_cast<float>(0.05 + 0.45 * share)};
          out.push_back(e);
        }
      }
    }
  }
  for (std::size_t k = 1; k < seg.chosen_path.size(); ++k) {
    Overlay s;
    s.kind = Overlay::Kind::segment;
    s.a = seg.chosen_path[k - 1];
    s.b = seg.chosen_path[k];
    s.size = {0.003, 0, 0};
    s.rgba = kPathColour;
    out.push_back(s);
  }
  for (std::size_t k = 0; k < seg.contacts.size(); ++k) {
    if (!key && seg.contact_times[k] > t_motion) break;
    Overlay c;
    c.kind = Overlay::Kind::sphere;
    c.a = seg.contacts[k];
    c.size = {0.008, 0, 0};
    c.rgba = kContactColour;
    out.push_back(c);
  }
  return out;
}

void check(const RenderOptions& o) {
  if (!(o.fps > 0 && o.fps <= 1000)) throw InputError("render: fps must be in (0, 1000]");
  if (o.width < 16 || o.width > 4096 || o.height < 16 || o.height > 4096) {
    throw InputError("render: width and height must be 16..4096 pixels");
  }
}

}  // namespace

Image render_moment(OffscreenRenderer& r, const EpisodeReplay& replay, const ReplaySegment& seg,
                    const double* row, double t_motion, bool key, const RenderOptions& o) {
  std::array<double, 7> q{};
  std::array<double, 2> fingers{};
  std::array<double, 7> box{};
  std::copy_n(row + 1, 7, q.begin());
  std::copy_n(row + 8, 2, fingers.begin());
  std::copy_n(row + 10, 7, box.begin());
  std::string labels;
  std::string values;
  if (seg.iteration > 0) {
    // contact_times increase (read_episode_log): the first one says whether any came yet.
    const bool contact_so_far = !seg.contact_times.empty() && seg.contact_times[0] <= t_motion;
    const bool contact = key ? seg.contact : contact_so_far;
    const double p = key ? seg.grasp_probability : seg.grasp_probability_before;
    labels = "iteration\nP(grasp)\ncontact";
    values = fmt::format("{} / {}{}\n{:.2f}\n{}", seg.iteration, replay.iterations,
                         key ? " (filtered)" : "", p, contact ? "yes" : "no");
  } else {
    labels = "grasp\nP(grasp)\nresult";
    values = fmt::format("after {} iterations\n{:.2f}\n{}", replay.iterations,
                         seg.grasp_probability, seg.lifted ? "lifted" : "failed");
  }
  return r.render(q, fingers, box, overlays_of(replay, seg, t_motion, key, o), labels, values);
}

RenderStats render_episode(const EpisodeReplay& replay, const PandaScene& scene,
                           const RenderOptions& o, const PictureSink& sink) {
  check(o);
  const std::vector<PlannedPicture> plan = plan_pictures(replay, o.fps);  // bounded, or throws
  OffscreenRenderer r(scene, o.width, o.height, o.camera);
  RenderStats stats;
  double render_s = 0;
  const auto timed = [&](const ReplaySegment& seg, const double* row, double t_motion, bool key) {
    const auto t0 = std::chrono::steady_clock::now();
    Image img = render_moment(r, replay, seg, row, t_motion, key, o);
    render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return img;
  };
  for (const PlannedPicture& pic : plan) {
    const ReplaySegment& seg = replay.segments[pic.segment];
    const Image img = timed(seg, seg.rows.data() + pic.row * kReplayWidth, pic.t_motion, pic.key);
    if (pic.key) {
      sink(fmt::format("iteration_{:02d}.png", seg.iteration), encode_png(img));
      ++stats.key_frames;
    } else {
      sink(fmt::format("frame_{:05d}.png", stats.frames), encode_png(img));
      ++stats.frames;
    }
  }
  const std::size_t pictures = stats.frames + stats.key_frames;
  stats.ms_per_frame = pictures > 0 ? 1000 * render_s / static_cast<double>(pictures) : 0;
  return stats;
}

}  // namespace tbe::render
