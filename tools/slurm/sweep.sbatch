#!/bin/bash
# One array task = one shard of a `tbe_sim experiment grasp` sweep. Submitted by submit.sh, which
# sets what to change there (TBE_SIM, EPISODES, TASKS, OUT, TIME, WARN, PARTITION, and the flags
# in SWEEP_ARGV, see flags.sh) and passes them in the environment and as sbatch options (--array,
# --time, --signal, --partition, --output). The shard goes to $OUT/shard-<task>. parallel.sh runs
# it too, without Slurm, with the task in TBE_TASK.
#
# Time limit: sbatch --signal=B:USR1@WARN has Slurm send USR1 to this script WARN seconds
# before the limit (Slurm checks every 30 s: up to 30 s earlier). The trap below then stops
# tbe_sim with SIGTERM (it stops the episodes in flight after their current iteration and keeps
# every finished one) and requeues this task itself (`scontrol requeue`, allowed by --requeue):
# the task goes back to PENDING, starts again from the top after a few seconds, and --resume
# runs only the missing episodes. The merge's afterok sees a requeued task as not done yet and
# waits for its rerun; a task that ran into its limit instead would end TIMEOUT, which afterok
# counts as failed. SIGTERM or SIGINT to this script (scancel, GNU parallel, Ctrl-C) stops
# tbe_sim the same way and ends the task with its status (143, 130), unrequeued.
# tbe_sim runs in the background with `wait` so that bash runs the traps while it works.
#SBATCH --job-name=tbe-grasp
#SBATCH --cpus-per-task=1
#SBATCH --requeue
set -euo pipefail
: "${TBE_SIM:?} ${EPISODES:?} ${TASKS:?} ${OUT:?}"
task=${TBE_TASK:-${SLURM_ARRAY_TASK_ID:?set by Slurm (or TBE_TASK)}}
flags=()
[ -z "${SWEEP_ARGV-}" ] || mapfile -t -d $'\x1f' flags < <(printf '%s' "$SWEEP_ARGV")
echo "task $task/$TASKS, run $((${SLURM_RESTART_COUNT:-0} + 1)), on $(hostname) at $(date -Is)"

pid=
# shellcheck disable=SC2317  # the traps run these
stop_and_requeue() {
  echo "USR1 at $(date -Is): near the time limit, stopping and requeueing"
  kill -TERM "$pid" 2>/dev/null || true
  wait "$pid" || true
  scontrol requeue "$SLURM_JOB_ID"
  exit 0
}
# shellcheck disable=SC2317
stop() {  # $1: the signal's exit status
  [ -n "$pid" ] || exit "$1"
  kill -TERM "$pid" 2>/dev/null || true
  local status=0
  wait "$pid" || status=$?
  exit "$status"
}
trap stop_and_requeue USR1
trap 'stop 143' TERM
trap 'stop 130' INT

"$TBE_SIM" experiment grasp --out "$OUT/shard-$task" --episodes "$EPISODES" \
  --shard "$task/$TASKS" --threads 1 --resume --quiet --no-plot "${flags[@]}" &
pid=$!
status=0
wait "$pid" || status=$?
# 4: the shard is whole but some episodes raised an error; they are rows (grasp.csv's error
# column, counted apart in summary.json), so the task succeeds and the merge runs.
[ "$status" -eq 4 ] && status=0
exit "$status"
