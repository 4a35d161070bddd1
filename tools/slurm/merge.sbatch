#!/bin/bash
# Merges the shards of a sweep submitted by submit.sh (which sets TBE_SIM, TASKS and OUT, the
# lines to change, and runs this job after the whole array succeeded: --dependency=afterok).
# Writes $OUT/merged (replacing an earlier merge only once the new one is complete).
# The figure: python3 tools/plot_grasp.py $OUT/merged (needs matplotlib).
#SBATCH --job-name=tbe-grasp-merge
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${TBE_SIM:?} ${TASKS:?} ${OUT:?}"
shards=()
for k in $(seq "$TASKS"); do shards+=("$OUT/shard-$k"); done
rm -rf "$OUT/merged.new"
"$TBE_SIM" experiment merge "${shards[@]}" --out "$OUT/merged.new" --no-plot
rm -rf "$OUT/merged"
mv "$OUT/merged.new" "$OUT/merged"
echo "merged $TASKS shards into $OUT/merged"
