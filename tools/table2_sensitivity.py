#!/usr/bin/env python3
"""Table II's sensitivity: binary against smooth over gamma and the reading period.

  /usr/bin/python3 tools/table2_sensitivity.py TBE_SIM OUT [--runs N] [--seed S]

Runs `TBE_SIM experiment filter-ablation` once per cell, gamma in {10, 30, 100, 300, 1000} /m,
the reading period in {10, 20, 50} ms, with and without the guarded stop (30 cells), N runs a
cell (default 1000), into OUT/cells/<cell>/ (summary.json and table.md kept, the per-run CSV
dropped). A cell whose summary.json exists is not run again, so an interrupted sweep resumes
where it stopped. Then writes OUT/sensitivity.md (one row per cell: MSE over the prior's and AP
of each filter) and OUT/sensitivity.png, and OUT/sensitivity.json with every cell's figures.
"""
import argparse
import json
import pathlib
import shutil
import subprocess
import sys

GAMMAS = [10, 30, 100, 300, 1000]
PERIODS = [0.01, 0.02, 0.05]
VARIANTS = ["binary", "smooth", "smooth_resampled"]


def cell_name(guarded, period, gamma):
    return f"{'guarded' if guarded else 'unguarded'}_p{int(round(period * 1000)):03d}ms_g{gamma:04d}"


def run_cell(tbe_sim, out, guarded, period, gamma, runs, seed):
    d = out / "cells" / cell_name(guarded, period, gamma)
    if (d / "summary.json").exists():
        return json.loads((d / "summary.json").read_text())
    tmp = d.with_name(d.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    cmd = [tbe_sim, "experiment", "filter-ablation", "--out", str(tmp), "--runs", str(runs),
           "--seed", str(seed), "--gamma", str(gamma), "--period", str(period), "--quiet",
           "--no-plot"]
    if not guarded:
        cmd.append("--no-guarded-stop")
    subprocess.run(cmd, check=True)
    for f in tmp.iterdir():
        if f.name not in ("summary.json", "table.md"):
            f.unlink()
    shutil.rmtree(d, ignore_errors=True)
    tmp.rename(d)  # the cell appears whole or not at all
    return json.loads((d / "summary.json").read_text())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tbe_sim")
    ap.add_argument("out", type=pathlib.Path)
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    if a.runs < 1:
        sys.exit("table2_sensitivity: --runs must be at least 1")
    a.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for guarded in (True, False):
        for period in PERIODS:
            for gamma in GAMMAS:
                s = run_cell(a.tbe_sim, a.out, guarded, period, gamma, a.runs, a.seed)
                row = {"guarded": guarded, "period_s": period, "gamma_per_m": gamma}
                for v in VARIANTS:
                    row[v] = {"mse_over_prior": s[v]["mse_over_prior"],
                              "ap": s[v]["ap"]["mean"], "ap_std": s[v]["ap"]["std"],
                              "runs": s[v]["runs"]}
                rows.append(row)
                print(f"{cell_name(guarded, period, gamma)}: binary {row['binary']['mse_over_prior']:.3f}"
                      f" / {row['binary']['ap']:.2f}, smooth {row['smooth']['mse_over_prior']:.3f}"
                      f" / {row['smooth']['ap']:.2f}", flush=True)
    (a.out / "sensitivity.json").write_text(json.dumps({"runs_per_cell": a.runs, "seed": a.seed,
                                                         "cells": rows}, indent=1) + "\n")
    lines = ["| guarded stop | period | gamma (1/m) | MSE/prior: binary | smooth | smooth & resampled"
             " | AP: binary | smooth | smooth & resampled |", "|" + " --- |" * 9]
    for r in rows:
        lines.append("| {} | {:.0f} ms | {} | {:.3f} | {:.3f} | {:.3f} | {:.2f} | {:.2f} | {:.2f} |"
                     .format("yes" if r["guarded"] else "no", r["period_s"] * 1000, r["gamma_per_m"],
                             *[r[v]["mse_over_prior"] for v in VARIANTS],
                             *[r[v]["ap"] for v in VARIANTS]))
    (a.out / "sensitivity.md").write_text("\n".join(lines) + "\n")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("table2_sensitivity: no matplotlib, no picture")
        return
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for col, guarded in enumerate((True, False)):
        for period, colour in zip(PERIODS, ("tab:blue", "tab:orange", "tab:green")):
            sel = [r for r in rows if r["guarded"] == guarded and r["period_s"] == period]
            g = [r["gamma_per_m"] for r in sel]
            for v, style in (("binary", ":"), ("smooth", "-"), ("smooth_resampled", "--")):
                label = f"{v}, {period * 1000:.0f} ms" if col == 0 else None
                axes[0][col].plot(g, [r[v]["mse_over_prior"] for r in sel], style, color=colour,
                                  marker="o", ms=3, label=label)
                axes[1][col].plot(g, [r[v]["ap"] for r in sel], style, color=colour, marker="o",
                                  ms=3)
        axes[0][col].axhline(1.0, color="grey", lw=0.5)
        axes[0][col].set_title(("guarded stop" if guarded else "no guarded stop")
                               + f", {a.runs} runs a cell")
        axes[1][col].set_xscale("log")
        axes[1][col].set_xlabel("gamma (1/m)")
    axes[0][0].set_ylabel("MSE / prior MSE (below 1: better than the prior)")
    axes[1][0].set_ylabel("share of active particles")
    axes[0][0].legend(fontsize=6, ncol=3)
    fig.tight_layout()
    fig.savefig(a.out / "sensitivity.png", dpi=110)


if __name__ == "__main__":
    main()
