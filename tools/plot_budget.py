#!/usr/bin/python3
"""The planning budget's regret curve, from BM_CorpusBudget's rows.

Usage: plot_budget.py BENCH.json [MORE.json ...] OUT.png

Reads the BM_CorpusBudget rows at 100 particles x 20 candidates from Google Benchmark JSON files
(`tbe_bench_planner --benchmark_filter='^BM_CorpusBudget/' --benchmark_out=BENCH.json`) and
draws, against the budget, the share of corpus plans whose choice is within 2 % of the exact
planner's best gain and the mean and 95th-percentile relative regret, for the budget in steps and
in seconds, and the budgeted plans' latency beside the budget.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rows(paths):
    out = {}
    for p in paths:
        with open(p) as f:
            for b in json.load(f)["benchmarks"]:
                if not b["name"].startswith("BM_CorpusBudget/") or "particles:100/" not in b["name"]:
                    continue
                by_steps = "by_steps:1" in b["name"]
                out[(by_steps, b["budget_s"])] = b
    return out


def main(paths, png):
    r = rows(paths)
    if not r:
        sys.exit("plot_budget.py: no BM_CorpusBudget rows at 100 particles")
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for by_steps, style, name in [(True, "o-", "in steps"), (False, "s--", "in seconds")]:
        keys = sorted(k for k in r if k[0] == by_steps)
        if not keys:
            continue
        budget = [k[1] for k in keys]
        ax1.plot(budget, [100 * r[k]["agree_share"] for k in keys], style, color="tab:blue",
                 label=f"within 2 % of the exact best ({name})")
        ax1.plot(budget, [100 * r[k]["regret_rel_mean_s"] for k in keys], style, color="tab:orange",
                 label=f"mean regret, % of the best ({name})")
        ax1.plot(budget, [100 * r[k]["regret_rel_p95_s"] for k in keys], style, color="tab:red",
                 label=f"p95 regret, % of the best ({name})")
        ax2.plot(budget, [r[k]["p95_s"] for k in keys], style, color="tab:purple",
                 label=f"p95 latency ({name})")
        ax2.plot(budget, [r[k]["worst_s"] for k in keys], style, color="tab:gray",
                 label=f"worst latency ({name})")
    lim = max(k[1] for k in r) * 1.1
    ax2.plot([0, lim], [0, lim], ":", color="k", label="the budget")
    ax1.set_xlabel("budget (s; in steps: s x 160,000 steps)")
    ax1.set_ylabel("%")
    ax1.set_title("decisions over the corpus plans")
    ax1.legend(fontsize=7)
    ax2.set_xlabel("budget (s)")
    ax2.set_ylabel("latency (s)")
    ax2.set_title("latency, 100 x 20, 2 threads (the machine as the run found it)")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1:-1], sys.argv[-1])
