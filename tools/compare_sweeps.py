#!/usr/bin/env python3
"""Compares two `tbe_sim experiment grasp` (or `experiment merge`) output directories.

    python3 tools/compare_sweeps.py DIR_A DIR_B

Exit 0 when grasp.csv, summary.json and table.md are the same in both, apart from what is
measured or recorded about the run rather than computed from the episodes:
  - grasp.csv: the columns wall_s and mean_planning_latency_s;
  - summary.json: "run_id", "merged_from" (the shards' directories and run ids), "files"
    (the SHA-256 of the files, which hold those times),
    "provenance" -> "command_line", and each method's "median_wall_s".
Everything else must be equal byte for byte (table.md holds no times). Exit 1 with one line per
difference otherwise, 2 when a file is missing or unreadable. Standard library only.
"""

import csv
import io
import json
import sys

TIME_COLUMNS = {"wall_s", "mean_planning_latency_s"}
RUN_KEYS = {"run_id", "files", "merged_from"}


def read(path):
    try:
        with open(path, encoding="utf-8") as f:
            return f.read()
    except OSError as e:
        print(f"compare_sweeps: {path}: {e.strerror}", file=sys.stderr)
        sys.exit(2)


def csv_rows(text):
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return rows
    keep = [i for i, name in enumerate(rows[0]) if name not in TIME_COLUMNS]
    return [[row[i] if i < len(row) else None for i in keep] + row[len(rows[0]):] for row in rows]


def summary(text, path):
    try:
        j = json.loads(text)
    except ValueError:
        print(f"compare_sweeps: {path}: not JSON", file=sys.stderr)
        sys.exit(2)
    for key in RUN_KEYS:
        j.pop(key, None)
    if isinstance(j.get("provenance"), dict):
        j["provenance"].pop("command_line", None)
    for value in j.values():
        if isinstance(value, dict):
            value.pop("median_wall_s", None)
    return j


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    a, b = argv[1], argv[2]
    diffs = []
    ca, cb = csv_rows(read(f"{a}/grasp.csv")), csv_rows(read(f"{b}/grasp.csv"))
    if len(ca) != len(cb):
        diffs.append(f"grasp.csv: {len(ca)} against {len(cb)} lines")
    for n, (ra, rb) in enumerate(zip(ca, cb), start=1):
        if ra != rb:
            diffs.append(f"grasp.csv line {n}: {ra} against {rb}")
    sa = summary(read(f"{a}/summary.json"), f"{a}/summary.json")
    sb = summary(read(f"{b}/summary.json"), f"{b}/summary.json")
    for key in sorted(set(sa) | set(sb)):
        if sa.get(key) != sb.get(key):
            diffs.append(f"summary.json {key}: {sa.get(key)!r} against {sb.get(key)!r}")
    if read(f"{a}/table.md") != read(f"{b}/table.md"):
        diffs.append("table.md differs")
    for d in diffs:
        print(d)
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
