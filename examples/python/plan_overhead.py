#!/usr/bin/python3
"""One plan through Python against the same plan in C++ (`tbe_sim plan`), timed in one run.

Usage: PYTHONPATH=build/release/python /usr/bin/python3 examples/python/plan_overhead.py \
           build/release/tbe_sim [--particles 100] [--candidates 20] [--threads 2] [--repeat 10]

Both plan the same iteration (same seed, same prior; the answers are checked equal) `repeat`
times in one process, twice each, alternating (C++, Python, C++, Python), so that a load change
on the machine hits both. Prints the minimum and
median latency of each and the Python / C++ ratio.
"""
import argparse
import json
import statistics
import subprocess
import time

import tbe


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("tbe_sim")
    ap.add_argument("--particles", type=int, default=100)
    ap.add_argument("--candidates", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()

    scene = tbe.PandaScene.load().with_timestep(0.004)
    planner = tbe.Planner(scene, candidates=a.candidates, yaw_scale=max(scene.box_half_size),
                          threads=a.threads)
    rng = tbe.Rng(a.seed)
    belief = tbe.sample_prior(tbe.bimodal_prior(scene.nominal_box_pose()), a.particles,
                              rng.split(tbe.RngPurpose.prior))
    home = scene.home_state()
    py_s, cpp_s = [], []
    for _ in range(2):  # C++, Python, C++, Python: a load change hits both
        out = subprocess.run([a.tbe_sim, "plan", "--particles", str(a.particles), "--candidates",
                              str(a.candidates), "--threads", str(a.threads), "--seed",
                              str(a.seed), "--repeat", str(a.repeat), "--json"], check=True,
                             capture_output=True, text=True)
        ref = json.loads(out.stdout)
        cpp_s += ref["latency_s"]
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            res = planner.plan(belief, home, rng.split(0))
            _ = res.best_gains, res.trajectory  # what a host reads back
            py_s.append(time.perf_counter() - t0)
            assert ref["chosen"] == res.chosen and ref["expected_gain"] == res.best_gains.tolist()
    for name, v in (("python", py_s), ("c++", cpp_s)):
        print(f"{name:7s} min {min(v):.4f} s  median {statistics.median(v):.4f} s")
    print(f"python / c++: min {min(py_s) / min(cpp_s):.3f}, median "
          f"{statistics.median(py_s) / statistics.median(cpp_s):.3f} ({len(py_s)} plans each)")


if __name__ == "__main__":
    main()
