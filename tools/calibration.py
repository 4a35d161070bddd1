#!/usr/bin/python3
"""How well P(grasp) and the belief's spread match what happens (docs/results.md, "Calibration").

Usage: calibration.py OUTDIR [--no-plot] [--tables DIR ...] [--logs LABEL FILE ...]...

--tables: `tbe_sim experiment grasp` output directories; their grasp.csv rows (errored ones left
out) give the reliability diagram: the rows binned by P(grasp) at the grasp, per bin the mean P
and the share lifted, with its 95 % Wilson interval; and per method, its confident grasps
(trigger `confident`) against what their P(grasp) predicts: lifted against expected (the sum of
P), z = (lifted - expected) / sqrt(sum of P (1 - P)) (below -2: over-confident), and the share
of episodes lifted after a confident grasp beside the share that a calibrated P would give them
(the share of episodes confident times their mean P: what the threshold leaves reachable).
--logs LABEL FILE...: JSONL logs of `tbe_sim --log` (one episode each) under one label; per
localising iteration, across the true box (along its short side, the grasp's closing direction,
where the grasp tolerates about 15 mm), the belief's weighted spread (sd, m) against its true
error (the weighted mean's offset from the box where it is after the iteration, m), each as the
median over the episodes (a belief in the wrong mode makes a mean meaningless). A calibrated
belief has a median |error| of about 0.67 sd (a normal's); a belief wider than that is
under-confident. Several --logs give one curve each.

Writes OUTDIR/calibration.md (the tables) and, without --no-plot, OUTDIR/calibration.png (both
pictures; matplotlib, Agg). Bad arguments or unreadable inputs: one line on stderr, exit 2.
"""
import csv
import json
import math
import os
import sys

BINS = [0.0, 0.2, 0.4, 0.5, 0.6, 0.7, 0.75, 0.8, 0.9, 1.0000001]


def fail(message):
    print(f"calibration.py: {message}", file=sys.stderr)
    sys.exit(2)


def wilson(k, n, z=1.959963984540054):
    if n == 0:
        return 0.0, 1.0
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def table_rows(dirs):
    rows = []
    for d in dirs:
        with open(os.path.join(d, "grasp.csv")) as f:
            for r in csv.DictReader(f):
                if r.get("error"):
                    continue
                rows.append((float(r["grasp_probability"]), r["success"] == "1",
                             r.get("trigger", ""), r["method"]))
    return rows


def reliability(rows):
    out = []
    for lo, hi in zip(BINS, BINS[1:]):
        sel = [r for r in rows if lo <= r[0] < hi]
        if not sel:
            continue
        k = sum(r[1] for r in sel)
        out.append({"lo": lo, "hi": min(hi, 1.0), "n": len(sel),
                    "mean_p": sum(r[0] for r in sel) / len(sel), "lifted": k / len(sel),
                    "ci": wilson(k, len(sel))})
    return out


def confident_check(rows):
    """Per method, in order of appearance: its confident grasps against their P(grasp)."""
    out = []
    for m in dict.fromkeys(r[3] for r in rows):
        mine = [r for r in rows if r[3] == m]
        conf = [r for r in mine if r[2] == "confident"]
        p = [r[0] for r in conf]
        lifted = sum(r[1] for r in conf)
        var = sum(x * (1 - x) for x in p)
        out.append({"method": m, "episodes": len(mine), "confident": len(conf), "lifted": lifted,
                    "expected": sum(p), "z": (lifted - sum(p)) / math.sqrt(var) if var > 0
                    else float("nan"), "share": lifted / len(mine),
                    "reachable": sum(p) / len(mine)})
    return out


def log_iterations(files):
    """Per iteration index: lists of (spread, error, P(grasp))."""
    per = {}
    for path in files:
        with open(path) as f:
            for line in f:
                line = line.strip()
                if not line:
                    continue
                j = json.loads(line)
                if "iteration" not in j or not j.get("belief") or not j.get("true_box_now"):
                    continue
                b = j["belief"]
                t = j["true_box_now"]
                # The true box's short side: across = -sin(yaw) x + cos(yaw) y.
                c, s = math.cos(t[2]), math.sin(t[2])
                sw = sum(p[4] for p in b)
                across = [-s * p[0] + c * p[1] for p in b]
                m = sum(a * p[4] for a, p in zip(across, b)) / sw
                var = sum(p[4] * (a - m) ** 2 for a, p in zip(across, b)) / sw
                err = abs(m - (-s * t[0] + c * t[1]))
                per.setdefault(j["iteration"], []).append(
                    (math.sqrt(var), err, j.get("grasp_probability") or 0.0))
    return per


def median(v):
    v = sorted(v)
    n = len(v)
    return 0.0 if n == 0 else (v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2]))


def main(argv):
    if len(argv) < 2 or argv[1].startswith("-"):
        fail("usage: calibration.py OUTDIR [--no-plot] [--tables DIR ...] [--logs LABEL FILE ...]...")
    out = argv[1]
    tables, logs, k, plot = [], [], 2, True
    while k < len(argv):
        if argv[k] == "--no-plot":
            plot = False
            k += 1
        elif argv[k] == "--tables":
            k += 1
            while k < len(argv) and not argv[k].startswith("--"):
                tables.append(argv[k])
                k += 1
        elif argv[k] == "--logs":
            if k + 1 >= len(argv):
                fail("--logs needs a label and files")
            label, k = argv[k + 1], k + 2
            files = []
            while k < len(argv) and not argv[k].startswith("--"):
                files.append(argv[k])
                k += 1
            if not files:
                fail(f"--logs {label}: no files")
            logs.append((label, files))
        else:
            fail(f"unknown argument {argv[k]}")
    try:
        rows = table_rows(tables)
        curves = [(label, log_iterations(files)) for label, files in logs]
    except (OSError, ValueError, KeyError, IndexError, TypeError) as e:
        fail(e)
    os.makedirs(out, exist_ok=True)
    md = []
    if rows:
        rel = reliability(rows)
        md.append(f"Reliability of P(grasp) at the grasp, {len(rows)} episodes of "
                  f"{len(tables)} tables:\n")
        md.append("| P(grasp) | episodes | mean P | lifted [95 % CI] |")
        md.append("| --- | --- | --- | --- |")
        for b in rel:
            md.append(f"| [{b['lo']:.2f}, {b['hi']:.2f}) | {b['n']} | {b['mean_p']:.2f} | "
                      f"{b['lifted']:.2f} [{b['ci'][0]:.2f}, {b['ci'][1]:.2f}] |")
        md.append("")
        md.append("Confident grasps against their P(grasp):\n")
        md.append("| method | episodes | confident grasps | lifted | expected (sum of P) | z | "
                  "lifted after a confident grasp, of the episodes | confident share x mean P |")
        md.append("| --- | --- | --- | --- | --- | --- | --- | --- |")
        for c in confident_check(rows):
            md.append(f"| {c['method']} | {c['episodes']} | {c['confident']} | {c['lifted']} | "
                      f"{c['expected']:.1f} | {c['z']:.2f} | {c['share']:.3f} | "
                      f"{c['reachable']:.3f} |")
        md.append("")
    for label, per in curves:
        its = sorted(per)
        md.append(f"Belief against truth, {label} ({max(len(per[i]) for i in its)} episodes):\n")
        md.append("| iteration | episodes | median sd across (mm) | median abs error across (mm) | "
                  "error / sd | mean P(grasp) |")
        md.append("| --- | --- | --- | --- | --- | --- |")
        for i in its:
            s = median([v[0] for v in per[i]])
            e = median([v[1] for v in per[i]])
            p = sum(v[2] for v in per[i]) / len(per[i])
            md.append(f"| {i} | {len(per[i])} | {1000 * s:.1f} | {1000 * e:.1f} | "
                      f"{e / s if s > 0 else float('nan'):.2f} | {p:.2f} |")
        late = [v for i in its if i >= 8 for v in per[i]]
        if late:
            s, e = median([v[0] for v in late]), median([v[1] for v in late])
            md.append(f"| 8 and later | {len(late)} | {1000 * s:.1f} | {1000 * e:.1f} | "
                      f"{e / s if s > 0 else float('nan'):.2f} | "
                      f"{sum(v[2] for v in late) / len(late):.2f} |")
        md.append("")
    with open(os.path.join(out, "calibration.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    if not plot:
        return

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    if rows:
        rel = reliability(rows)
        x = [b["mean_p"] for b in rel]
        y = [b["lifted"] for b in rel]
        lo = [b["lifted"] - b["ci"][0] for b in rel]
        hi = [b["ci"][1] - b["lifted"] for b in rel]
        ax[0].errorbar(x, y, yerr=[lo, hi], marker="o", capsize=4, label="episodes binned by P")
        for b in rel:
            ax[0].annotate(str(b["n"]), (b["mean_p"], b["lifted"]), textcoords="offset points",
                           xytext=(4, -10), fontsize=7)
        ax[0].plot([0, 1], [0, 1], "k:", lw=1, label="calibrated")
        ax[0].set_xlabel("P(grasp) at the grasp (bin mean)")
        ax[0].set_ylabel("share lifted (95 % Wilson CI)")
        ax[0].set_xlim(0, 1)
        ax[0].set_ylim(0, 1.05)
        ax[0].legend(fontsize=8, loc="lower right")
        ax[0].set_title(f"Reliability of P(grasp): {len(rows)} episodes", fontsize=9)
    for label, per in curves:
        its = sorted(per)
        line = ax[1].plot(its, [1000 * median([v[1] for v in per[i]]) for i in its], marker="o",
                          label=f"{label}: median |error|")[0]
        ax[1].plot(its, [1000 * median([v[0] for v in per[i]]) for i in its], ls="--",
                   color=line.get_color(), label=f"{label}: median sd")
    ax[1].set_xlabel("iteration")
    ax[1].set_ylabel("mm")
    ax[1].set_title("Belief across the box: spread against true error", fontsize=9)
    if curves:
        ax[1].legend(fontsize=7)
    fig.tight_layout()
    tmp = os.path.join(out, "calibration.tmp.png")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, os.path.join(out, "calibration.png"))


if __name__ == "__main__":
    main(sys.argv)
