// The object tbe localises (issue 34): its geoms (kernels::ObjectShape) and their horizontal
// geometry (core/object_geometry.hpp): footprint, widths, narrowest width, vertical extent.
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "common.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/core/object_geometry.hpp"
#include "tbe/engine/mujoco/scene.hpp"

namespace tbe::python {
namespace {

using kernels::ObjectGeom;
using kernels::ObjectShape;
using kernels::ShapeType;

const std::array<std::pair<const char*, ShapeType>, 6> kTypes{{{"box", ShapeType::box},
                                                               {"sphere", ShapeType::sphere},
                                                               {"capsule", ShapeType::capsule},
                                                               {"cylinder", ShapeType::cylinder},
                                                               {"ellipsoid", ShapeType::ellipsoid},
                                                               {"mesh", ShapeType::convex}}};

ShapeType type_of(const std::string& name) {
  for (const auto& [n, t] : kTypes) {
    if (name == n) return t;
  }
  throw InputError("ObjectGeom: type '" + name +
                   "' is not one of box, sphere, capsule, cylinder, ellipsoid, mesh");
}

std::string name_of(ShapeType t) {
  for (const auto& [n, type] : kTypes) {
    if (t == type) return n;
  }
  return "?";
}

py::dict geom_dict(const ObjectGeom& g) {
  py::dict d(py::arg("type") = name_of(g.type), py::arg("size") = g.size, py::arg("pos") = g.pos,
             py::arg("quat") = g.quat);
  if (g.type == ShapeType::convex) {
    d["vertices"] =
        copy_of(g.vertices.data(), {static_cast<py::ssize_t>(g.vertices.size() / 3), 3});
  }
  return d;
}

py::array_t<double> polygon_array(const std::vector<Point2>& poly) {
  py::array_t<double> out({static_cast<py::ssize_t>(poly.size()), py::ssize_t{2}});
  auto w = out.mutable_unchecked<2>();
  for (std::size_t i = 0; i < poly.size(); ++i) {
    w(static_cast<py::ssize_t>(i), 0) = poly[i][0];
    w(static_cast<py::ssize_t>(i), 1) = poly[i][1];
  }
  return out;
}

py::dict narrowest_dict(const NarrowestWidth& n) {
  return py::dict(py::arg("width") = n.width, py::arg("direction") = n.direction,
                  py::arg("round") = n.round);
}

}  // namespace

void bind_object(py::module_& m) {
  py::class_<ObjectGeom>(m, "ObjectGeom",
                         R"(One geom of an object, in its body frame (MuJoCo's conventions).

ObjectGeom(type, size=(0, 0, 0), pos=(0, 0, 0), quat=(1, 0, 0, 0), vertices=None): type is box,
sphere, capsule, cylinder, ellipsoid or mesh (its convex hull: vertices, an (V, 3) float64 array
in the geom frame); size as MuJoCo's geom_size (box: half sizes; sphere: radius; capsule and
cylinder: radius, half-length; ellipsoid: semi-axes). Checked when an ObjectShape is made.)")
      .def(py::init([](const std::string& type, std::array<double, 3> size,
                       std::array<double, 3> pos, std::array<double, 4> quat,
                       const py::object& vertices) {
             ObjectGeom g;
             g.type = type_of(type);
             g.size = size;
             g.pos = pos;
             g.quat = quat;
             if (!vertices.is_none()) {
               const py::array v = doubles(vertices, "ObjectGeom: vertices", {-1, 3});
               g.vertices.assign(data_of(v), data_of(v) + v.size());
             }
             return g;
           }),
           py::arg("type"), py::arg("size") = std::array<double, 3>{0, 0, 0},
           py::arg("pos") = std::array<double, 3>{0, 0, 0},
           py::arg("quat") = std::array<double, 4>{1, 0, 0, 0}, py::arg("vertices") = py::none())
      .def_property_readonly("type", [](const ObjectGeom& g) { return name_of(g.type); })
      .def_property_readonly("size", [](const ObjectGeom& g) { return g.size; })
      .def_property_readonly("pos", [](const ObjectGeom& g) { return g.pos; })
      .def_property_readonly("quat", [](const ObjectGeom& g) { return g.quat; })
      .def_property_readonly(
          "vertices",
          [](const ObjectGeom& g) {
            return copy_of(g.vertices.data(), {static_cast<py::ssize_t>(g.vertices.size() / 3), 3});
          })
      .def("as_dict", &geom_dict)
      .def("__repr__", [](const ObjectGeom& g) {
        return "ObjectGeom(" + name_of(g.type) +
               ", size=" + py::repr(py::cast(g.size)).cast<std::string>() + ")";
      });

  py::class_<ObjectShape>(m, "ObjectShape",
                          R"(A rigid object: a union of convex geoms in its body frame.

ObjectShape(geoms): a list of ObjectGeom (checked: a bad size, quaternion or mesh is a
tbe.InputError naming the geom). ObjectShape.box(half_size): one box at the body origin. The
geometry methods take a pose of the body frame (tbe.Pose) and work in the world: footprint (the
convex hull of the object's projection on the table plane, an (K, 2) array counter-clockwise;
exact for boxes and meshes, curved geoms sampled within 1.2e-3 of their radius),
horizontal_width, narrowest_width, vertical_extent.)")
      .def(py::init([](const std::vector<ObjectGeom>& geoms) { return ObjectShape(geoms); }),
           py::arg("geoms"))
      .def_static(
          "box", [](std::array<double, 3> half) { return ObjectShape::box(half); },
          py::arg("half_size"))
      .def_property_readonly("geoms",
                             [](const ObjectShape& s) {
                               return std::vector<ObjectGeom>(s.geoms().begin(), s.geoms().end());
                             })
      .def_property_readonly("single_centred_box", &ObjectShape::single_centred_box)
      .def(
          "footprint",
          [](const ObjectShape& s, const Pose& pose) {
            validate(pose, "ObjectShape.footprint: pose");
            return polygon_array(footprint(s, pose));
          },
          py::arg("pose"))
      .def(
          "horizontal_width",
          [](const ObjectShape& s, const Pose& pose, std::array<double, 2> direction) {
            validate(pose, "ObjectShape.horizontal_width: pose");
            const double n = std::hypot(direction[0], direction[1]);
            if (!(n > 0) || !std::isfinite(n)) {
              throw InputError("ObjectShape.horizontal_width: direction must be finite, non-zero");
            }
            return horizontal_width(s, pose, {direction[0] / n, direction[1] / n});
          },
          py::arg("pose"), py::arg("direction"),
          "The footprint's width (m) across `direction` (x, y; normalised here).")
      .def(
          "narrowest_width",
          [](const ObjectShape& s, const Pose& pose) {
            validate(pose, "ObjectShape.narrowest_width: pose");
            return narrowest_dict(narrowest_width(s, pose));
          },
          py::arg("pose"),
          "{width (m), direction (unit x, y: across it), round (the same in every direction)}.")
      .def(
          "vertical_extent",
          [](const ObjectShape& s, const Pose& pose) {
            validate(pose, "ObjectShape.vertical_extent: pose");
            const VerticalExtent v = vertical_extent(s, pose);
            return py::make_tuple(v.lowest, v.highest);
          },
          py::arg("pose"), "(lowest, highest) world z (m).")
      .def(
          "describe",
          [](const ObjectShape& s, const Pose& pose) {
            validate(pose, "ObjectShape.describe: pose");
            py::list geoms;
            for (const ObjectGeom& g : s.geoms()) geoms.append(geom_dict(g));
            const VerticalExtent v = vertical_extent(s, pose);
            return py::dict(py::arg("geoms") = geoms,
                            py::arg("footprint") = polygon_array(footprint(s, pose)),
                            py::arg("narrowest_width") = narrowest_dict(narrowest_width(s, pose)),
                            py::arg("vertical_extent") = py::make_tuple(v.lowest, v.highest));
          },
          py::arg("pose"),
          "The geoms (dicts) and, at `pose`, the footprint, narrowest width and vertical extent.");
}

}  // namespace tbe::python
