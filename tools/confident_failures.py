#!/usr/bin/env python3
"""Why confident grasps fail: one method's confident episodes of a Table I run, replayed.

    /usr/bin/python3 tools/confident_failures.py DIR [--method M] [--successes N] [--scene FILE]
                                                 [--out F]

DIR is a `tbe_sim experiment grasp` directory (grasp.csv, summary.json). Every episode of the
method (proposed, the default, or uninformed) that grasped confidently (trigger `confident`) and
failed, and its first N confident episodes that lifted (default 30), is run again with `tbe.run_simulated_episode(seed=..., episode=e)`:
the sweep's seed, particles, candidates and iteration budget and the config its summary
records, on the shipped default scene or --scene, so the same box and the same decisions (the
script checks each outcome and iteration count against its row). For each it records, from the
iterations' log lines:

- moved: the true box moved more than 3 mm or turned more than 0.03 rad before the grasp;
- pushed on: a motion that read at least 3 contacts and still finished (no early stop);
- the estimate's error at the grasp: position (> 30 mm) and yaw modulo pi (> 0.3 rad);
- the true box's yaw more than 0.5 rad from the prior's (yaw 0);
- the weight of the particles within 0.3 rad of the true yaw, after the first iteration and
  at the grasp (medians; an episode confident before any motion counts its prior twice).

Prints one table row per group (failed, lifted) and, with --out, writes every episode's record
as JSON lines. Needs the tbe module (build/release/python on PYTHONPATH, or installed) and
numpy. Exit 2 for a missing or malformed directory or an episode that does not replay.
"""

import argparse
import csv
import json
import math
import os
import statistics
import sys
import tempfile


def fail(message):
    print("confident_failures: " + message, file=sys.stderr)
    sys.exit(2)


def yaw_gap(a, b):
    """|a - b| modulo pi: a box looks the same turned by half a turn."""
    d = (a - b) % math.pi
    return min(d, math.pi - d)


def near_true_yaw(belief, yaw):
    total = sum(p[4] for p in belief)
    return sum(p[4] for p in belief if yaw_gap(p[3], yaw) < 0.3) / total if total > 0 else 0.0


def belief_rows(b):
    """A tbe.Belief as the log's rows: [x, y, z, yaw, weight]."""
    w = b.weights()
    return [[b.pose(i).pos[0], b.pose(i).pos[1], b.pose(i).pos[2], b.pose(i).yaw, w[i]]
            for i in range(len(b))]


def replay(tbe, scene, config, seed, episode):
    lines = []
    result = tbe.run_simulated_episode(scene, config, seed=seed, episode=episode, threads=1,
                                       on_iteration=lambda r: lines.append(r.to_dict()))
    start = result.true_pose
    end = result.true_pose_at_grasp or start
    est = result.estimate
    t0 = (start.pos[0], start.pos[1], start.yaw)
    t = (end.pos[0], end.pos[1], end.yaw)
    first = lines[0]["belief"] if lines else belief_rows(result.initial_belief)
    last = lines[-1]["belief"] if lines else first
    moved = (math.hypot(t[0] - t0[0], t[1] - t0[1]) > 0.003 or yaw_gap(t[2], t0[2]) > 0.03)
    pushed_on = [r["iteration"] for r in lines
                 if sum(r["z"]) >= 3 and r["motion_end"] == "finished"]
    return {
        "episode": episode,
        "success": bool(result.success),
        "iterations": int(result.iterations),
        "moved": moved,
        "pushed_on": pushed_on,
        "position_error_mm": 1000 * math.hypot(est.pos[0] - t[0], est.pos[1] - t[1]),
        "yaw_error": yaw_gap(est.yaw, t[2]),
        "true_yaw_off_prior": yaw_gap(t0[2], 0.0),
        "near_true_yaw_first": near_true_yaw(first, t0[2]),
        "near_true_yaw_grasp": near_true_yaw(last, t[2]),
    }


def row(name, recs):
    n = len(recs)
    if n == 0:
        return f"| {name} | 0 | | | | | | | |"
    share = lambda f: sum(1 for r in recs if f(r))
    med = lambda k: statistics.median(r[k] for r in recs)
    return (f"| {name} | {n} | {share(lambda r: r['moved'])} | {share(lambda r: r['pushed_on'])} | "
            f"{share(lambda r: r['position_error_mm'] > 30)} | {share(lambda r: r['yaw_error'] > 0.3)} | "
            f"{share(lambda r: r['true_yaw_off_prior'] > 0.5)} | "
            f"{med('near_true_yaw_first'):.2f}, {med('near_true_yaw_grasp'):.2f} | "
            f"{statistics.mean(r['iterations'] for r in recs):.1f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--method", choices=("proposed", "uninformed"), default="proposed")
    ap.add_argument("--successes", type=int, default=30)
    ap.add_argument("--scene", help="the MJCF scene the run used (default: the shipped one)")
    ap.add_argument("--out", help="write every episode's record here (JSON lines)")
    a = ap.parse_args()
    if a.successes < 0:
        fail("--successes must be >= 0")
    try:
        with open(os.path.join(a.dir, "summary.json"), encoding="utf-8") as f:
            summary = json.load(f)
        seed = int(summary["seed"])
        sizes = {k: int(summary[k]) for k in ("particles", "candidates", "max_iterations")}
        content = summary["provenance"]["config"]["content"]
        with open(os.path.join(a.dir, "grasp.csv"), encoding="utf-8") as f:
            rows = [r for r in csv.DictReader(f)
                    if r["method"] == a.method and r["trigger"] == "confident"]
    except (OSError, KeyError, ValueError, json.JSONDecodeError) as e:
        fail(f"{a.dir}: not a Table I directory ({e})")
    import tbe  # after the argument checks: a bad directory fails fast
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", encoding="utf-8") as f:
        f.write(content)
        f.flush()
        config = tbe.Config(tbe.Config.from_yaml(f.name), method=a.method, **sizes)
    scene = tbe.PandaScene.load(a.scene, config=config) if a.scene else None
    failed = [r for r in rows if r["success"] == "0"]
    lifted = [r for r in rows if r["success"] == "1"][:a.successes]
    recs = {"failed": [], "lifted": []}
    out = open(a.out, "w", encoding="utf-8") if a.out else None
    for group, chosen in (("failed", failed), ("lifted", lifted)):
        for r in chosen:
            rec = replay(tbe, scene, config, seed, int(r["episode"]))
            if rec["success"] != (r["success"] == "1") or rec["iterations"] != int(r["iterations"]):
                fail(f"episode {r['episode']} does not replay as its row says (another build or "
                     "config?)")
            recs[group].append(rec)
            if out:
                out.write(json.dumps(rec) + "\n")
                out.flush()
    if out:
        out.close()
    print("| confident grasps | episodes | box moved | pushed on without a stop | position error > 30 mm "
          "| yaw error > 0.3 rad | true yaw > 0.5 rad off the prior's | weight near the true yaw: "
          "after it. 1, at the grasp (medians) | iterations |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    print(row("failed", recs["failed"]))
    print(row(f"lifted (first {a.successes})", recs["lifted"]))


if __name__ == "__main__":
    main()
