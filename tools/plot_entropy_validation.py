#!/usr/bin/python3
"""Draws the paper's Fig. 4 from `tbe_sim experiment entropy-validation --out DIR`.

Usage: plot_entropy_validation.py DIR

Reads DIR/entropy_validation.csv and DIR/summary.json and writes DIR/entropy_validation.png: one
panel per family (Gaussian, Gamma, Gaussian mixture), entropy in nats over beta (log axis): the
ground truth, H_upper (Eq. 5) for every seed with its mean and +-1 standard deviation over the
seeds, and the mean of H_w + H_Omega (Eq. 8). Only the standard library and matplotlib (Agg).
"""

import collections
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 (the backend must be chosen first)

FAMILIES = [
    ("gaussian", "Gaussian: covariance x beta"),
    ("gamma", "Gamma: rate = beta"),
    ("gaussian_mixture", "Gaussian mixture: left y-variance x beta"),
]


def mean_and_sd(values):
    m = sum(values) / len(values)
    if len(values) < 2:
        return m, 0.0
    return m, math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1))


def main(argv):
    if len(argv) != 2:
        sys.stderr.write("usage: plot_entropy_validation.py DIR\n")
        return 2
    out_dir = argv[1]
    with open(os.path.join(out_dir, "summary.json")) as f:
        summary = json.load(f)
    # family -> beta -> lists of values
    truth = collections.defaultdict(dict)
    upper = collections.defaultdict(lambda: collections.defaultdict(list))
    planner = collections.defaultdict(lambda: collections.defaultdict(list))
    with open(os.path.join(out_dir, "entropy_validation.csv")) as f:
        for row in csv.DictReader(f):
            fam, beta = row["family"], float(row["beta"])
            truth[fam][beta] = float(row["ground_truth"])
            upper[fam][beta].append(float(row["h_upper"]))
            planner[fam][beta].append(float(row["h_w_plus_h_omega"]))

    fig, axes = plt.subplots(1, len(FAMILIES), figsize=(15, 4.5))
    for ax, (fam, title) in zip(axes, FAMILIES):
        betas = sorted(truth[fam])
        if not betas:
            ax.set_title(f"{title}\n(no rows)")
            continue
        for b in betas:
            ax.scatter([b] * len(upper[fam][b]), upper[fam][b], s=6, color="tab:blue", alpha=0.35,
                       linewidths=0)
        stats = [mean_and_sd(upper[fam][b]) for b in betas]
        means = [m for m, _ in stats]
        ax.fill_between(betas, [m - s for m, s in stats], [m + s for m, s in stats],
                        color="tab:blue", alpha=0.2, linewidth=0)
        ax.plot(betas, means, color="tab:blue", marker="o", ms=3,
                label="H_upper = H_w + log V(Omega) (Eq. 5)")
        ax.plot(betas, [mean_and_sd(planner[fam][b])[0] for b in betas], color="tab:orange",
                linestyle="--", label="H_w + H_Omega (Eq. 8)")
        ax.plot(betas, [truth[fam][b] for b in betas], color="black", linewidth=2,
                label="ground truth")
        s = summary.get(fam, {})
        rho_all, rho_means = s.get("spearman"), s.get("spearman_of_means")
        fmt = lambda v: "n/a" if v is None else f"{v:.3f}"  # noqa: E731
        ax.set_title(f"{title}\nSpearman {fmt(rho_all)} (rows), {fmt(rho_means)} (means)",
                     fontsize=10)
        ax.set_xscale("log")
        ax.set_xlabel("beta")
        ax.set_ylabel("differential entropy [nats]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    p = summary.get("parameters", {})
    fig.suptitle(f"Particle entropy vs. ground truth: {p.get('particles')} particles, "
                 f"{p.get('seeds')} seeds per beta, rho = {p.get('rho')}", fontsize=11)
    fig.tight_layout()
    # Written beside the target and renamed, like every other output of tbe_sim.
    target = os.path.join(out_dir, "entropy_validation.png")
    tmp = f"{target}.tmp.{os.getpid()}"
    try:
        fig.savefig(tmp, dpi=150, format="png")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
