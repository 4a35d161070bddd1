#!/bin/bash
# Stages `cmake --install` of the build in BUILD into WORK/prefix, builds examples/embed against
# it as a separate project (find_package(tbe)), and runs it on the installed default scene.
#   test_embed.sh BUILD SOURCE WORK
set -euo pipefail
build="$1" src="$2" work="$3"
rm -rf "$work"
cmake --install "$build" --prefix "$work/prefix" >"$work.install.log" 2>&1 ||
  { cat "$work.install.log"; exit 1; }
for f in include/tbe/engine/planning/planner.hpp include/tbe/engine/core/belief.hpp \
         include/tbe/kernels/likelihood.hpp lib/libtbe_engine.a lib/cmake/tbe/tbeConfig.cmake \
         share/tbe/scenes/panda_box.xml bin/tbe_sim; do
  [ -e "$work/prefix/$f" ] || { echo "not installed: $f"; exit 1; }
done
# The installed engine is what a host planner needs: no experiment code, no experiment headers.
[ ! -e "$work/prefix/include/tbe/experiments" ] || { echo "experiment headers installed"; exit 1; }
nm -C "$work/prefix/lib/libtbe_engine.a" >"$work/engine.symbols"
pattern='run_filter_ablation|run_entropy_validation|run_simulated_episode|run_grasp_episode'
pattern+='|grasp_tables|simulate_grasp_trial|random_true_pose'
# The simulated robot (its truth model, sensors and fault injection) is tbe::simulation's.
pattern+='|SimulatedPanda|simulated_knobs|load_simulated_config|FaultConfig|SensorConfig'
experiments=$(grep -E " [TW] .*tbe::($pattern)\b" "$work/engine.symbols" || true)
[ -z "$experiments" ] || { echo "libtbe_engine.a holds experiment code:"; echo "$experiments"; exit 1; }
grep -q ' T tbe::Planner::plan' "$work/engine.symbols" ||
  { echo "libtbe_engine.a holds no planner: the symbol check above checks nothing"; exit 1; }
cmake -S "$src/examples/embed" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >"$work/configure.log" 2>&1 ||
  { cat "$work/configure.log"; exit 1; }
cmake --build "$work/build" >"$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
out=$("$work/build/plan_once" "$work/prefix/share/tbe/scenes/panda_box.xml")
echo "$out"
grep -q "^chosen candidate" <<<"$out"
