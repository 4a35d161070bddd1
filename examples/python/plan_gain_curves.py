#!/usr/bin/python3
"""Plan one iteration from the paper's prior and plot every candidate's gain curve.

Usage: PYTHONPATH=build/release/python /usr/bin/python3 examples/python/plan_gain_curves.py \
           [OUT.png] [--particles N] [--candidates C] [--seed S]
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tbe  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out", nargs="?", default="gain_curves.png")
    ap.add_argument("--particles", type=int, default=100)
    ap.add_argument("--candidates", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()

    scene = tbe.PandaScene.load().with_timestep(0.004)  # the planner's model
    planner = tbe.Planner(scene, candidates=a.candidates, yaw_scale=max(scene.box_half_size))
    rng = tbe.Rng(a.seed)
    belief = tbe.sample_prior(tbe.bimodal_prior(scene.nominal_box_pose()), a.particles,
                              rng.split(tbe.RngPurpose.prior))
    res = planner.plan(belief, scene.home_state(), rng.split(0))

    fig, ax = plt.subplots(figsize=(7, 4))
    period = planner.eval_every * scene.timestep
    for c, g in enumerate(res.gain_curves):
        t = period * np.arange(1, len(g) + 1)
        chosen = c == res.chosen
        ax.plot(t, g, lw=2.5 if chosen else 0.8, color="tab:orange" if chosen else "0.6",
                zorder=3 if chosen else 1)
    g = res.gain_curves[res.chosen]
    ax.plot(period * res.prune_step, g[res.prune_step - 1], "k*", ms=12, label="prune step")
    ax.set_xlabel("time along the candidate (s)")
    ax.set_ylabel("expected information gain (nats)")
    ax.set_title(f"{len(res.gain_curves)} candidates, chosen {res.chosen} "
                 f"(gain {res.expected_gain:.3f})")
    ax.legend()
    fig.tight_layout()
    fig.savefig(a.out, dpi=100)
    print(f"chosen {res.chosen}, prune step {res.prune_step}, trajectory "
          f"{res.trajectory.shape[0]} x 7 -> {a.out}")


if __name__ == "__main__":
    main()
