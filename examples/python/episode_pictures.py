#!/usr/bin/python3
"""Run one episode from Python and draw the belief after every iteration as it arrives.

Usage: PYTHONPATH=build/release/python /usr/bin/python3 examples/python/episode_pictures.py \
           OUTDIR [--seed S] [--particles N] [--candidates C] [--max-iterations K]

The frames are tools/plot_episode.py's (the record handed to the callback has the fields of a
`tbe_sim --log` line, so the same drawing code serves both).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools"))
import plot_episode  # noqa: E402  (chooses the Agg backend)

import tbe  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("outdir")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--particles", type=int, default=100)
    ap.add_argument("--candidates", type=int, default=20)
    ap.add_argument("--max-iterations", type=int, default=15)
    a = ap.parse_args()
    os.makedirs(a.outdir, exist_ok=True)

    records = []

    def on_iteration(rec):
        print(f"iteration {rec.iteration}: contact {rec.contact}, "
              f"P(grasp) {rec.grasp_probability:.3f}, ESS {rec.ess:.1f}")
        records.append(plot_episode.parse_record(rec.to_dict()))

    res = tbe.run_simulated_episode(None, dict(particles=a.particles, candidates=a.candidates,
                                               max_iterations=a.max_iterations),
                                    seed=a.seed, on_iteration=on_iteration)
    limits = plot_episode.view_limits(records)
    for r in records:
        fig = plot_episode.draw_iteration(r, limits)
        plot_episode.save_png(fig, os.path.join(a.outdir, f"iteration_{r['iteration']:02d}.png"),
                              100)
    if records:
        plot_episode.save_png(plot_episode.draw_summary(records),
                              os.path.join(a.outdir, "summary.png"), 100)
    print(f"{'lifted' if res.success else 'failed'} after {res.iterations} iterations, "
          f"P(grasp) {res.grasp_probability:.3f}; {len(records)} frames in {a.outdir}")


if __name__ == "__main__":
    main()
