#!/bin/bash
# Stages `cmake --install` of the build in BUILD into WORK/prefix, builds examples/embed against
# it as a separate project (find_package(tbe)), and runs it on the installed default scene.
#   test_embed.sh BUILD SOURCE WORK
set -euo pipefail
build="$1" src="$2" work="$3"
rm -rf "$work"
cmake --install "$build" --prefix "$work/prefix" >"$work.install.log" 2>&1 ||
  { cat "$work.install.log"; exit 1; }
for f in include/tbe/engine/planner.hpp include/tbe/kernels/likelihood.hpp \
         lib/cmake/tbe/tbeConfig.cmake share/tbe/scenes/panda_box.xml bin/tbe_sim; do
  [ -e "$work/prefix/$f" ] || { echo "not installed: $f"; exit 1; }
done
cmake -S "$src/examples/embed" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >"$work/configure.log" 2>&1 ||
  { cat "$work/configure.log"; exit 1; }
cmake --build "$work/build" >"$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
out=$("$work/build/plan_once" "$work/prefix/share/tbe/scenes/panda_box.xml")
echo "$out"
grep -q "^chosen candidate" <<<"$out"
