#!/usr/bin/env python3
"""The benchmark regression check: a short suite whose machine-independent figures must stay
above their floors.

Usage:
  regression.py --build BUILD            check (exit 1 if a figure is below its floor)
  regression.py --build BUILD --update-baseline
                                         rewrite bench/baseline/callgrind.json from this machine

Figures (bench/floors.json holds the floors):
  - ratios measured in one run of the Google Benchmark suites (JSON output): SIMD / scalar of
    the pairwise expected weight entropy, of the distance kernel and of the object distance on
    an ellipsoid (BM_ObjectDistance, its iterative search), grouped / pairwise (both SIMD), lazy / naive planning at 25 particles x 5 candidates, and lazy / naive planning in episodes
    (BM_CorpusRatio over bench/corpus/in_episode.txt, its beliefs resampled to 25 particles, 5
    candidates, 1 thread: naive and lazy alternately on every entry, 25-35 s). The corpus's
    full-size rows (BM_Corpus, BM_CorpusBreakdown, BM_CorpusRatio at 100 x 20, the growth
    curves in N_p and N_cand) take minutes and are not run here;
  - the planning budget by work (BM_CorpusBudget over the corpus resampled to 25 particles x 5
    candidates, 1 thread, its budget in steps): no plan may spend more than its steps
    (`budget_work_over_steps`, a ceiling), and every candidate it refined must carry the exact
    planner's gains bit for bit;
  - the standing cylinder's in-episode planning against the box's (BM_CorpusCylinder over
    bench/corpus/in_episode.txt and in_episode_cylinder.txt, resampled to 25 particles, 5
    candidates, 1 thread, the two planned alternately, about 8 s): the ratio of their mean
    latencies may not exceed `in_episode_cylinder_over_box` (a ceiling);
  - the 2-thread speed-up of the rollout pool (BM_ThreadRatio), judged against the parallelism
    the machine gave the benchmark while it ran (see thread_check);
  - instruction counts of the small kernels (tbe_bench_icount, scalar and SSE2 paths) under
    valgrind's callgrind, against bench/baseline/callgrind.json: a count more than `tolerance`
    above its baseline fails. Skipped with a note when valgrind is not installed.
Absolute times are printed, never gated.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ICOUNT_KERNELS = ["weight_entropy", "pairwise", "grouped", "likelihood"]
ICOUNT_ISAS = ["scalar", "sse2"]


def run_bench(exe, pattern, extra=()):
    cmd = [exe, "--benchmark_filter=" + pattern, "--benchmark_format=json"] + list(extra)
    # The floors are the committed corpus's: a corpus named in the caller's environment
    # (TBE_BENCH_CORPUS or TBE_BENCH_CYLINDER_CORPUS, for measuring another robot) is not gated.
    named = ("TBE_BENCH_CORPUS", "TBE_BENCH_CYLINDER_CORPUS")
    env = {k: v for k, v in os.environ.items() if k not in named}
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
    return {b["name"]: b for b in json.loads(out)["benchmarks"]}


def find(benchmarks, prefix):
    hits = [b for n, b in benchmarks.items() if n.startswith(prefix)]
    if len(hits) != 1:
        sys.exit(f"regression.py: expected one benchmark named {prefix}*, found {len(hits)}")
    return hits[0]


def ratios(bench_dir):
    k = run_bench(os.path.join(bench_dir, "tbe_bench_kernels"),
                  "^BM_ExpectedEntropy(Pairwise|Grouped)/(scalar|simd)/100$",
                  ["--benchmark_min_time=0.1"])
    d = run_bench(os.path.join(bench_dir, "tbe_bench_distance"),
                  "^(BM_BoxDistance/panda|BM_ObjectDistance/ellipsoid)_(scalar|simd)/100$",
                  ["--benchmark_min_time=0.1"])
    p = run_bench(os.path.join(bench_dir, "tbe_bench_planner"),
                  "^BM_Plan/naive:[01]/particles:25/candidates:5/threads:1/")
    times = {
        "pairwise scalar": find(k, "BM_ExpectedEntropyPairwise/scalar/100")["real_time"],
        "pairwise simd": find(k, "BM_ExpectedEntropyPairwise/simd/100")["real_time"],
        "grouped simd": find(k, "BM_ExpectedEntropyGrouped/simd/100")["real_time"],
        "distance scalar": find(d, "BM_BoxDistance/panda_scalar/100")["real_time"],
        "distance simd": find(d, "BM_BoxDistance/panda_simd/100")["real_time"],
        "ellipsoid scalar": find(d, "BM_ObjectDistance/ellipsoid_scalar/100")["real_time"],
        "ellipsoid simd": find(d, "BM_ObjectDistance/ellipsoid_simd/100")["real_time"],
        "plan lazy": find(p, "BM_Plan/naive:0/")["real_time"],
        "plan naive": find(p, "BM_Plan/naive:1/")["real_time"],
    }
    units = {"pairwise scalar": "ns", "pairwise simd": "ns", "grouped simd": "ns",
             "distance scalar": "ns", "distance simd": "ns", "ellipsoid scalar": "ns",
             "ellipsoid simd": "ns", "plan lazy": "ms",
             "plan naive": "ms"}
    for name, v in times.items():
        print(f"  time  {name:<18} {v:12.1f} {units[name]}  (printed, not gated)")
    return {
        "pairwise_simd_over_scalar": times["pairwise scalar"] / times["pairwise simd"],
        "grouped_over_pairwise": times["pairwise simd"] / times["grouped simd"],
        "distance_simd_over_scalar": times["distance scalar"] / times["distance simd"],
        "ellipsoid_simd_over_scalar": times["ellipsoid scalar"] / times["ellipsoid simd"],
        "lazy_over_naive": times["plan naive"] / times["plan lazy"],
        "in_episode_lazy_over_naive": in_episode_ratio(bench_dir),
    }


# The in-episode gate's size: the corpus's beliefs resampled to 25 particles, 5 candidates, 1
# thread (both modes single-threaded, so other work on the machine slows both alike).
IN_EPISODE = "BM_CorpusRatio/particles:25/candidates:5/threads:1"


def in_episode_ratio(bench_dir):
    """naive / lazy planning time over the in-episode corpus (BM_CorpusRatio, one run)."""
    p = run_bench(os.path.join(bench_dir, "tbe_bench_planner"), "^" + IN_EPISODE + "/")
    b = find(p, IN_EPISODE)
    print(f"  time  in-episode lazy    {1000 * b['lazy_mean_s']:12.1f} ms  mean of "
          f"{int(b['plans'])} plans, p95 {1000 * b['lazy_p95_s']:.1f} ms  (printed, not gated)")
    print(f"  time  in-episode naive   {1000 * b['naive_mean_s']:12.1f} ms  mean  "
          "(printed, not gated)")
    print(f"  note  in-episode choice  lazy agrees with naive on {b['agree_share']:.0%} of plans, "
          f"largest regret {b['max_regret']:.4f} nats  (printed, not gated)")
    return b["naive_over_lazy"]


# The budget gate's size: as the in-episode ratio's, with the budget in steps.
BUDGET = "BM_CorpusBudget/budget_ms:150/by_steps:1/particles:25/candidates:5/threads:1"


def budget_check(bench_dir, ceilings):
    """Returns (ok, lines to print): a budgeted plan stays within its steps (by work, not wall
    time) and its refined candidates keep the exact gains."""
    p = run_bench(os.path.join(bench_dir, "tbe_bench_planner"), "^" + BUDGET + "/")
    b = find(p, BUDGET)
    ceiling = ceilings["budget_work_over_steps"]
    over = b["max_work_over_budget"]
    differ = int(b["refined_gain_differs"])
    ok = over <= ceiling and differ == 0
    lines = [f"  note  budget in steps      {int(b['budget_steps'])} steps, {b['cut_share']:.0%} of "
             f"plans cut, {b['refined_per_plan']:.1f} candidates refined a plan, within 2 % of the "
             f"exact best in {b['agree_share']:.0%}  (printed, not gated)",
             f"  {'ok  ' if ok else 'FAIL'}  {'budget_work_over_steps':<28} {over:8.3f}  <= "
             f"{ceiling} (the most a plan spent over its steps), refined gains differing: {differ}"]
    return ok, lines


# The cylinder gate's size: both corpora resampled to 25 particles, 5 candidates, 1 thread.
CYLINDER = "BM_CorpusCylinder/particles:25/candidates:5/threads:1"


def cylinder_check(bench_dir, ceilings):
    """Returns (ok, lines to print): the standing cylinder's in-episode planning within its
    ceiling of the box's (BM_CorpusCylinder, one run)."""
    p = run_bench(os.path.join(bench_dir, "tbe_bench_planner"), "^" + CYLINDER + "/")
    b = find(p, CYLINDER)
    ceiling = ceilings["in_episode_cylinder_over_box"]
    ratio = b["cylinder_over_box"]
    ok = ratio <= ceiling
    lines = [f"  time  in-episode box      {1000 * b['box_mean_s']:12.1f} ms  cylinder "
             f"{1000 * b['cylinder_mean_s']:.1f} ms, means of {int(b['box_plans'])} and "
             f"{int(b['cylinder_plans'])} plans  (printed, not gated)",
             f"  {'ok  ' if ok else 'FAIL'}  {'in_episode_cylinder_over_box':<28} {ratio:8.2f}  <= "
             f"{ceiling}"]
    return ok, lines


def thread_ratio(bench_dir):
    """BM_ThreadRatio's counters: the pool's 2-thread / 1-thread wall-clock ratio, the reference's
    (machine_ratio_2_over_1: the same rollouts on two plain threads), their quotient (efficiency),
    the work split and the arithmetic-only reference."""
    t = run_bench(os.path.join(bench_dir, "tbe_bench_rollouts"), "^BM_ThreadRatio")
    return find(t, "BM_ThreadRatio")


# The thread check. What two threads can give depends on the machine: other work lowers a
# wall-clock speed-up (Linux autogroup scheduling gives every session a fair share of the cores,
# whatever its thread count), and two virtual CPUs that share a physical core or its memory
# bandwidth run MuJoCo well below twice as fast.
# So BM_ThreadRatio also times a reference of the same work without the pool's scheduling (the
# same rollouts, halved between two single-thread pools on two plain threads), interleaved with
# the pool's runs. A try is conclusive when the reference shows that the machine gave at least
# `threads_machine_min` of a second core; it passes when the pool turned at least
# `threads_efficiency` of that parallelism into speed-up and no thread ran more than
# 1 / threads_work_split of the rollouts (RolloutPool::tasks_per_slot). Because the reference runs
# the same rollout code, something every rollout shares (a lock, say) would slow it as much as
# the pool; so where plain arithmetic shows two cores (`threads_arithmetic_two`) the rollouts'
# reference must show at least `threads_reference_min` of them. The check
# passes on the first conclusive try that passes and fails on a conclusive try that does not: a
# pool that lost its parallelism fails whatever the load. When no try of TRIES is conclusive, the
# machine cannot show a speed-up at all; the check then says so and judges the work split and the
# efficiency of the last try only.
TRIES = 3


def thread_check(bench_dir, floors):
    """Returns (ok, lines to print)."""
    machine_min = floors["threads_machine_min"]
    eff_floor = floors["threads_efficiency"]
    split_floor = floors["threads_work_split"]
    arithmetic_two = floors["threads_arithmetic_two"]
    reference_min = floors["threads_reference_min"]
    lines = []
    for attempt in range(1, TRIES + 1):
        b = thread_ratio(bench_dir)
        ratio, machine = b["ratio_2_over_1"], b["machine_ratio_2_over_1"]
        eff, split = b["efficiency"], b["work_split"]
        arithmetic = b["register_ratio_2_over_1"]
        shared = arithmetic >= arithmetic_two and machine < reference_min
        ok = eff >= eff_floor and split >= split_floor and not shared
        conclusive = machine >= machine_min
        lines.append(f"  try   threads_2_over_1 {ratio:8.2f}  reference {machine:.2f} "
                     f"(arithmetic only {arithmetic:.2f}), efficiency "
                     f"{eff:.2f} (>= {eff_floor}), work split {split:.2f} (>= {split_floor})"
                     f"{'' if conclusive else f', machine gave < {machine_min} cores: inconclusive'}"
                     f"  (try {attempt} of {TRIES})")
        if conclusive:
            verdict = "ok  " if ok else "FAIL"
            sign = ">=" if eff >= eff_floor else "<"
            lines.append(f"  {verdict}  {'threads_2_over_1':<28} {ratio:8.2f}  efficiency {eff:.2f} "
                         f"{sign} {eff_floor} of the machine's {machine:.2f}"
                         f"{'' if split >= split_floor else f', work split {split:.2f} < {split_floor}'}"
                         f"{'' if not shared else f', the rollouts on plain threads scale {machine:.2f} < {reference_min} where arithmetic scales {arithmetic:.2f}: something the rollouts share'}")
            return ok, lines
    verdict = "ok  " if ok else "FAIL"
    lines.append(f"  {verdict}  {'threads_2_over_1':<28} {ratio:8.2f}  not measurable: the machine "
                 f"gave no second core in {TRIES} tries; checked only the work split {split:.2f} "
                 f"(>= {split_floor}) and the efficiency {eff:.2f} (>= {eff_floor})"
                 f"{'' if not shared else f'; the rollouts on plain threads scale {machine:.2f} < {reference_min} where arithmetic scales {arithmetic:.2f}: something the rollouts share'}")
    return ok, lines


def icounts(bench_dir):
    exe = os.path.join(bench_dir, "tbe_bench_icount")
    counts = {}
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "callgrind.out")
        for k in ICOUNT_KERNELS:
            for isa in ICOUNT_ISAS:
                subprocess.run(["valgrind", "--tool=callgrind", "--collect-atstart=no",
                                "--callgrind-out-file=" + out, exe, k, isa],
                               check=True, capture_output=True)
                with open(out) as f:
                    line = next(l for l in f if l.startswith("summary:"))
                counts[f"{k}/{isa}"] = int(line.split()[1])
    return counts


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", required=True, help="the CMake build directory")
    ap.add_argument("--update-baseline", action="store_true",
                    help="write bench/baseline/callgrind.json from this run")
    a = ap.parse_args()
    bench_dir = os.path.join(a.build, "bench")
    if not os.path.isfile(os.path.join(bench_dir, "tbe_bench_icount")):
        sys.exit(f"regression.py: no benchmarks under {bench_dir} (build with benchmarks on)")
    with open(os.path.join(HERE, "floors.json")) as f:
        floors = json.load(f)
    baseline_path = os.path.join(HERE, "baseline", "callgrind.json")
    have_valgrind = shutil.which("valgrind") is not None

    if a.update_baseline:
        if not have_valgrind:
            sys.exit("regression.py: valgrind is needed to update the baseline")
        counts = icounts(bench_dir)
        tmp = baseline_path + ".tmp"
        with open(tmp, "w") as f:
            json.dump(counts, f, indent=2, sort_keys=True)
            f.write("\n")
        os.replace(tmp, baseline_path)
        print(f"wrote {baseline_path}")
        return 0

    failed = []
    print("ratios (same run), floor:")
    for name, value in ratios(bench_dir).items():
        floor = floors["ratios"][name]
        ok = value >= floor
        print(f"  {'ok  ' if ok else 'FAIL'}  {name:<28} {value:8.2f}  >= {floor}")
        if not ok:
            failed.append(name)
    ok, lines = budget_check(bench_dir, floors["ceilings"])
    print("\n".join(lines))
    if not ok:
        failed.append("budget_work_over_steps")
    ok, lines = cylinder_check(bench_dir, floors["ceilings"])
    print("\n".join(lines))
    if not ok:
        failed.append("in_episode_cylinder_over_box")
    ok, lines = thread_check(bench_dir, floors["threads"])
    print("\n".join(lines))
    if not ok:
        failed.append("threads_2_over_1")
    if have_valgrind:
        with open(baseline_path) as f:
            baseline = json.load(f)
        tol = floors["instruction_tolerance"]
        print(f"instruction counts (callgrind), at most +{tol:.0%} over the baseline:")
        for name, count in icounts(bench_dir).items():
            base = baseline[name]
            ok = count <= base * (1 + tol)
            note = "  (well below: update the baseline)" if count < base * (1 - tol) else ""
            print(f"  {'ok  ' if ok else 'FAIL'}  {name:<22} {count:12d}  baseline {base}{note}")
            if not ok:
                failed.append(name)
    else:
        print("instruction counts: skipped, valgrind is not installed")
    if failed:
        print("regression.py: below the floor: " + ", ".join(failed))
        return 1
    print("regression.py: every figure at or above its floor")
    return 0


if __name__ == "__main__":
    sys.exit(main())
