#!/bin/bash
# Merges the shards of a sweep submitted by submit.sh (which sets TBE_SIM, TASKS and OUT, the
# lines to change, and runs this job after the whole array succeeded: --dependency=afterok);
# parallel.sh runs it too, without Slurm.
# Writes $OUT/merged (replacing an earlier merge only once the new one is complete). One merge
# at a time: clearing merged.new, the merge and the move into place all happen under an flock
# of $OUT/.merge.lock (a second merge waits for the first, up to 10 minutes).
# The figure: python3 tools/plot_grasp.py $OUT/merged (needs matplotlib).
#SBATCH --job-name=tbe-grasp-merge
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${TBE_SIM:?} ${TASKS:?} ${OUT:?}"
shards=()
for k in $(seq "$TASKS"); do shards+=("$OUT/shard-$k"); done
lock="$OUT/.merge.lock"
# Opened only as a regular file (or a new one): a FIFO there would block the open.
if [ -e "$lock" ] && { [ ! -f "$lock" ] || [ -L "$lock" ]; }; then
  echo "merge: $lock: not a regular file" >&2
  exit 2
fi
exec 9>>"$lock"
flock -w 600 9 || { echo "merge: $lock: held by another merge for 10 minutes" >&2; exit 1; }
rm -rf "$OUT/merged.new"
"$TBE_SIM" experiment merge "${shards[@]}" --out "$OUT/merged.new" --no-plot
rm -rf "$OUT/merged"
mv "$OUT/merged.new" "$OUT/merged"
echo "merged $TASKS shards into $OUT/merged"
