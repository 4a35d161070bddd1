#!/usr/bin/env python3
"""Writes the wedge of scenes/panda_wedge.xml as a Wavefront OBJ mesh (issue 34).

  python3 tools/make_wedge_mesh.py [--out scenes/wedge.obj] [--length L] [--width W] [--height H]

The wedge is a triangular prism: a ridge of length W along y over an isosceles triangle in the
x-z plane with base L (x in [-L/2, L/2]) and height H. Its bounding box is centred at the origin
(z in [-H/2, H/2]), so a body at the origin holds it centred. 6 vertices, 8 triangles, each
counter-clockwise seen from outside. Defaults (m): L = 0.10, W = 0.05, H = 0.06, the default
box's size. The output depends on the arguments only (tests/tools check that regenerating the
shipped file gives the same bytes).
"""
import argparse
import pathlib
import sys

# Vertex indices (0-based): front face y = -W/2 is 0 1 2, back face y = +W/2 is 3 4 5; within a
# face: base left, base right, apex.
TRIANGLES = [
    (0, 1, 2),  # front (-y)
    (3, 5, 4),  # back (+y)
    (0, 3, 4),  # bottom (-z)
    (0, 4, 1),
    (0, 2, 5),  # left slope (-x, +z)
    (0, 5, 3),
    (1, 4, 5),  # right slope (+x, +z)
    (1, 5, 2),
]


def wedge_obj(length, width, height):
    lx, wy, hz = length / 2, width / 2, height / 2
    vertices = []
    for y in (-wy, wy):
        vertices += [(-lx, y, -hz), (lx, y, -hz), (0.0, y, hz)]
    lines = [
        "# The wedge of scenes/panda_wedge.xml, written by tools/make_wedge_mesh.py",
        f"# base {length:g} m along x, ridge {width:g} m along y, height {height:g} m; "
        "units m, bounding box centred at the origin",
    ]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in TRIANGLES]
    return "\n".join(lines) + "\n"


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = pathlib.Path(__file__).resolve().parent.parent
    p.add_argument("--out", default=str(here / "scenes" / "wedge.obj"))
    p.add_argument("--length", type=float, default=0.10)
    p.add_argument("--width", type=float, default=0.05)
    p.add_argument("--height", type=float, default=0.06)
    a = p.parse_args(argv)
    for name in ("length", "width", "height"):
        v = getattr(a, name)
        if not (0 < v <= 1):
            p.error(f"--{name} must be in (0, 1] m")
    pathlib.Path(a.out).write_text(wedge_obj(a.length, a.width, a.height))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
