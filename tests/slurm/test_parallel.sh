#!/bin/bash
# tools/slurm without Slurm: parallel.sh (GNU parallel) and the sbatch scripts it runs, one case
# a ctest entry.
#   test_parallel.sh TBE_SIM SOURCE_DIR CASE
# Cases:
#   exit4       every episode raises an error (each shard exits 4, a finished shard): the sweep
#               still finishes and merges
#   names       OUT holding spaces, {}, {/}, {#}, {=perl=} and % is used as it is
#   flags-file  SWEEP_FLAGS_FILE passes an argument with spaces (a --config path)
#   merge-lock  a merge waits for $OUT/.merge.lock before it touches merged.new or merged, and
#               merges run at once all succeed
#   stop        USR1 (Slurm's warning) or TERM to sweep.sbatch stops tbe_sim within seconds,
#               in the middle of a long episode (a stub scontrol records the requeue)
# Exit 77 (ctest: skipped), with the reason on stderr, without GNU parallel or flock.
set -euo pipefail
tbe_sim=$(realpath "$1")
src=$(realpath "$2")
what=$3
slurm=$src/tools/slurm
for tool in parallel flock; do
  command -v "$tool" >/dev/null ||
    { echo "SKIP: no $tool (Debian: apt-get install parallel util-linux)" >&2; exit 77; }
done

work=$(mktemp -d /tmp/tbe-parallel.XXXXXX)
pids=()  # started here, stopped on exit
finish() {
  local pid
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  rm -rf "$work"
}
trap finish EXIT
fail() { echo "FAIL ($what): $*"; exit 1; }
small="--seed 5 --particles 10 --candidates 3 --max-iterations 3"
# parallel.sh OUT EPISODES TASKS [VAR=VALUE...]: its status (also in $status); its output in
# $work/parallel.log.
status=0
sweep() {
  local out=$1 episodes=$2 tasks=$3
  shift 3
  status=0
  env TBE_SIM="$tbe_sim" OUT="$out" EPISODES="$episodes" TASKS="$tasks" JOBS=2 \
    SWEEP_FLAGS="$small" "$@" bash "$slurm/parallel.sh" >"$work/parallel.log" 2>&1 || status=$?
  return $status
}
show() { tail -n 20 "$work/parallel.log"; }
# Waits up to $2 seconds for process $1 to end; false if it still runs.
ended_within() {
  local _
  for _ in $(seq $(($2 * 10))); do
    kill -0 "$1" 2>/dev/null || return 0
    sleep 0.1
  done
  return 1
}

case "$what" in
exit4)
  # The default scene with room for 4 contacts: every episode's truth world overflows.
  mkdir -p "$work/scene"
  sed 's/nconmax="50"/nconmax="4"/' "$src/scenes/panda_box.xml" >"$work/scene/small.xml"
  cp "$src/scenes/panda.xml" "$work/scene/"
  sweep "$work/out" 2 2 SWEEP_FLAGS="$small --scene $work/scene/small.xml --config \
$src/tools/scenarios/truth_at_mode_centre.yaml" || { show; fail "parallel.sh exited $status"; }
  csv="$work/out/merged/grasp.csv"
  [ -f "$csv" ] || { show; fail "no merged table"; }
  [ "$(wc -l <"$csv")" -eq 5 ] || fail "not 4 rows in $csv"
  grep -q "contact buffer full" "$csv" || fail "no errored row in $csv"
  ;;
names)
  out="$work/out {} {/} {#} {=\$_=qq(elsewhere)=} 100% it's"
  sweep "$out" 2 2 || { show; fail "parallel.sh exited $status"; }
  [ -f "$out/merged/grasp.csv" ] || { show; fail "no merged table in $out"; }
  for k in 1 2; do [ -f "$out/shard-$k/grasp.csv" ] || fail "no shard $k in $out"; done
  [ "$(find "$work" -mindepth 1 -maxdepth 1 | wc -l)" -eq 2 ] ||  # out and parallel.log
    { find "$work" -maxdepth 1; fail "parallel.sh wrote outside OUT"; }
  ;;
flags-file)
  mkdir -p "$work/my configs"
  echo "sigma_yaw: 0.3" >"$work/my configs/c.yaml"
  printf '%s\n' --config "$work/my configs/c.yaml" >"$work/flags"
  sweep "$work/out" 2 2 SWEEP_FLAGS_FILE="$work/flags" || { show; fail "parallel.sh exited $status"; }
  python3 - "$work/out/merged/summary.json" "$work/my configs/c.yaml" <<'EOF' ||
import json, sys
c = json.load(open(sys.argv[1]))["provenance"]["config"]
sys.exit(0 if c["path"] == sys.argv[2] and c["content"] == "sigma_yaw: 0.3\n" else 1)
EOF
    fail "the merged sweep did not run with --config '$work/my configs/c.yaml'"
  # A flags file that is not a regular file is refused before anything runs.
  mkfifo "$work/fifo"
  if sweep "$work/out2" 2 2 SWEEP_FLAGS_FILE="$work/fifo"; then fail "a FIFO as flags file"; fi
  grep -q "SWEEP_FLAGS_FILE=.*no such regular file" "$work/parallel.log" || { show; fail "msg"; }
  ;;
merge-lock)
  out="$work/out"
  sweep "$out" 2 2 || { show; fail "parallel.sh exited $status"; }
  touch "$out/merged/earlier"  # marks the merge there now
  merge=(env TBE_SIM="$tbe_sim" OUT="$out" TASKS=2 bash "$slurm/merge.sbatch")
  # Held by another merge for 3 s: this one waits, touching neither merged.new nor merged.
  flock "$out/.merge.lock" sleep 3 &
  pids+=($!)
  for _ in $(seq 50); do flock -n "$out/.merge.lock" true || break; sleep 0.1; done
  "${merge[@]}" >"$work/merge.log" 2>&1 &
  merge_pid=$!
  pids+=("$merge_pid")
  sleep 1.5
  [ -e "$out/merged/earlier" ] || fail "merged was replaced while another merge held the lock"
  [ ! -e "$out/merged.new" ] || fail "merged.new was touched while another merge held the lock"
  wait "$merge_pid" || { cat "$work/merge.log"; fail "the waiting merge failed"; }
  [ ! -e "$out/merged/earlier" ] || fail "the waiting merge did not replace merged"
  # Three at once: each succeeds, and merged is whole.
  merge_pids=()
  for k in 1 2 3; do
    "${merge[@]}" >"$work/merge$k.log" 2>&1 &
    merge_pids+=($!)
    pids+=($!)
  done
  for k in 1 2 3; do
    wait "${merge_pids[$((k - 1))]}" || { cat "$work/merge$k.log"; fail "merge $k of 3 failed"; }
  done
  [ -f "$out/merged/summary.json" ] || fail "merged not whole"
  [ ! -e "$out/merged.new" ] || fail "merged.new left behind"
  ;;
stop)
  # One episode of up to 1000 iterations that does not localise: over a minute to its end.
  long="--method uninformed --particles 20 --candidates 4 --max-iterations 1000 \
--set grasp_threshold=1 --set alpha_fp=0.499 --set contact_threshold=100 --set resample=false"
  mkdir -p "$work/bin"
  printf '#!/bin/sh\necho "$@" >>"%s/scontrol.log"\n' "$work" >"$work/bin/scontrol"
  chmod +x "$work/bin/scontrol"
  # shellcheck source=/dev/null
  source "$slurm/flags.sh"
  SWEEP_FLAGS=$long sweep_argv
  for sig in USR1 TERM; do
    out="$work/$sig"
    env TBE_SIM="$tbe_sim" OUT="$out" EPISODES=1 TASKS=1 TBE_TASK=1 SLURM_JOB_ID=42 \
      SWEEP_ARGV="$SWEEP_ARGV" PATH="$work/bin:$PATH" bash "$slurm/sweep.sbatch" \
      >"$work/$sig.log" 2>&1 &
    task=$!
    pids+=("$task")
    for _ in $(seq 300); do [ -e "$out/shard-1/sweep.json" ] && break; sleep 0.1; done
    sleep 0.5
    sim=$(ps -o pid= --ppid "$task" | tr -d ' ' || true)
    [ -n "$sim" ] || { cat "$work/$sig.log"; fail "no tbe_sim under sweep.sbatch"; }
    pids+=("$sim")
    kill -"$sig" "$task"
    ended_within "$task" 15 || fail "sweep.sbatch still runs 15 s after $sig"
    status=0
    wait "$task" || status=$?
    ended_within "$sim" 2 || fail "tbe_sim still runs after sweep.sbatch ended ($sig)"
    grep -q "interrupted by SIGTERM: 0 of 1 episode runs" "$work/$sig.log" ||
      { cat "$work/$sig.log"; fail "tbe_sim did not stop in its episode ($sig)"; }
    case $sig in
    USR1)
      [ $status -eq 0 ] || fail "USR1: sweep.sbatch exited $status"
      grep -qx "requeue 42" "$work/scontrol.log" || fail "USR1: no scontrol requeue 42"
      ;;
    TERM) [ $status -eq 143 ] || fail "TERM: sweep.sbatch exited $status" ;;
    esac
  done
  ;;
*)
  fail "no case $what"
  ;;
esac
echo "ok: $what"
