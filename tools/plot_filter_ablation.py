#!/usr/bin/python3
"""Figure of `tbe_sim experiment filter-ablation` (the paper's Fig. 7 and Table II).

Usage: plot_filter_ablation.py DIR

Reads DIR/summary.json, DIR/filter_ablation.csv and DIR/example_runs.json, writes
DIR/filter_ablation.png. Top row: one run with contact, the final particles of each filter
(box outlines, opacity by weight) beside the true box (dashed: start, solid: end) and the probe's
path (dots: measurement times, filled where z = 1). Bottom row: the share of active particles
(ap, weight >= ap_threshold_factor / N) per run (histogram), its means with standard deviations next to the
paper's Table II, and the mean MSE (cm^2; summary.json gives m^2) with the prior's MSE marked.
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

VARIANTS = ["binary", "smooth", "smooth_resampled"]
TITLES = {"binary": "Binary", "smooth": "Smooth", "smooth_resampled": "Smooth & Resampled"}
COLOURS = {"binary": "tab:orange", "smooth": "tab:blue", "smooth_resampled": "tab:green"}


def box_outline(x, y, yaw, hx, hy):
    c, s = math.cos(yaw), math.sin(yaw)
    pts = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy)]
    return ([x + c * px - s * py for px, py in pts], [y + s * px + c * py for px, py in pts])


def draw_run(ax, run, variant, half):
    hx, hy = half[0], half[1]
    ax.plot(*box_outline(*run["truth_start"], hx, hy), "k--", lw=1.0, label="truth (start)")
    ax.plot(*box_outline(*run["truth_end"], hx, hy), "k-", lw=1.8, label="truth (end)")
    particles = run[variant]
    wmax = max(p[3] for p in particles) or 1.0
    for x, y, yaw, w in particles:
        ax.plot(*box_outline(x, y, yaw, hx, hy), color=COLOURS[variant],
                alpha=0.08 + 0.92 * w / wmax, lw=1.0)
    probe = run["probe"]
    ax.plot([p[0] for p in probe], [p[1] for p in probe], color="tab:red", lw=0.8)
    hits = [probe[k + 1] for k, z in enumerate(run["z"]) if z]
    ax.scatter([p[0] for p in probe[1:]], [p[1] for p in probe[1:]], s=6, facecolors="none",
               edgecolors="tab:red", lw=0.5)
    if hits:
        ax.scatter([p[0] for p in hits], [p[1] for p in hits], s=10, color="tab:red",
                   label="z = 1")
    ax.add_patch(plt.Circle(probe[-1], 0.01, color="tab:red", alpha=0.5))
    ax.set_aspect("equal")
    ax.set_title(f"{TITLES[variant]} (run {run['run']})", fontsize=9)
    ax.tick_params(labelsize=7)


def main():
    out = sys.argv[1]
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(out, "filter_ablation.csv")) as f:
        rows = [r for r in csv.DictReader(f) if r["valid"] == "1"]
    examples = {"runs": []}
    path = os.path.join(out, "example_runs.json")
    if os.path.exists(path):
        with open(path) as f:
            examples = json.load(f)

    fig = plt.figure(figsize=(12, 7.5))
    grid = fig.add_gridspec(2, 3, height_ratios=[1.2, 1.0])
    if examples["runs"]:
        run = examples["runs"][0]
        for i, v in enumerate(VARIANTS):
            ax = fig.add_subplot(grid[0, i])
            draw_run(ax, run, v, examples["box_half_size"])
            if i == 0:
                ax.legend(fontsize=7, loc="best")

    ax = fig.add_subplot(grid[1, 0])
    n = summary["particles"]
    bins = [(k - 0.5) / n for k in range(n + 2)]  # one bin per possible share k / N
    for v in VARIANTS:
        ap = [float(r["ap"]) for r in rows if r["variant"] == v]
        ax.hist(ap, bins=bins, histtype="step", color=COLOURS[v], label=TITLES[v], lw=1.4)
    ax.set_xlabel("share of active particles per run", fontsize=8)
    ax.set_ylabel("runs", fontsize=8)
    ax.legend(fontsize=7)
    ax.tick_params(labelsize=7)

    paper = summary["paper"]
    ax = fig.add_subplot(grid[1, 1])
    xs = range(len(VARIANTS))
    ax.bar([x - 0.2 for x in xs], [summary[v]["ap"]["mean"] for v in VARIANTS], 0.4,
           yerr=[summary[v]["ap"]["std"] for v in VARIANTS],
           color=[COLOURS[v] for v in VARIANTS], capsize=3, label="ours")
    ax.bar([x + 0.2 for x in xs], [paper[v]["ap"]["mean"] for v in VARIANTS], 0.4,
           yerr=[paper[v]["ap"]["std"] for v in VARIANTS], color="lightgrey", capsize=3,
           label="paper")
    ax.set_xticks(list(xs))
    ax.set_xticklabels([TITLES[v] for v in VARIANTS], fontsize=7)
    ax.set_ylabel("share of active particles", fontsize=8)
    ax.legend(fontsize=7)
    ax.tick_params(labelsize=7)

    ax = fig.add_subplot(grid[1, 2])
    cm2 = 1e4  # per m^2
    ax.bar(list(xs), [summary[v]["mse_m2"]["mean"] * cm2 for v in VARIANTS],
           yerr=[summary[v]["mse_m2"]["std"] * cm2 for v in VARIANTS],
           color=[COLOURS[v] for v in VARIANTS], capsize=3)
    ax.axhline(summary["binary"]["mse_prior_m2"] * cm2, color="k", ls="--", lw=1.0,
               label="prior")
    ax.legend(fontsize=7)
    ax.set_xticks(list(xs))
    ax.set_xticklabels([TITLES[v] for v in VARIANTS], fontsize=7)
    ax.set_ylabel("weighted MSE (cm$^2$)", fontsize=8)
    ax.set_title("paper (unit not stated): " + ", ".join(
        f"{paper[v]['mse']['mean']:.2f}" for v in VARIANTS), fontsize=8)
    ax.tick_params(labelsize=7)

    fig.suptitle(f"Particle-filter ablation: {summary['valid_runs']} runs, "
                 f"{summary['particles']} particles, seed {summary['seed']}", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "filter_ablation.png"), dpi=120)


if __name__ == "__main__":
    main()
