// Offscreen pictures of a Panda-and-object scene with MuJoCo 2.2's renderer, in a software GL
// context (OSMesa): no display, no GPU. The GL context is current on the constructing thread
// only; use an OffscreenRenderer on that thread.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tbe/engine/mujoco/scene.hpp"

namespace tbe::render {

enum class CameraView {
  oblique,  // from the front left, above the table: the arm, the object and the belief
  top,      // straight down on the table around the object
  side,     // from the robot's left, nearly level
};

// Throws tbe::InputError for a name other than "oblique", "top", "side".
CameraView camera_view_from_string(const std::string& name);

// A picture: width x height pixels, RGB, 8 bits per channel, the top row first.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<unsigned char> rgb;  // (height x width x 3)
  [[nodiscard]] std::array<int, 3> pixel(int column, int row) const;
};

// PNG file contents of `image` (lodepng). Throws tbe::Error if encoding fails.
std::string encode_png(const Image& image);

// A translucent or opaque shape added to one picture on top of the scene's own geoms.
struct Overlay {
  // The solids are MuJoCo's geom types (box, sphere, capsule, cylinder, ellipsoid, mesh); a
  // segment is a capsule from a to b, a line a line from a to b.
  enum class Kind {
    box,
    sphere,
    capsule,
    cylinder,
    ellipsoid,
    mesh,
    segment,
    line
  } kind = Kind::box;
  std::array<double, 3> a{};     // m: a solid's centre, a segment's or line's start
  std::array<double, 3> b{};     // m: segment or line end
  std::array<double, 3> size{};  // a solid's MuJoCo geom_size (m; a mesh's is not drawn); size[0]:
                                 // segment radius (m), line width (pixels)
  // A solid's orientation: geom frame -> world, row-major (MuJoCo's geom_xmat).
  std::array<double, 9> mat{1, 0, 0, 0, 1, 0, 0, 0, 1};
  int mesh = -1;  // Kind::mesh: the mesh id in the scene's model (drawn as MuJoCo draws it)
  std::array<float, 4> rgba{1, 1, 1, 1};
};

class OffscreenRenderer {
 public:
  // Makes a software GL context and MuJoCo's render context for `scene` at width x height
  // pixels (16..4096 each). Throws tbe::InputError for a bad size, tbe::Error when no GL context
  // can be made, tbe::MujocoError from MuJoCo.
  OffscreenRenderer(const PandaScene& scene, int width, int height, CameraView view);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  // Renders the scene with the arm at q (q1..q7, rad), the fingers at `fingers` (m) and the
  // object's body at `object` (x y z m, qw qx qy qz), plus `overlays` (at most max_overlays(); more
  // are dropped) and a caption in the top-left corner: `labels` and `values` are two columns, lines
  // split by '\n'.
  Image render(const std::array<double, 7>& q, const std::array<double, 2>& fingers,
               const std::array<double, 7>& object, const std::vector<Overlay>& overlays,
               const std::string& labels, const std::string& values);

  // Where the world point p (m) lies in the last rendered picture: (column, row from the top) in
  // pixels, fractional; empty when p is behind the camera.
  [[nodiscard]] std::optional<std::array<double, 2>> project(const std::array<double, 3>& p) const;

  [[nodiscard]] std::size_t max_overlays() const;
  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  // The scene's model (the renderer's copy) and index, as the constructor read them.
  [[nodiscard]] const mjModel& model() const;
  [[nodiscard]] const PandaIndex& index() const { return index_; }

 private:
  struct Gl;
  int width_ = 0;
  int height_ = 0;
  PandaIndex index_;
  std::unique_ptr<Gl> gl_;
};

}  // namespace tbe::render
