#!/bin/bash
# Builds the libFuzzer targets (preset `fuzz`: clang, ASan + UBSan) and runs each for SECONDS
# (default 60) of wall time on a scratch copy of its committed corpus, tests/fuzz/corpus/<target>/
# (plus the shipped tools/example_config.yaml and scenes/*_box.xml as seeds). The targets run side
# by side, each for the whole SECONDS, so the whole run takes SECONDS plus the build, however many
# targets there are.
#   bash tools/fuzz.sh [SECONDS] [TARGET...]  targets: config scene kernel_json episode_log sweep_dir
# (default: every target with a committed corpus, tests/fuzz/corpus/<target>/). episode_log: what
# `tbe_sim render` reads; sweep_dir: the sweep directories `experiment grasp --resume` and
# `experiment merge` read (tests/fuzz/fuzz_sweep_dir.cpp).
# Prints each target's executions. A finding (crash, sanitizer report, uncaught exception) is
# written to build/fuzz/findings/<target>/ and makes this script exit 1: copy it into
# tests/fuzz/regressions/<target>/, fix the cause, and the normal test run replays it for good.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for d in tests/fuzz/corpus/*/; do targets+=("$(basename "$d")"); done
fi
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "fuzz.sh: SECONDS must be a positive whole number" >&2
  exit 2
fi
if ! command -v clang++ >/dev/null; then
  echo "fuzz.sh: clang++ is needed (Debian: apt-get install clang)" >&2
  exit 2
fi
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz --target $(printf 'tbe_fuzz_%s ' "${targets[@]}") >/dev/null
status=0
run_one() {
  local t="$1" work="build/fuzz/work/$1" findings="build/fuzz/findings/$1"
  rm -rf "$work"
  mkdir -p "$work" "$findings"
  cp tests/fuzz/corpus/"$t"/* "$work"/
  case "$t" in
    config) cp tools/example_config.yaml "$work"/ ;;
    scene) cp scenes/panda_box.xml scenes/planar_box.xml "$work"/ ;;
  esac
  (cd build/fuzz && ASAN_OPTIONS=detect_leaks=1 ./tests/fuzz/tbe_fuzz_"$t" \
     -max_total_time="$seconds" -print_final_stats=1 -timeout=10 -rss_limit_mb=4096 \
     -artifact_prefix="findings/$t/" "work/$t") >"build/fuzz/$t.log" 2>&1
}
pids=()
for t in "${targets[@]}"; do
  run_one "$t" &
  pids+=($!)
done
for i in "${!targets[@]}"; do
  t="${targets[$i]}"
  log="build/fuzz/$t.log"
  if ! wait "${pids[$i]}"; then
    status=1
    echo "$t: FINDING, see $log and build/fuzz/findings/$t/"
  fi
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  echo "$t: $runs executions in $seconds s, corpus $(ls "build/fuzz/work/$t" | wc -l) inputs"
done
exit $status
