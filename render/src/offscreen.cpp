#include "tbe/render/offscreen.hpp"

#include <GL/osmesa.h>
#include <lodepng.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include <fmt/core.h>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/mujoco/data.hpp"
#include "tbe/engine/mujoco/guard.hpp"

namespace tbe::render {
namespace {

constexpr int kMaxGeom = 12000;  // the scene's geoms plus the overlays

// The MuJoCo geom type of each solid Overlay::Kind, in the enum's order.
constexpr int kSolidTypes[] = {mjGEOM_BOX,      mjGEOM_SPHERE,    mjGEOM_CAPSULE,
                               mjGEOM_CYLINDER, mjGEOM_ELLIPSOID, mjGEOM_MESH};

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};

// The free camera of each view: where it looks (m), how far (m), azimuth and elevation (deg).
struct CameraPreset {
  double lookat[3], distance, azimuth, elevation;
};
constexpr CameraPreset kPresets[] = {
    {{0.42, 0.0, 0.2}, 1.25, 210, -30},   // oblique
    {{0.45, 0.0, 0.0}, 1.1, 180, -89.9},  // top
    {{0.35, 0.0, 0.3}, 1.6, 270, -8},     // side
};

void look(mjvCamera& cam, CameraView view) {
  mjv_defaultCamera(&cam);
  cam.type = mjCAMERA_FREE;
  const CameraPreset& p = kPresets[static_cast<int>(view)];
  for (int k = 0; k < 3; ++k) cam.lookat[k] = p.lookat[k];
  cam.distance = p.distance;
  cam.azimuth = p.azimuth;
  cam.elevation = p.elevation;
}

}  // namespace

CameraView camera_view_from_string(const std::string& name) {
  if (name == "oblique") return CameraView::oblique;
  if (name == "top") return CameraView::top;
  if (name == "side") return CameraView::side;
  throw InputError("camera: \"" + name + "\" is not one of oblique, top, side");
}

std::array<int, 3> Image::pixel(int column, int row) const {
  const std::size_t i = 3 * (static_cast<std::size_t>(row) * static_cast<std::size_t>(width) +
                             static_cast<std::size_t>(column));
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

std::string encode_png(const Image& image) {
  unsigned char* out = nullptr;
  std::size_t size = 0;
  const unsigned err =
      lodepng_encode_memory(&out, &size, image.rgb.data(), static_cast<unsigned>(image.width),
                            static_cast<unsigned>(image.height), LCT_RGB, 8);
  if (err != 0) {
    std::free(out);
    throw Error(std::string("PNG encoding failed: ") + lodepng_error_text(err));
  }
  std::string png(reinterpret_cast<const char*>(out), size);
  std::free(out);
  return png;
}

struct OffscreenRenderer::Gl {
  OSMesaContext context = nullptr;
  std::vector<unsigned char> window;  // OSMesa's own framebuffer (unused: MuJoCo draws offscreen)
  std::unique_ptr<mjModel, ModelDeleter> model;
  DataPtr data;
  mjvScene scene{};
  mjvCamera camera{};
  mjvOption option{};
  mjrContext render{};
  bool scene_made = false;
  bool render_made = false;
  mjvGLCamera last_camera{};

  ~Gl() {
    if (render_made) mjr_freeContext(&render);
    if (scene_made) mjv_freeScene(&scene);
    if (context != nullptr) OSMesaDestroyContext(context);
  }
};

OffscreenRenderer::OffscreenRenderer(const PandaScene& scene, int width, int height,
                                     CameraView view)
    : width_(width), height_(height), index_(scene.index), gl_(std::make_unique<Gl>()) {
  if (width < 16 || width > 4096 || height < 16 || height > 4096) {
    throw InputError(
        fmt::format("render size {} x {}: each side must be 16..4096 pixels", width, height));
  }
  Gl& g = *gl_;
  g.context = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (g.context == nullptr) throw Error("OSMesa: cannot create a software GL context");
  g.window.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 4);
  if (OSMesaMakeCurrent(g.context, g.window.data(), GL_UNSIGNED_BYTE, width, height) == 0) {
    throw Error("OSMesa: cannot make the GL context current");
  }
  mjModel* m = nullptr;
  guarded([&] { m = mj_copyModel(nullptr, scene.model.get()); });
  if (m == nullptr) throw MujocoError("mj_copyModel failed");
  g.model.reset(m);
  g.model->vis.global.offwidth = width;
  g.model->vis.global.offheight = height;
  g.data = make_data(*g.model, "OffscreenRenderer");
  mjv_defaultOption(&g.option);
  for (mjtByte& group : g.option.sitegroup) group = 0;  // sites (flange, tcp) are not the robot
  mjv_defaultScene(&g.scene);
  mjr_defaultContext(&g.render);
  look(g.camera, view);
  const int font = height > 600 ? mjFONTSCALE_150 : mjFONTSCALE_100;
  Gl* gp = &g;
  guarded([gp, font] {
    mjv_makeScene(gp->model.get(), &gp->scene, kMaxGeom);
    gp->scene_made = true;
    mjr_makeContext(gp->model.get(), &gp->render, font);
    gp->render_made = true;
    mjr_setBuffer(mjFB_OFFSCREEN, &gp->render);
  });
  if (g.render.currentBuffer != mjFB_OFFSCREEN) {
    throw Error("MuJoCo: no offscreen framebuffer in this GL context");
  }
}

OffscreenRenderer::~OffscreenRenderer() = default;

const mjModel& OffscreenRenderer::model() const {
  return *gl_->model;
}

std::size_t OffscreenRenderer::max_overlays() const {
  return static_cast<std::size_t>(kMaxGeom - gl_->model->ngeom - 64);
}

Image OffscreenRenderer::render(const std::array<double, 7>& q,
                                const std::array<double, 2>& fingers,
                                const std::array<double, 7>& object,
                                const std::vector<Overlay>& overlays, const std::string& labels,
                                const std::string& values) {
  Gl& g = *gl_;
  mjModel* m = g.model.get();
  mjData* d = g.data.get();
  for (int j = 0; j < index_.joints; ++j) d->qpos[index_.arm_qpos[j]] = q[j];
  for (std::size_t j = 0; j < 2; ++j) d->qpos[index_.finger_qpos[j]] = fingers[j];
  for (int k = 0; k < 7; ++k) d->qpos[index_.object.qpos + k] = object[static_cast<std::size_t>(k)];
  Image img;
  img.width = width_;
  img.height = height_;
  img.rgb.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 3);
  std::vector<unsigned char> flipped(img.rgb.size());
  const std::size_t room = std::min(overlays.size(), max_overlays());
  const mjrRect viewport{0, 0, width_, height_};
  Gl* gp = &g;
  const Overlay* ov = overlays.data();
  const char* l = labels.c_str();
  const char* v = values.c_str();
  unsigned char* px = flipped.data();
  guarded([=] {
    mj_kinematics(m, d);
    mj_comPos(m, d);
    mj_camlight(m, d);
    mjv_updateScene(m, d, &gp->option, nullptr, &gp->camera, mjCAT_ALL, &gp->scene);
    mjvScene& s = gp->scene;
    for (std::size_t i = 0; i < room && s.ngeom < s.maxgeom; ++i) {
      const Overlay& o = ov[i];
      mjvGeom* geom = s.geoms + s.ngeom;
      mjtNum size[3] = {o.size[0], o.size[1], o.size[2]};
      mjtNum pos[3] = {o.a[0], o.a[1], o.a[2]};
      const mjtNum* mat = o.mat.data();
      const float* rgba = o.rgba.data();
      switch (o.kind) {
        case Overlay::Kind::box:
        case Overlay::Kind::sphere:
        case Overlay::Kind::capsule:
        case Overlay::Kind::cylinder:
        case Overlay::Kind::ellipsoid:
        case Overlay::Kind::mesh:
          mjv_initGeom(geom, kSolidTypes[static_cast<int>(o.kind)], size, pos, mat, rgba);
          geom->dataid = o.mesh;  // a mesh: its id, as mjv_updateScene sets it in MuJoCo 2.2
          break;
        case Overlay::Kind::segment:
          mjv_initGeom(geom, mjGEOM_CAPSULE, size, pos, nullptr, rgba);
          mjv_makeConnector(geom, mjGEOM_CAPSULE, o.size[0], o.a[0], o.a[1], o.a[2], o.b[0], o.b[1],
                            o.b[2]);
          break;
        case Overlay::Kind::line:
          mjv_initGeom(geom, mjGEOM_LINE, size, pos, nullptr, rgba);
          mjv_makeConnector(geom, mjGEOM_LINE, o.size[0], o.a[0], o.a[1], o.a[2], o.b[0], o.b[1],
                            o.b[2]);
          break;
      }
      geom->category = mjCAT_DECOR;
      geom->transparent = o.rgba[3] < 1.0F ? 1 : 0;  // drawn after the opaque geoms
      ++s.ngeom;
    }
    mjr_render(viewport, &s, &gp->render);
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, l, v, &gp->render);
    mjr_readPixels(px, nullptr, viewport, &gp->render);
    gp->last_camera = mjv_averageCamera(&s.camera[0], &s.camera[1]);
  });
  // MuJoCo reads the bottom row first.
  const std::size_t stride = static_cast<std::size_t>(width_) * 3;
  for (int r = 0; r < height_; ++r) {
    std::copy_n(flipped.data() + static_cast<std::size_t>(height_ - 1 - r) * stride, stride,
                img.rgb.data() + static_cast<std::size_t>(r) * stride);
  }
  return img;
}

std::optional<std::array<double, 2>> OffscreenRenderer::project(
    const std::array<double, 3>& p) const {
  const mjvGLCamera& c = gl_->last_camera;
  const double f[3] = {c.forward[0], c.forward[1], c.forward[2]};
  const double u[3] = {c.up[0], c.up[1], c.up[2]};
  const double r[3] = {f[1] * u[2] - f[2] * u[1], f[2] * u[0] - f[0] * u[2],
                       f[0] * u[1] - f[1] * u[0]};
  const double v[3] = {p[0] - c.pos[0], p[1] - c.pos[1], p[2] - c.pos[2]};
  const double xc = v[0] * r[0] + v[1] * r[1] + v[2] * r[2];
  const double yc = v[0] * u[0] + v[1] * u[1] + v[2] * u[2];
  const double zc = v[0] * f[0] + v[1] * f[1] + v[2] * f[2];
  if (!(zc > c.frustum_near)) return std::nullopt;
  const double xn = c.frustum_near * xc / zc;
  const double yn = c.frustum_near * yc / zc;
  const double half_width = 0.5 * width_ / height_ * (c.frustum_top - c.frustum_bottom);
  const double col = (xn - (c.frustum_center - half_width)) / (2 * half_width) * width_;
  const double from_bottom = (yn - c.frustum_bottom) / (c.frustum_top - c.frustum_bottom) * height_;
  return std::array<double, 2>{col, height_ - from_bottom};
}

}  // namespace tbe::render
