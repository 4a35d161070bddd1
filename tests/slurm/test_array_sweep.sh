#!/bin/bash
# tools/slurm on a throwaway one-node Slurm cluster (cluster.sh): the merged result of each sweep
# must equal a single-machine run of it (tools/compare_sweeps.py, measured times aside).
#   test_array_sweep.sh TBE_SIM SOURCE_DIR
# Case "array": a 4-task array plus the merge job (afterok), into an OUT whose name holds a
# space and a '%' before a letter of Slurm's file name patterns (submit.sh writes it %%), and
# with a flag whose value holds a space (SWEEP_FLAGS_FILE).
# Case "requeue": a 1-task array (the whole sweep, to keep the test short) with a 1-minute time
# limit and more work than fits before Slurm's warning: the warning signal
# (--signal=B:USR1@WARN) makes the task stop and requeue itself, each rerun resumes, and the
# merge must wait for the last one and give the same table. Slurm checks time limits every 30 s,
# so with --time=1 and WARN=28 the signal comes 2 to 32 s after a run starts: the sweep is sized
# (from a timed 4-episode run) to need ~50 s, and each run gets at least 2 s of work.
# Both cases run at once on the node's 2 CPUs, next to the single-machine runs.
# Exit 77 (ctest: skipped), with the reason on stderr, where Slurm cannot start.
set -euo pipefail
tbe_sim=$(realpath "$1")
src=$(realpath "$2")
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# shellcheck source-path=SCRIPTDIR source=cluster.sh
source "$here/cluster.sh"

work=$(mktemp -d /tmp/tbe-slurm.XXXXXX)
failed=0  # 1 once the cluster is up: the logs are shown on failure
local_pids=()
finish() {
  local pid
  for pid in "${local_pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  cluster_stop
  if [ $failed -ne 0 ]; then
    echo "--- logs ($work) ---"
    tail -n 30 "$work"/*/slurm-*.out "$work"/cluster/slurmctld.log 2>/dev/null || true
  fi
  rm -rf "$work"
}
trap finish EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
fail() { echo "FAIL: $*"; exit 1; }
since() { echo "$(($(date +%s) - start)) s"; }
# tbe_sim in the background, so that a signal to this script runs its traps at once.
sim() {
  "$tbe_sim" "$@" &
  local_pids+=($!)
  wait $!
}

status=0
cluster_start "$work/cluster" || status=$?
[ $status -eq 0 ] || exit $status
failed=1
start=$(date +%s)
cd "$work"

small=(--particles 20 --candidates 4 --max-iterations 3)
array_flags="--seed 11 ${small[*]}"    # case array: 16 episodes, 4 per task
requeue_flags="--seed 12 ${small[*]}"  # case requeue: ~50 s of episodes
read -ra f <<<"$requeue_flags"
t0=$EPOCHREALTIME
sim experiment grasp --out calibrate --episodes 4 --threads 1 --quiet --no-plot "${f[@]}" \
  >calibrate.log 2>&1 || { cat calibrate.log; fail "tbe_sim experiment grasp"; }
per_episode=$(python3 -c "print(round(($EPOCHREALTIME - $t0) / 4, 3))")
requeue_episodes=$(python3 -c "import math; print(max(40, math.ceil(50 / $per_episode)))")
echo "case requeue: $requeue_episodes episodes (${per_episode} s each)"

submit() {  # NAME EPISODES TASKS TIME FLAGS [FLAGS_FILE]; prints "array_id merge_id"
  TBE_SIM=$tbe_sim OUT="$work/$1" EPISODES=$2 TASKS=$3 TIME=$4 WARN=28 SWEEP_FLAGS=$5 \
    SWEEP_FLAGS_FILE=${6:-} PARTITION=test "$src/tools/slurm/submit.sh"
}
ids=$(submit requeue "$requeue_episodes" 1 1 "$requeue_flags")
read -r requeue_array requeue_merge <<<"$ids"
array_out="array 100%j"
mkdir -p "$work/conf dir"
echo "sigma_yaw: 0.4" >"$work/conf dir/c.yaml"  # the default, so that the rows are unchanged
printf '%s\n' --config "$work/conf dir/c.yaml" >"$work/array.flags"
ids=$(submit "$array_out" 16 4 10 "$array_flags" "$work/array.flags")
read -r array_array array_merge <<<"$ids"
echo "submitted: arrays $array_array and $requeue_array, merges $array_merge and $requeue_merge"

# The same sweeps on this machine, while the cluster works.
read -ra f <<<"$array_flags"
sim experiment grasp --out single-array --episodes 16 --threads 1 --quiet --no-plot "${f[@]}" \
  --config "$work/conf dir/c.yaml" \
  >single-array.log 2>&1 || { cat single-array.log; fail "single run (array)"; }
read -ra f <<<"$requeue_flags"
sim experiment grasp --out single-requeue --episodes "$requeue_episodes" --threads 1 --quiet \
  --no-plot "${f[@]}" >single-requeue.log 2>&1 ||
  { cat single-requeue.log; fail "single run (requeue)"; }
echo "single runs done after $(since)"

# Wait for both merge jobs to leave the queue (MinJobAge keeps their records for scontrol).
job_field() { scontrol -o show job "$1" | tr ' ' '\n' | sed -n "s/^$2=//p" | head -n 1; }
while [ -n "$(squeue -h -j "$array_merge,$requeue_merge" -t PD,R,CF,CG,RQ,RS,S 2>/dev/null)" ]; do
  [ "$(date +%s)" -lt $((start + 300)) ] || { squeue; fail "the jobs did not finish within 300 s"; }
  restarts=$(job_field "${requeue_array}_1" Restarts)
  [ "${restarts:-0}" -le 5 ] || fail "task ${requeue_array}_1 requeued $restarts times"
  sleep 2
done
echo "jobs done after $(since)"
squeue -h -t all -o '%i %T %M' | sort

for job in "$array_merge" "$requeue_merge" "${array_array}_"{1,2,3,4} "${requeue_array}_1"; do
  state=$(job_field "$job" JobState)
  [ "$state" = COMPLETED ] || { scontrol show job "$job"; fail "job $job ended $state"; }
done
for k in 1 2 3 4; do
  [ "$(job_field "${array_array}_$k" Restarts)" = 0 ] || fail "task ${array_array}_$k was requeued"
  [ -s "$array_out/slurm-${array_array}_$k.out" ] || fail "no log of task $k in '$array_out'"
done
[ -s "$array_out/slurm-$array_merge-merge.out" ] || fail "no log of the merge in '$array_out'"

# The requeue happened, through the time limit; the task's output file tells the story.
log="requeue/slurm-${requeue_array}_1.out"
echo "--- $log"
grep -E '^(task|USR1|tbe_sim|slurmstepd)' "$log"
restarts=$(job_field "${requeue_array}_1" Restarts)
[ "$restarts" -ge 1 ] || fail "task ${requeue_array}_1 was not requeued (Restarts=0): it" \
  "finished before Slurm's warning; it was sized from a 4-episode run: was that one slowed down?"
grep -q "^USR1 at .*requeueing" "$log" || fail "no USR1 from the time limit in $log"
grep -q "run $((restarts + 1))," "$log" || fail "no run $((restarts + 1)) in $log"
[ "$(job_field "${requeue_array}_1" TimeLimit)" = 00:01:00 ] || fail "the task lost its time limit"

# The merged tables equal the single runs'; and the comparison does tell two sweeps apart.
cmp=(python3 "$src/tools/compare_sweeps.py")
"${cmp[@]}" "$array_out/merged" single-array ||
  fail "case array: merged differs from the single run"
"${cmp[@]}" requeue/merged single-requeue || fail "case requeue: merged differs from the single run"
if "${cmp[@]}" "$array_out/merged" single-requeue >/dev/null; then
  fail "compare_sweeps.py finds two different sweeps equal"
fi
echo "ok: both merged tables equal the single runs' ($(since))"
failed=0
