#!/bin/bash
# tools/calibration.py: hand-computed bins and spreads on a made-up grasp.csv and log, and exit
# 2 for an input it cannot read.
#   test_calibration.sh PYTHON SCRIPT WORKDIR
set -euo pipefail
py=$1 script=$2 dir=$3
rm -rf "$dir" && mkdir -p "$dir/t"
# P 0.1 twice (1 of 2 lifted), P 0.76 / 0.78 / 0.78 (2 of 3 lifted); an errored row left out.
cat > "$dir/t/grasp.csv" <<'CSV'
method,episode,success,iterations,grasp_probability,estimate_error_mm,wall_s,mean_planning_latency_s,grasp_end,trigger,error
proposed,0,0,15,0.100000,1.0,1.0,0.1,finished,budget,
proposed,1,1,15,0.100000,1.0,1.0,0.1,finished,budget,
proposed,2,1,3,0.760000,1.0,1.0,0.1,finished,confident,
proposed,3,1,4,0.780000,1.0,1.0,0.1,finished,confident,
proposed,4,0,5,0.780000,1.0,1.0,0.1,finished,confident,
proposed,5,0,0,0,0,1.0,0,none,none,episode 5: boom
CSV
# One iteration, the box at y = 2 mm with yaw 0 (across = y): particles at y = -+10 mm, equal
# weights: sd 10 mm, error 2 mm. A grasp line is skipped.
cat > "$dir/made.jsonl" <<'LOG'
{"iteration": 1, "grasp_probability": 0.5, "true_box_now": [0.5, 0.002, 0.0], "belief": [[0.5, -0.01, 0.03, 0.0, 0.5], [0.6, 0.01, 0.03, 0.0, 0.5]]}
{"grasp": {}}
LOG
"$py" "$script" "$dir/out" --no-plot --tables "$dir/t" --logs made "$dir/made.jsonl"
out=$(cat "$dir/out/calibration.md")
echo "$out"
grep -qF "Reliability of P(grasp) at the grasp, 5 episodes of 1 tables:" <<<"$out"
grep -qxF "| [0.00, 0.20) | 2 | 0.10 | 0.50 [0.09, 0.91] |" <<<"$out"
grep -qxF "| [0.75, 0.80) | 3 | 0.77 | 0.67 [0.21, 0.94] |" <<<"$out"
grep -qxF "| 1 | 1 | 10.0 | 2.0 | 0.20 | 0.50 |" <<<"$out"
# Confident: P 0.76, 0.78, 0.78, 2 lifted: expected 2.32, z = -0.32 / sqrt(0.5256) = -0.44;
# 2 of 5 episodes, 3 of 5 confident x mean P 0.7733 = 0.464.
grep -qxF "| proposed | 5 | 3 | 2 | 2.3 | -0.44 | 0.400 | 0.464 |" <<<"$out"
# Not readable: one line, exit 2.
set +e
err=$("$py" "$script" "$dir/out2" --no-plot --tables "$dir/none" 2>&1 >/dev/null)
rc=$?
set -e
echo "$err"
[ "$rc" -eq 2 ]
[ "$(wc -l <<<"$err")" -eq 1 ]
