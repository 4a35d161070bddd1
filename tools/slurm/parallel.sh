#!/bin/bash
# The sweep of submit.sh without Slurm: GNU parallel runs the shards, then one merge.
#   tools/slurm/parallel.sh
# Lines to change (or set them in the environment):
TBE_SIM=${TBE_SIM:-$PWD/build/release/tbe_sim}  # path to tbe_sim
EPISODES=${EPISODES:-100}          # episodes per method
TASKS=${TASKS:-10}                 # shards (--shard K/TASKS)
JOBS=${JOBS:-$(nproc)}             # shards run at once
OUT=${OUT:-$PWD/grasp-sweep}       # output directory
SWEEP_FLAGS=${SWEEP_FLAGS:---seed 1}  # the other flags of experiment grasp, same for every shard
# Running it again after an interruption finishes the sweep (--resume). Other machines: add
# `-S host1,host2 --workdir .` (same paths there, OUT on a shared file system). The one-liner:
#   seq 10 | parallel tbe_sim experiment grasp --out out/shard-{} --shard {}/10 --threads 1 \
#     --resume --quiet --no-plot --episodes 100 &&
#   tbe_sim experiment merge out/shard-* --out out/merged
set -euo pipefail
read -ra flags <<<"$SWEEP_FLAGS"
seq "$TASKS" | parallel -q --halt now,fail=1 -j "$JOBS" "$TBE_SIM" experiment grasp \
  --out "$OUT/shard-{}" --episodes "$EPISODES" --shard "{}/$TASKS" --threads 1 --resume --quiet \
  --no-plot "${flags[@]}"
shards=()
for k in $(seq "$TASKS"); do shards+=("$OUT/shard-$k"); done
rm -rf "$OUT/merged.new"
"$TBE_SIM" experiment merge "${shards[@]}" --out "$OUT/merged.new" --no-plot
rm -rf "$OUT/merged"
mv "$OUT/merged.new" "$OUT/merged"
