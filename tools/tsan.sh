#!/bin/bash
# ThreadSanitizer run of the test suite with a ThreadSanitizer build of oneTBB.
#
# Debian's libtbb is not built with ThreadSanitizer, so every task hand-off inside it (the task
# objects, the ranges, the body copies) looks like a race to it: its reports say nothing about
# tbe. This script fetches the very oneTBB release Debian ships (the orig tarball of the
# installed libtbb-dev from deb.debian.org, checked against the archive's own SHA-256), builds it
# with -fsanitize=thread into build/tbb-tsan (once; about 3 min on 2 cores), configures the
# `tsan` preset against it and runs the tests (by default the rollout, filter and planner ones,
# where the threads are; pass a ctest -R regex to choose, or "." for all).
#   bash tools/tsan.sh ['ctest regex']
# Exit status: that of ctest; any ThreadSanitizer report fails its test (halt_on_error=1).
set -euo pipefail
cd "$(dirname "$0")/.."
regex="${1:-^engine/(rollout|panda rollouts|touch_window|particle filter|lazy|planning|the chosen|a steady)}"
root="$PWD"
tbb="$root/build/tbb-tsan"
version="$(dpkg-query -W -f='${Version}' libtbb-dev 2>/dev/null || true)"
upstream="${version%%-*}"
if [ -z "$upstream" ]; then
  echo "tsan.sh: libtbb-dev is not installed (bash tools/install-deps.sh)" >&2
  exit 2
fi
if [ ! -f "$tbb/install/lib/cmake/TBB/TBBConfig.cmake" ]; then
  for tool in curl xz; do
    if ! command -v "$tool" >/dev/null; then
      echo "tsan.sh: $tool is needed to fetch oneTBB (Debian: apt-get install curl xz-utils)" >&2
      exit 2
    fi
  done
  mkdir -p "$tbb"
  tarball="onetbb_${upstream}.orig.tar.xz"
  if [ ! -f "$tbb/$tarball" ]; then
    # The checksum from the archive's signed-by-release source index.
    curl -sSf -o "$tbb/Sources.xz" http://deb.debian.org/debian/dists/bookworm/main/source/Sources.xz
    sum="$(xz -dc "$tbb/Sources.xz" |
           awk -v f="$tarball" '/^Package: onetbb$/{p=1} p&&/^Checksums-Sha256:/{c=1;next}
                                c&&/^ /{if($3==f&&!done){print $1;done=1}} c&&!/^ /{c=0}')"
    curl -sSf -o "$tbb/$tarball.part" "http://deb.debian.org/debian/pool/main/o/onetbb/$tarball"
    if [ -z "$sum" ] || ! echo "$sum  $tbb/$tarball.part" | sha256sum -c --quiet -; then
      echo "tsan.sh: $tarball does not match the Debian archive's checksum" >&2
      exit 1
    fi
    mv "$tbb/$tarball.part" "$tbb/$tarball"
  fi
  rm -rf "$tbb/src" "$tbb/build"
  mkdir -p "$tbb/src"
  tar -xf "$tbb/$tarball" -C "$tbb/src" --strip-components=1
  cmake -S "$tbb/src" -B "$tbb/build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DTBB_TEST=OFF -DTBB_EXAMPLES=OFF -DTBB_STRICT=OFF -DTBB_SANITIZE=thread \
    -DCMAKE_INSTALL_PREFIX="$tbb/install" >/dev/null
  cmake --build "$tbb/build" >/dev/null
  cmake --install "$tbb/build" >/dev/null
fi
cmake --preset tsan -DTBB_DIR="$tbb/install/lib/cmake/TBB" >/dev/null
cmake --build --preset tsan
export LD_LIBRARY_PATH="$tbb/install/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 ${TSAN_OPTIONS:-}"
ctest --preset tsan -R "$regex"
