#include "tbe/render/episode_render.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numbers>
#include <utility>

#include <fmt/core.h>

#include "tbe/engine/core/errors.hpp"

namespace tbe::render {
namespace {

constexpr std::array<float, 3> kBeliefColour{1.0F, 0.55F, 0.0F};           // orange
constexpr std::array<float, 4> kPathColour{0.85F, 0.1F, 0.85F, 1.0F};      // magenta
constexpr std::array<float, 4> kContactColour{0.95F, 0.05F, 0.05F, 1.0F};  // red

// Row-major 3x3 products and the rotation of a unit quaternion (w x y z).
using Mat3 = std::array<double, 9>;
using Vec3 = std::array<double, 3>;

Mat3 quat_mat(const std::array<double, 4>& q) {
  Mat3 r{};
  mju_quat2Mat(r.data(), q.data());
  return r;
}

Mat3 mat_mul(const Mat3& a, const Mat3& b) {
  Mat3 r{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      r[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
    }
  }
  return r;
}

Vec3 mat_vec(const Mat3& a, const Vec3& v) {
  return {a[0] * v[0] + a[1] * v[1] + a[2] * v[2], a[3] * v[0] + a[4] * v[1] + a[5] * v[2],
          a[6] * v[0] + a[7] * v[1] + a[8] * v[2]};
}

Vec3 vec_add(const Vec3& a, const Vec3& b) {
  return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}

// A particle's pose as the rotation R_z(theta) applied after the nominal orientation N and its
// position p: body point v is at p + R_z(theta) N v. Applied as two steps, R_z last and without
// its zero terms, so that for the box scene (N = 1, a centred box) every number is the one the
// box overlay has always had (p.x + c lx - s ly).
struct ParticleFrame {
  Vec3 p{};
  double c = 1, s = 0;  // cos and sin of theta
  Mat3 nominal{1, 0, 0, 0, 1, 0, 0, 0, 1};

  [[nodiscard]] Vec3 point(const Vec3& body) const {
    const Vec3 v = mat_vec(nominal, body);
    return {p[0] + c * v[0] - s * v[1], p[1] + s * v[0] + c * v[1], p[2] + v[2]};
  }
  [[nodiscard]] Mat3 rotation(const Mat3& body) const {
    const Mat3 m = mat_mul(nominal, body);
    Mat3 r{};
    for (int j = 0; j < 3; ++j) {
      r[j] = c * m[j] - s * m[3 + j];
      r[3 + j] = s * m[j] + c * m[3 + j];
      r[6 + j] = m[6 + j];
    }
    return r;
  }
};

ParticleFrame particle_frame(const SceneObject& object, const ReplayParticle& p) {
  const double theta = p.yaw - yaw_of(object.nominal.quat);
  return {{p.x, p.y, p.z}, std::cos(theta), std::sin(theta), quat_mat(object.nominal.quat)};
}

// Overlay::Kind lists the solids in kernels::ShapeType's order (box ... convex: mesh).
Overlay::Kind solid_kind(kernels::ShapeType t) {
  static_assert(static_cast<int>(kernels::ShapeType::convex) ==
                static_cast<int>(Overlay::Kind::mesh));
  return static_cast<Overlay::Kind>(static_cast<int>(t));
}

// The segments (geom frame) outlining one geom: a box's twelve edges (in the order the box
// overlay has always drawn them), the rims of a cylinder and of a capsule's cylindrical part, a
// sphere's and an ellipsoid's equator in the geom's xy plane (kRimSegments each), a convex
// hull's edges between faces of different planes.
constexpr int kRimSegments = 16;

std::vector<std::array<Vec3, 2>> outline(const kernels::ObjectGeom& g,
                                         const kernels::ObjectShape::Hull* hull) {
  std::vector<std::array<Vec3, 2>> out;
  const auto& h = g.size;
  const auto ellipse = [&](double rx, double ry, double z) {
    for (int k = 0; k < kRimSegments; ++k) {
      const double a0 = 2 * std::numbers::pi * k / kRimSegments;
      const double a1 = 2 * std::numbers::pi * (k + 1) / kRimSegments;
      out.push_back({Vec3{rx * std::cos(a0), ry * std::sin(a0), z},
                     Vec3{rx * std::cos(a1), ry * std::sin(a1), z}});
    }
  };
  switch (g.type) {
    case kernels::ShapeType::box: {
      const auto corner = [&](int i) {
        return Vec3{(i & 1) != 0 ? h[0] : -h[0], (i & 2) != 0 ? h[1] : -h[1],
                    (i & 4) != 0 ? h[2] : -h[2]};
      };
      for (int i = 0; i < 8; ++i) {
        for (const int bit : {1, 2, 4}) {
          if ((i & bit) != 0) continue;  // each edge once: from the corner without the bit
          out.push_back({corner(i), corner(i | bit)});
        }
      }
      break;
    }
    case kernels::ShapeType::sphere:
      ellipse(h[0], h[0], 0);
      break;
    case kernels::ShapeType::capsule:
    case kernels::ShapeType::cylinder:
      ellipse(h[0], h[0], -h[1]);
      ellipse(h[0], h[0], h[1]);
      break;
    case kernels::ShapeType::ellipsoid:
      ellipse(h[0], h[1], 0);
      break;
    case kernels::ShapeType::convex: {
      // Each triangle edge once, kept where the two triangles on it lie in different planes.
      const std::vector<int>& t = hull->triangles;
      const std::vector<double>& pl = hull->planes;
      std::map<std::pair<int, int>, std::vector<std::size_t>> faces;
      for (std::size_t f = 0; 3 * f < t.size(); ++f) {
        for (int k = 0; k < 3; ++k) {
          const int u = t[3 * f + k];
          const int v = t[3 * f + (k + 1) % 3];
          faces[{std::min(u, v), std::max(u, v)}].push_back(f);
        }
      }
      const auto vertex = [&](int i) {
        const auto j = static_cast<std::size_t>(3 * i);
        return Vec3{hull->vertices[j], hull->vertices[j + 1], hull->vertices[j + 2]};
      };
      for (const auto& [edge, fs] : faces) {
        bool coplanar = fs.size() == 2;
        for (std::size_t k = 0; coplanar && k < 4; ++k) {
          coplanar = std::abs(pl[4 * fs[0] + k] - pl[4 * fs[1] + k]) < 1e-9;
        }
        if (!coplanar) out.push_back({vertex(edge.first), vertex(edge.second)});
      }
      break;
    }
  }
  return out;
}

}  // namespace

double belief_yaw_period(const SceneObject& object) {
  return object.is_box() ? std::numbers::pi : 2 * std::numbers::pi;
}

std::vector<Overlay> belief_overlays(const mjModel& m, const SceneObject& object,
                                     const std::vector<ReplayParticle>& belief) {
  std::vector<Overlay> out;
  // Near-copies of a particle drawn once (merge_near_particles).
  const std::vector<DrawnParticle> drawn = merge_near_particles(belief, belief_yaw_period(object));
  double w_max = 0;
  for (const DrawnParticle& d : drawn) w_max = std::max(w_max, d.weight);
  const auto geoms = object.shape->geoms();
  // Each geom's outline in its geom frame, once.
  std::vector<std::vector<std::array<Vec3, 2>>> outlines;
  std::vector<Mat3> geom_mat;
  std::size_t hull = 0;
  for (const kernels::ObjectGeom& g : geoms) {
    const bool convex = g.type == kernels::ShapeType::convex;
    outlines.push_back(outline(g, convex ? &object.shape->hulls()[hull] : nullptr));
    if (convex) ++hull;
    geom_mat.push_back(quat_mat(g.quat));
  }
  for (const DrawnParticle& d : drawn) {
    const double share = w_max > 0 ? d.weight / w_max : 1.0;
    const ParticleFrame f = particle_frame(object, d.p);
    for (std::size_t i = 0; i < geoms.size(); ++i) {
      const kernels::ObjectGeom& g = geoms[i];
      // A fill whose opacity sums to at most 0.3 over the whole belief, and the outline: the
      // true object stays visible inside the belief.
      Overlay b;
      b.kind = solid_kind(g.type);
      b.a = f.point(g.pos);
      b.size = g.size;
      b.mat = f.rotation(geom_mat[i]);
      if (b.kind == Overlay::Kind::mesh) {
        b.mesh = m.geom_dataid[object.geoms[i]];
        b.size = {m.geom_size[3 * object.geoms[i]], m.geom_size[3 * object.geoms[i] + 1],
                  m.geom_size[3 * object.geoms[i] + 2]};
      }
      b.rgba = {kBeliefColour[0], kBeliefColour[1], kBeliefColour[2],
                static_cast<float>(0.3 * share / static_cast<double>(drawn.size()))};
      out.push_back(b);
      for (const auto& [u, v] : outlines[i]) {
        Overlay e;
        e.kind = Overlay::Kind::line;
        e.a = f.point(vec_add(g.pos, mat_vec(geom_mat[i], u)));
        e.b = f.point(vec_add(g.pos, mat_vec(geom_mat[i], v)));
        e.size = {1.5, 0, 0};
        e.rgba = {kBeliefColour[0], kBeliefColour[1], kBeliefColour[2],
                  static_cast<float>(0.05 + 0.45 * share)};
        out.push_back(e);
      }
    }
  }
  return out;
}

namespace {

std::vector<Overlay> overlays_of(const OffscreenRenderer& r, const ReplaySegment& seg,
                                 double t_motion, bool key, const RenderOptions& o) {
  std::vector<Overlay> out;
  if (o.draw_belief) {
    out = belief_overlays(r.model(), r.index().object, key ? seg.belief_after : seg.belief_before);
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
  std::array<double, 7> object{};
  std::copy_n(row + 1, 7, q.begin());
  std::copy_n(row + 8, 2, fingers.begin());
  std::copy_n(row + 10, 7, object.begin());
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
  return r.render(q, fingers, object, overlays_of(r, seg, t_motion, key, o), labels, values);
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
