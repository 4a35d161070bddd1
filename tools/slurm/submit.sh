#!/bin/bash
# Submits a `tbe_sim experiment grasp` sweep to Slurm: an array of TASKS shards (sweep.sbatch)
# and the job that merges them once every shard has succeeded (merge.sbatch, afterok).
#   tools/slurm/submit.sh [extra sbatch options for both jobs]
# Lines to change (or set them in the environment):
TBE_SIM=${TBE_SIM:-$PWD/build/release/tbe_sim}  # path to tbe_sim, the same on every node
EPISODES=${EPISODES:-100}          # episodes per method
TASKS=${TASKS:-10}                 # array tasks = shards (--shard K/TASKS)
OUT=${OUT:-$PWD/grasp-sweep}       # output directory, on a file system every node sees
TIME=${TIME:-02:00:00}             # time limit of one task
WARN=${WARN:-300}                  # seconds before it at which a task stops and requeues itself
                                   # (more than an episode takes; Slurm may signal 30 s early)
PARTITION=${PARTITION:-}           # partition; empty: the cluster's default
SWEEP_FLAGS=${SWEEP_FLAGS:---seed 1}  # the other flags of experiment grasp, same for every task
SWEEP_FLAGS_FILE=${SWEEP_FLAGS_FILE:-}  # more of them, one argument a line, spaces kept (flags.sh)
# Prints the array's job id and the merge job's id (Slurm cancels the merge if a task fails).
# The table ends up in $OUT/merged (table.md, grasp.csv, summary.json); each task's log in
# $OUT/slurm-<array id>_<task>.out.
# A task that reaches WARN seconds before its time limit is stopped (its finished episodes are
# kept) and requeued; the rerun continues with --resume. Submitting again with the same settings
# finishes an unfinished sweep, with the same tbe_sim: a rebuilt one (other version or commit)
# refuses to resume the shards, so point TBE_SIM at a copy that stays put while the sweep runs.
# Without Slurm, GNU parallel runs the same sweep: tools/slurm/parallel.sh.
# OUT may hold spaces and '%' (Slurm reads '%' in --output as a pattern: it is written %% there),
# not a backslash (which turns Slurm's patterns off, so that every task would log to one file).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
[ -x "$TBE_SIM" ] || { echo "submit.sh: $TBE_SIM: no tbe_sim there (set TBE_SIM)" >&2; exit 2; }
if [[ "$OUT" == *\\* ]]; then
  echo "submit.sh: OUT=$OUT: holds a backslash, which Slurm's --output cannot take" >&2
  exit 2
fi
# shellcheck source-path=SCRIPTDIR source=flags.sh
source "$here/flags.sh"
sweep_argv || exit 2
mkdir -p "$OUT"
export TBE_SIM EPISODES TASKS OUT SWEEP_ARGV
logs=${OUT//%/%%}
opts=(--parsable --export=ALL --open-mode=append ${PARTITION:+--partition="$PARTITION"} "$@")
array=$(sbatch "${opts[@]}" --array=1-"$TASKS" --time="$TIME" --signal=B:USR1@"$WARN" \
  --output="$logs/slurm-%A_%a.out" "$here/sweep.sbatch")
array=${array%%;*}
merge=$(sbatch "${opts[@]}" --dependency=afterok:"$array" --kill-on-invalid-dep=yes --time=30 \
  --output="$logs/slurm-%j-merge.out" "$here/merge.sbatch")
echo "$array ${merge%%;*}"
