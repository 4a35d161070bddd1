#!/usr/bin/python3
"""The paper's Fig. 4 from Python: the particle entropy terms against the true entropy.

Usage: PYTHONPATH=build/release/python /usr/bin/python3 examples/python/entropy_validation.py \
           [OUT.png] [--particles N] [--seeds S]

The rows come from the engine's experiment (tbe.experiments.entropy_validation, the rows of
`tbe_sim experiment entropy-validation`); each row's H_upper is then computed again here from the
same particle set (drawn with the experiment's stream) through tbe.kernels.particle_entropy, and
must agree to the last bit.
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tbe  # noqa: E402

FAMILIES = ["gaussian", "gamma", "gaussian_mixture"]


def recompute(family, beta_index, beta, seed_index, particles, seed=1):
    """One row's entropy terms from Python: the experiment's stream, the engine's sampler."""
    rng = (tbe.Rng(seed).split(tbe.RngPurpose.experiment).split(FAMILIES.index(family))
           .split(beta_index).split(seed_index))
    xs, ys = tbe.experiments.sample_family(family, beta, rng, particles)
    return tbe.kernels.particle_entropy(np.vstack([xs, ys]), np.zeros(particles), rho=6)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out", nargs="?", default="entropy_validation.png")
    ap.add_argument("--particles", type=int, default=100)
    ap.add_argument("--seeds", type=int, default=10)
    a = ap.parse_args()

    rows = tbe.experiments.entropy_validation(particles=a.particles, seeds=a.seeds)
    betas = np.array(tbe.experiments.default_betas())
    family = np.array(rows["family"])
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, f in zip(axes, FAMILIES):
        sel = family == f
        beta, seed = rows["beta"][sel], rows["seed"][sel]
        truth, upper, planner = (rows[k][sel] for k in ("ground_truth", "h_upper",
                                                        "h_w_plus_h_omega"))
        for i in range(len(beta)):
            bi = int(np.flatnonzero(betas == beta[i])[0])
            e = recompute(f, bi, beta[i], int(seed[i]), a.particles)
            assert e["h_upper"] == upper[i], (f, beta[i], seed[i])
        mean = lambda v: np.array([v[beta == b].mean() for b in betas])  # noqa: E731
        ax.plot(betas, mean(truth), "k-", lw=2, label="ground truth")
        ax.plot(betas, mean(upper), "o-", color="tab:blue", label=r"$H_{upper}$ (Eq. 5)")
        ax.plot(betas, mean(planner), "s--", color="tab:orange", label=r"$H_w + H_\Omega$ (Eq. 8)")
        ax.set_xscale("log")
        ax.set_xlabel(r"$\beta$")
        s = rows["summaries"][f]
        ax.set_title(f"{f}: Spearman {s['spearman']:.2f}")
    axes[0].set_ylabel("entropy (nats)")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(a.out, dpi=100)
    print(" ".join(f"{f} {rows['summaries'][f]['spearman']:.3f}" for f in FAMILIES),
          f"({len(family)} rows, each recomputed from Python) -> {a.out}")


if __name__ == "__main__":
    main()
