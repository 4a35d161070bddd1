#!/usr/bin/python3
"""Figure of `tbe_sim experiment grasp-tolerance`.

Usage: plot_grasp_tolerance.py DIR

Reads DIR/grasp_tolerance.csv and DIR/summary.json, writes DIR/grasp_tolerance.png: one panel per
offset along the box's long side, the offset across it against the yaw error, each grasp coloured
by whether the truth world lifted the box and whether grasp_succeeds_on predicted it.
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

CLASSES = [  # (lifted, predicted) -> colour, label
    ((1, 1), "tab:green", "lifted, predicted"),
    ((1, 0), "tab:orange", "lifted, not predicted"),
    ((0, 1), "tab:red", "failed, predicted"),
    ((0, 0), "0.85", "failed, not predicted"),
]


def main(d):
    with open(os.path.join(d, "summary.json")) as f:
        summary = json.load(f)
    rows = list(csv.DictReader(open(os.path.join(d, "grasp_tolerance.csv"))))
    alongs = sorted({float(r["along_m"]) for r in rows})
    n = len(alongs)
    cols = min(n, 4)
    lines = (n + cols - 1) // cols
    fig, axes = plt.subplots(lines, cols, figsize=(3.6 * cols, 3.2 * lines), squeeze=False,
                             sharex=True, sharey=True)
    colour = {c: col for c, col, _ in CLASSES}
    for k, a in enumerate(alongs):
        ax = axes[k // cols][k % cols]
        for (lifted, predicted), col, _ in CLASSES:
            pts = [r for r in rows if float(r["along_m"]) == a and
                   (int(r["lifted"]), int(r["predicted"])) == (lifted, predicted)]
            ax.scatter([float(r["yaw_rad"]) for r in pts],
                       [1000 * float(r["across_m"]) for r in pts],
                       c=colour[(lifted, predicted)], marker="s", s=22, linewidths=0)
        ax.set_title(f"{1000 * a:.0f} mm along")
        if k % cols == 0:
            ax.set_ylabel("across (mm)")
        if k // cols == lines - 1:
            ax.set_xlabel("yaw error (rad)")
    for k in range(n, lines * cols):
        axes[k // cols][k % cols].axis("off")
    fig.legend(handles=[Patch(color=col, label=lab) for _, col, lab in CLASSES],
               loc="lower center", ncol=4, frameon=False)
    fig.suptitle(f"open-loop grasp with the box off its target: {summary['grasps']} grasps, "
                 f"prediction agrees with {100 * summary['agreement']:.1f} %")
    fig.tight_layout(rect=(0, 0.06, 1, 0.95))
    out = os.path.join(d, "grasp_tolerance.png")
    tmp = out + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, out)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: plot_grasp_tolerance.py DIR")
    main(sys.argv[1])
