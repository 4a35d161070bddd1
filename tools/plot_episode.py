#!/usr/bin/python3
"""Frames of one blind-grasp episode from `tbe_sim --log FILE.jsonl` (the paper's Fig. 1 and 7).

Usage: plot_episode.py LOG.jsonl OUTDIR

Reads LOG.jsonl (one JSON object per localising iteration) and writes into OUTDIR (made if
missing):

  iteration_NN.png  one per iteration (NN = its `iteration`, two digits at least): a top view
                    (x-y in metres, equal aspect, the same limits in every frame) of the true
                    object (solid black), each particle's outline after this iteration's filter
                    update (opacity by weight / largest weight), every candidate's hand (tcp)
                    path (thin, faint), the chosen candidate's path (bold) and target (star), the
                    executed path at the measurements with its contact points (z = 1, red dots).
                    Title: iteration, contact, P(grasp) and expected gain.
  summary.png       over the iterations: the belief's H_w and H_Omega (twin axes), their sum
                    (Eq. 8), the expected gain of the chosen candidate and P(grasp) with the
                    grasp threshold (the log's grasp_threshold; 0.75 in logs without it);
                    iterations with a contact are shaded.

Each PNG is written beside its target and renamed. The log is read and checked in full before
anything is written: a wrong argument count, a missing or unreadable log, an empty log or a
malformed line is reported in one line on stderr with exit status 2. Blank lines are skipped; a
null scalar (how nlohmann::json writes NaN) in expected_gain, grasp_probability, h_w or h_omega is
drawn as a gap and titled "n/a". Only the standard library and matplotlib (Agg).

The outline drawn for the object: a record's "scene": {"object": {"footprint": [[x, y], ...]}}
(or a top-level "object" record of that form),
the object's footprint in its planar body frame (core/object_geometry.hpp, planar_footprint: the
convex hull of its projection at its resting orientation turned to yaw 0, m, relative to the body
origin, at least 3 points), placed at each particle's and the truth's (x, y, yaw); a log without
it (older logs): the rectangle of box_half_size.
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 (the backend must be chosen first)
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

USAGE = "usage: plot_episode.py LOG.jsonl OUTDIR"
GRASP_THRESHOLD = 0.75  # EpisodeConfig::grasp_threshold's default, for logs without the key
MARGIN = 0.02  # m around everything drawn in the top views
PARTICLE_COLOUR = (0.12, 0.47, 0.71)  # tab:blue
CHOSEN_COLOUR = "tab:orange"
EXECUTED_COLOUR = "tab:green"


class LogError(Exception):
    """A problem with the input, reported in one line with exit status 2."""


# ---------------------------------------------------------------------------------------------
# Reading and checking the log


def _get(rec, key):
    if not isinstance(rec, dict):
        raise LogError("not a JSON object")
    if key not in rec:
        raise LogError(f"missing field '{key}'")
    return rec[key]


def _number(v, what, optional=False):
    """A finite number; with optional, null (nlohmann's NaN) reads as NaN."""
    if v is None and optional:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise LogError(f"'{what}' is not a number")
    v = float(v)
    if not math.isfinite(v) and not optional:
        raise LogError(f"'{what}' is not finite")
    return v


def _vector(v, n, what):
    """The first n numbers of a list of at least n (a point [x, y, z] gives (x, y) with n = 2)."""
    if not isinstance(v, list) or len(v) < n:
        raise LogError(f"'{what}' is not a list of at least {n} numbers")
    return tuple(_number(c, what) for c in v[:n])


def _points_xy(v, what):
    if not isinstance(v, list):
        raise LogError(f"'{what}' is not a list")
    return [_vector(p, 2, what) for p in v]


def _integer(v, what):
    if isinstance(v, bool) or not isinstance(v, int):
        raise LogError(f"'{what}' is not an integer")
    return v


def _boolean(v, what):
    if not isinstance(v, bool):
        raise LogError(f"'{what}' is not true/false")
    return v


def _outline(rec):
    """The object's footprint in its planar body frame: the log's object.footprint, else the
    rectangle of box_half_size."""
    obj = rec.get("object")
    scene = rec.get("scene")
    if not isinstance(obj, dict) and isinstance(scene, dict):
        obj = scene.get("object")
    if isinstance(obj, dict) and "footprint" in obj:
        pts = obj["footprint"]
        if not isinstance(pts, list) or len(pts) < 3:
            raise LogError("'object.footprint' is not a list of at least 3 points")
        return [tuple(_vector(q, 2, "object.footprint")) for q in pts]
    hx, hy = _vector(_get(rec, "box_half_size"), 2, "box_half_size")
    return [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]


def parse_record(rec):
    """The fields drawn here, checked; anything wrong raises LogError."""
    r = {
        "iteration": _integer(_get(rec, "iteration"), "iteration"),
        "contact": _boolean(_get(rec, "contact"), "contact"),
        "grasp_probability": _number(_get(rec, "grasp_probability"), "grasp_probability", True),
        "expected_gain": _number(_get(rec, "expected_gain"), "expected_gain", True),
        "h_w": _number(_get(rec, "h_w"), "h_w", True),
        "h_omega": _number(_get(rec, "h_omega"), "h_omega", True),
        "ess": _number(rec.get("ess"), "ess", True),
        "motion_end": str(rec.get("motion_end", "")),
        "resample": str(rec.get("resample", "")),
        "retreat": bool(rec.get("retreat", False)),
        # Where the box is after the iteration (it may have been pushed); older logs: the start.
        "true_box": (_vector(rec["true_box_now"], 3, "true_box_now")
                     if rec.get("true_box_now") is not None
                     else _vector(_get(rec, "true_box"), 3, "true_box")),
        "outline": _outline(rec),
    }
    belief = _get(rec, "belief")
    if not isinstance(belief, list):
        raise LogError("'belief' is not a list")
    r["belief"] = []
    for p in belief:
        x, y, _, yaw, w = _vector(p, 5, "belief")
        if w < 0:
            raise LogError("'belief' has a negative weight")
        r["belief"].append((x, y, yaw, w))
    cands = _get(rec, "candidates")
    if not isinstance(cands, list) or not cands:
        raise LogError("'candidates' is not a non-empty list")
    r["candidates"] = [{"target": _vector(_get(c, "target"), 2, "candidates.target"),
                        "path": _points_xy(_get(c, "tcp_path"), "candidates.tcp_path")}
                       for c in cands]
    chosen = _integer(_get(rec, "chosen"), "chosen")
    if not 0 <= chosen < len(cands):
        raise LogError(f"'chosen' = {chosen} is not an index into the {len(cands)} candidates")
    r["chosen"] = chosen
    r["executed"] = _points_xy(_get(rec, "executed_tcp_path"), "executed_tcp_path")
    z = _get(rec, "z")
    if not isinstance(z, list) or any(v not in (0, 1) or isinstance(v, float) for v in z):
        raise LogError("'z' is not a list of 0/1")
    if len(z) != len(r["executed"]):
        raise LogError(f"'z' has {len(z)} entries, 'executed_tcp_path' {len(r['executed'])}")
    r["z"] = [int(v) for v in z]
    return r


def read_log(path):
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.readlines()
    except (OSError, UnicodeDecodeError) as e:
        reason = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        raise LogError(f"cannot read {path}: {reason}") from None
    records, seen = [], set()
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
            if isinstance(obj, dict) and "grasp" in obj and "iteration" not in obj:
                continue  # the grasp line that ends the log
            rec = parse_record(obj)
        except json.JSONDecodeError as e:
            raise LogError(f"{path}:{n}: invalid JSON: {e.msg} (character {e.pos + 1})") from None
        except (LogError, RecursionError) as e:
            raise LogError(f"{path}:{n}: {e}") from None
        if rec["iteration"] in seen:
            raise LogError(f"{path}:{n}: iteration {rec['iteration']} appears twice")
        seen.add(rec["iteration"])
        records.append(rec)
    if not records:
        raise LogError(f"{path}: empty log (no iterations)")
    return records


# ---------------------------------------------------------------------------------------------
# Drawing


def placed(x, y, yaw, outline):
    """The outline (body frame) turned by yaw and moved to (x, y)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return [(x + c * px - s * py, y + s * px + c * py) for px, py in outline]


def view_limits(records):
    """(xmin, xmax, ymin, ymax) over the whole log, so that all frames line up."""
    pts = []
    for r in records:
        pts += placed(*r["true_box"], r["outline"])
        for x, y, yaw, _ in r["belief"]:
            pts += placed(x, y, yaw, r["outline"])
        for c in r["candidates"]:
            pts += c["path"] + [c["target"]]
        pts += r["executed"]
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    return min(xs) - MARGIN, max(xs) + MARGIN, min(ys) - MARGIN, max(ys) + MARGIN


def fmt(v, spec):
    return "n/a" if math.isnan(v) else format(v, spec)


def draw_iteration(r, limits):
    xmin, xmax, ymin, ymax = limits
    span_x, span_y = xmax - xmin, ymax - ymin
    ax_w = 6.0  # inches; the height follows the aspect so that equal axes fill the box
    ax_h = min(max(ax_w * span_y / span_x, 2.5), 9.0)
    left, right, bottom, top = 0.7, 2.6, 0.6, 0.9
    fig = plt.figure(figsize=(left + ax_w + right, bottom + ax_h + top))
    W, H = fig.get_size_inches()
    ax = fig.add_axes([left / W, bottom / H, ax_w / W, ax_h / H])

    # Particles, lightest first so that the heavy ones lie on top.
    belief = sorted(r["belief"], key=lambda p: p[3])
    wmax = max((p[3] for p in belief), default=0.0)
    polys = [placed(x, y, yaw, r["outline"]) for x, y, yaw, _ in belief]
    colours = [PARTICLE_COLOUR + (0.04 + 0.66 * (w / wmax if wmax > 0 else 1.0),)
               for *_, w in belief]
    ax.add_collection(PolyCollection(polys, closed=True, facecolors="none", edgecolors=colours,
                                     linewidths=0.8, zorder=2))

    ax.add_patch(plt.Polygon(placed(*r["true_box"], r["outline"]), closed=True, fill=False,
                             edgecolor="black", linewidth=2.2, zorder=4))

    others = [c for k, c in enumerate(r["candidates"]) if k != r["chosen"]]
    ax.add_collection(LineCollection([c["path"] for c in others if len(c["path"]) > 1],
                                     colors="0.45", linewidths=0.6, alpha=0.35, zorder=3))
    ax.scatter([c["target"][0] for c in others], [c["target"][1] for c in others], s=8,
               color="0.45", alpha=0.5, linewidths=0, zorder=3)
    chosen = r["candidates"][r["chosen"]]
    if chosen["path"]:
        ax.plot(*zip(*chosen["path"]), color=CHOSEN_COLOUR, lw=3.0, alpha=0.85,
                solid_capstyle="round", zorder=5)
    ax.scatter(*chosen["target"], marker="*", s=220, color=CHOSEN_COLOUR, edgecolors="black",
               linewidths=0.8, zorder=8)

    ex = r["executed"]
    if ex:
        ax.plot(*zip(*ex), color=EXECUTED_COLOUR, lw=1.2, marker=".", ms=2.5, zorder=6)
        ax.scatter(*ex[0], marker="o", s=30, facecolors="white", edgecolors=EXECUTED_COLOUR,
                   linewidths=1.2, zorder=7)
    hits = [p for p, z in zip(ex, r["z"]) if z]
    if hits:
        ax.scatter(*zip(*hits), s=45, color="red", edgecolors="darkred", linewidths=0.6,
                   zorder=9)

    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.25, zorder=0)
    ax.set_title(f"Iteration {r['iteration']}: contact {'yes' if r['contact'] else 'no'}, "
                 f"P(grasp) = {fmt(r['grasp_probability'], '.3f')}, "
                 f"expected gain = {fmt(r['expected_gain'], '.3f')}\n"
                 f"motion {r['motion_end'] or 'n/a'}, resample {r['resample'] or 'n/a'}, "
                 f"ESS {fmt(r['ess'], '.1f')}{', retreat' if r['retreat'] else ''}",
                 fontsize=9)
    handles = [
        Line2D([], [], color="black", lw=2.2, label="true object"),
        Patch(facecolor="none", edgecolor=PARTICLE_COLOUR,
              label=f"particles ({len(belief)}),\nopacity by weight"),
        Line2D([], [], color="0.45", lw=0.6, alpha=0.6,
               label=f"other candidates ({len(others)})"),
        Line2D([], [], color=CHOSEN_COLOUR, lw=3.0, label="chosen tcp path"),
        Line2D([], [], color=CHOSEN_COLOUR, marker="*", ms=12, mec="black", ls="none",
               label="chosen target"),
        Line2D([], [], color=EXECUTED_COLOUR, lw=1.2, marker=".", label="executed (20 ms)"),
        Line2D([], [], marker="o", mfc="white", mec=EXECUTED_COLOUR, ls="none",
               label="executed start"),
        Line2D([], [], marker="o", color="red", mec="darkred", ls="none",
               label=f"contact, z = 1 ({len(hits)})"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8,
              frameon=False)
    return fig


def draw_summary(records):
    its = [r["iteration"] for r in records]
    hw = [r["h_w"] for r in records]
    ho = [r["h_omega"] for r in records]
    contacts = [r["iteration"] for r in records if r["contact"]]
    fig, axes = plt.subplots(4, 1, figsize=(8, 9.5), sharex=True)

    ax = axes[0]
    ax.plot(its, hw, color="tab:blue", marker="o", ms=4, label=r"$H_w$ (weight entropy)")
    ax.set_ylabel(r"$H_w$ [nats]", color="tab:blue")
    ax.tick_params(axis="y", labelcolor="tab:blue")
    twin = ax.twinx()
    twin.plot(its, ho, color="tab:purple", marker="s", ms=4,
              label=r"$H_\Omega$ = log m (density term, right axis)")
    twin.set_ylabel(r"$H_\Omega$ [nats]", color="tab:purple")
    twin.tick_params(axis="y", labelcolor="tab:purple")
    ax.legend(handles=ax.get_lines() + twin.get_lines(), fontsize=8, loc="lower center",
              bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False)

    axes[1].plot(its, [a + b for a, b in zip(hw, ho)], color="black", marker="o", ms=4)
    axes[1].set_ylabel("$H_w + H_\\Omega$\n(Eq. 8) [nats]")

    axes[2].plot(its, [r["expected_gain"] for r in records], color=CHOSEN_COLOUR, marker="o",
                 ms=4)
    axes[2].set_ylabel("expected gain\nof chosen [nats]")

    ax = axes[3]
    ax.plot(its, [r["grasp_probability"] for r in records], color="tab:green", marker="o", ms=4,
            label="P(grasp)")
    threshold = records[-1].get("grasp_threshold", GRASP_THRESHOLD)
    ax.axhline(threshold, color="tab:red", ls="--", lw=1.2, label=f"grasp threshold {threshold}")
    ax.set_ylim(0.0, 1.02)
    ax.set_ylabel("P(grasp)")
    ax.set_xlabel("iteration")

    for a in axes:
        for it in contacts:
            a.axvspan(it - 0.4, it + 0.4, color="tab:red", alpha=0.12, lw=0, zorder=0)
        a.grid(True, alpha=0.3)
    ax.legend(handles=ax.get_lines()[:2] + [Patch(color="tab:red", alpha=0.25,
                                                  label="iteration with contact")],
              fontsize=8, loc="upper left")
    ax.set_xlim(min(its) - 0.6, max(its) + 0.6)
    step = max(1, math.ceil(len(its) / 25))
    ax.set_xticks(its[::step])
    fig.suptitle(f"Episode: {len(records)} iterations, {len(contacts)} with contact, "
                 f"final P(grasp) = {fmt(records[-1]['grasp_probability'], '.3f')}\n"
                 "(belief after each iteration's filter update)", fontsize=10)
    fig.tight_layout()
    return fig


def save_png(fig, target, dpi):
    """Written beside the target and renamed, like every other output of tbe_sim."""
    tmp = f"{target}.tmp.{os.getpid()}"
    try:
        fig.savefig(tmp, dpi=dpi, format="png")
        os.replace(tmp, target)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(USAGE + "\n")
        return 2
    log, out_dir = argv[1], argv[2]
    try:
        records = read_log(log)
        if os.path.exists(out_dir) and not os.path.isdir(out_dir):
            raise LogError(f"{out_dir} exists and is not a directory")
        os.makedirs(out_dir, exist_ok=True)
        limits = view_limits(records)
        for r in records:
            save_png(draw_iteration(r, limits),
                     os.path.join(out_dir, f"iteration_{r['iteration']:02d}.png"), dpi=110)
        save_png(draw_summary(records), os.path.join(out_dir, "summary.png"), dpi=110)
    except LogError as e:
        sys.stderr.write(f"plot_episode.py: {e}\n")
        return 2
    except OSError as e:
        where = f" {e.filename}" if e.filename else ""
        sys.stderr.write(f"plot_episode.py: cannot write{where}: {e.strerror or e}\n")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
