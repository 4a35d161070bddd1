#!/usr/bin/python3
"""What the candidate motions of each family look like, from `tbe_sim --log` files.

Usage: plot_candidate_families.py OUT.png LABEL=LOG.jsonl [LABEL=LOG.jsonl ...]

For each log (one row of the figure, titled LABEL and the log's candidate_family) the first
iteration's candidates: a top view (x-y, m) of the prior's particle boxes (faint), the true box
(black) and every candidate's hand (tcp) path with its target (dot); and a side view (x-z, m) of
the same paths over the table (z = 0, grey) and the true box's silhouette. Paths are the log's
tcp_path (every 10th set-point). The object is drawn as the log's object.footprint where it has
one (its planar body-frame footprint, as plot_episode.py reads it), else box_half_size's
rectangle; the side view's height is 2 box_half_size[2]. A wrong argument, an unreadable or malformed log, or a log
without an iteration is one line on stderr and exit status 2; nothing is written then. Only the
standard library and matplotlib (Agg).
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 (the backend must be chosen first)

USAGE = "usage: plot_candidate_families.py OUT.png LABEL=LOG.jsonl [LABEL=LOG.jsonl ...]"


class InputError(Exception):
    """A problem with the input, reported in one line with exit status 2."""


def first_iteration(path):
    """The first line of a log that holds an iteration."""
    try:
        with open(path, encoding="utf-8") as f:
            for n, line in enumerate(f, 1):
                if not line.strip():
                    continue
                try:
                    rec = json.loads(line)
                except ValueError:
                    raise InputError(f"{path}: line {n}: not JSON") from None
                if isinstance(rec, dict) and "iteration" in rec:
                    return rec
    except OSError as e:
        raise InputError(f"{path}: {e.strerror}") from None
    raise InputError(f"{path}: no iteration line")


def parse(rec, path):
    """Candidates (paths, targets), true box, half sizes, prior particles, family."""
    try:
        cands = [([tuple(map(float, p)) for p in c["tcp_path"]], tuple(map(float, c["target"])))
                 for c in rec["candidates"]]
        truth = tuple(map(float, rec["true_box"]))
        half = tuple(map(float, rec["box_half_size"]))
        prior = rec.get("initial_belief", rec["belief"])
        particles = [(float(p[0]), float(p[1]), float(p[3]), float(p[4])) for p in prior]
        family = str(rec.get("candidate_family", "poke"))
        # The object's outline in its planar body frame (plot_episode.py): the log's
        # object.footprint, else the box's rectangle.
        obj = rec.get("object")
        if isinstance(obj, dict) and "footprint" in obj:
            outline = [(float(q[0]), float(q[1])) for q in obj["footprint"]]
        else:
            outline = [(half[0], half[1]), (-half[0], half[1]), (-half[0], -half[1]),
                       (half[0], -half[1])]
    except (KeyError, TypeError, ValueError, IndexError) as e:
        raise InputError(f"{path}: not a tbe_sim --log iteration line ({e})") from None
    if not cands or len(truth) != 3 or len(half) != 3 or len(outline) < 3:
        raise InputError(f"{path}: no candidates, or a malformed true_box / box_half_size / "
                         "object.footprint")
    return cands, truth, (half, outline), particles, family


def corners(x, y, yaw, outline):
    """The outline turned by yaw, moved to (x, y), closed."""
    c, s = math.cos(yaw), math.sin(yaw)
    pts = outline + outline[:1]
    return [x + c * a - s * b for a, b in pts], [y + s * a + c * b for a, b in pts]


def draw_row(ax_top, ax_side, label, data):
    cands, truth, (half, outline), particles, family = data
    wmax = max((p[3] for p in particles), default=1.0) or 1.0
    for x, y, yaw, w in particles:
        xs, ys = corners(x, y, yaw, outline)
        ax_top.plot(xs, ys, color="tab:blue", lw=0.5, alpha=0.15 * w / wmax + 0.03)
    xs, ys = corners(truth[0], truth[1], truth[2], outline)
    ax_top.plot(xs, ys, color="black", lw=1.5)
    colours = plt.cm.viridis([i / max(1, len(cands) - 1) for i in range(len(cands))])
    for (path, target), col in zip(cands, colours):
        ax_top.plot([p[0] for p in path], [p[1] for p in path], color=col, lw=0.8)
        ax_top.plot(target[0], target[1], "o", color=col, ms=3)
        ax_side.plot([p[0] for p in path], [p[2] for p in path], color=col, lw=0.8)
        ax_side.plot(target[0], target[2], "o", color=col, ms=3)
    ax_side.axhspan(-0.05, 0.0, color="0.85")
    ax_side.axhline(0.0, color="0.4", lw=0.8)
    bx = corners(truth[0], truth[1], truth[2], outline)[0]
    ax_side.fill([min(bx), max(bx), max(bx), min(bx)], [0, 0, 2 * half[2], 2 * half[2]],
                 facecolor="none", edgecolor="black", lw=1.5)
    ax_top.set_title(f"{label} ({family}): top view, {len(cands)} candidates")
    ax_side.set_title(f"{label} ({family}): side view over the table")
    ax_top.set_aspect("equal")
    ax_side.set_aspect("equal")
    ax_top.set_xlabel("x (m)")
    ax_top.set_ylabel("y (m)")
    ax_side.set_xlabel("x (m)")
    ax_side.set_ylabel("z (m)")
    ax_side.set_ylim(-0.05, None)


def main(argv):
    if len(argv) < 3 or not argv[1].endswith(".png") or any("=" not in a for a in argv[2:]):
        print(USAGE, file=sys.stderr)
        return 2
    rows = []
    try:
        for arg in argv[2:]:
            label, path = arg.split("=", 1)
            rows.append((label, parse(first_iteration(path), path)))
    except InputError as e:
        print(f"plot_candidate_families: {e}", file=sys.stderr)
        return 2
    fig, axes = plt.subplots(len(rows), 2, figsize=(12, 4.5 * len(rows)), squeeze=False)
    for (label, data), (ax_top, ax_side) in zip(rows, axes):
        draw_row(ax_top, ax_side, label, data)
    fig.tight_layout()
    out = argv[1]
    tmp = out + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
