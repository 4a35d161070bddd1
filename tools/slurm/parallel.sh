#!/bin/bash
# The sweep of submit.sh without Slurm: GNU parallel runs the shards (sweep.sbatch, one per
# shard), then one merge (merge.sbatch).
#   tools/slurm/parallel.sh
# Lines to change (or set them in the environment):
TBE_SIM=${TBE_SIM:-$PWD/build/release/tbe_sim}  # path to tbe_sim
EPISODES=${EPISODES:-100}          # episodes per method
TASKS=${TASKS:-10}                 # shards (--shard K/TASKS)
JOBS=${JOBS:-$(nproc)}             # shards run at once
OUT=${OUT:-$PWD/grasp-sweep}       # output directory (any name: parallel never reads it)
SWEEP_FLAGS=${SWEEP_FLAGS:---seed 1}  # the other flags of experiment grasp, same for every shard
SWEEP_FLAGS_FILE=${SWEEP_FLAGS_FILE:-}  # more of them, one argument a line (flags.sh)
# A shard whose episodes raised errors (exit 4) is finished: its rows say so and the merge runs.
# Running it again after an interruption finishes the sweep (--resume). Other machines: add
# `-S host1,host2 --workdir . --env TBE_SIM,EPISODES,TASKS,OUT,SWEEP_ARGV,TBE_SLURM_DIR` below
# (same paths there, OUT on a shared file system). The one-liner, for plain paths:
#   seq 10 | parallel tbe_sim experiment grasp --out out/shard-{} --shard {}/10 --threads 1 \
#     --resume --quiet --no-plot --episodes 100 &&
#   tbe_sim experiment merge out/shard-* --out out/merged
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# shellcheck source-path=SCRIPTDIR source=flags.sh
source "$here/flags.sh"
sweep_argv || exit 2
mkdir -p "$OUT"
TBE_SLURM_DIR=$here
export TBE_SIM EPISODES TASKS OUT SWEEP_ARGV TBE_SLURM_DIR
# Only the task number is on parallel's command line: parallel would expand {}, {/}, {=perl=}
# and the like inside a path there. The paths go through the environment.
# shellcheck disable=SC2016  # expanded by the shard's bash, not here
seq "$TASKS" | parallel --halt now,fail=1 -j "$JOBS" -q \
  bash -c 'TBE_TASK=$1 exec bash "$TBE_SLURM_DIR/sweep.sbatch"' shard {}
bash "$here/merge.sbatch"
