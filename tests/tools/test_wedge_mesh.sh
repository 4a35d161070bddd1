#!/usr/bin/env bash
# tools/make_wedge_mesh.py regenerates the shipped scenes/wedge.obj byte for byte, and another
# size gives another file (so the comparison can fail).
# Usage: test_wedge_mesh.sh PYTHON TOOL SHIPPED WORKDIR
set -euo pipefail
python=$1 tool=$2 shipped=$3 work=$4
rm -rf "$work"
mkdir -p "$work"
"$python" "$tool" --out "$work/wedge.obj"
cmp "$work/wedge.obj" "$shipped"
"$python" "$tool" --out "$work/taller.obj" --height 0.07
if cmp -s "$work/taller.obj" "$shipped"; then
  echo "a wedge of another height gave the shipped file" >&2
  exit 1
fi
# Bad sizes are refused.
if "$python" "$tool" --out "$work/bad.obj" --width 0 2>/dev/null; then
  echo "--width 0 was accepted" >&2
  exit 1
fi
echo "wedge mesh: regenerated identically"
