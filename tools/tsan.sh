#!/bin/bash
# ThreadSanitizer run of the test suite with a ThreadSanitizer build of oneTBB.
#
# Debian's libtbb is not built with ThreadSanitizer, so every task hand-off inside it (the task
# objects, the ranges, the body copies) looks like a race to it: its reports say nothing about
# tbe. This script fetches the very oneTBB release Debian ships: the source package of the
# installed libtbb-dev (`onetbb`, at the same version), through `apt-get source` from the
# archive this machine's apt is already configured with. It derives deb-src entries from the
# `deb` entries of the release's suites (one-line sources.list files and deb822 .sources files
# alike) into a private apt configuration under build/tbb-tsan/apt (its own source lists, index
# lists and cache; the system's apt state is left as it is), runs `apt-get update` on that and
# downloads the package; apt checks every file against the archive's signed Release file. The
# upstream (orig) tarball is then built, without Debian's patches, with -fsanitize=thread into
# build/tbb-tsan (once; about 3 min on 2 cores); the script then configures the `tsan` preset
# against it and runs the tests (by default the rollout, filter and planner ones, where the
# threads are; pass a ctest -R regex to choose, or "." for all).
#   bash tools/tsan.sh ['ctest regex']
# Exit status: that of ctest; any ThreadSanitizer report fails its test (halt_on_error=1).
set -euo pipefail
cd "$(dirname "$0")/.."
regex="${1:-^engine/(rollout|panda rollouts|touch_window|particle filter|lazy|planning|the chosen|a steady)}"
root="$PWD"
tbb="$root/build/tbb-tsan"
# The source package libtbb-dev was built from and its version (without a binNMU suffix).
srcpkg="$(dpkg-query -W -f='${source:Package}' libtbb-dev 2>/dev/null || true)"
version="$(dpkg-query -W -f='${source:Version}' libtbb-dev 2>/dev/null || true)"
upstream="${version#*:}"
upstream="${upstream%-*}"
if [ -z "$srcpkg" ] || [ -z "$upstream" ]; then
  echo "tsan.sh: libtbb-dev is not installed (bash tools/install-deps.sh)" >&2
  exit 2
fi

# Downloads $srcpkg=$version (.dsc, orig and debian tarballs) into $tbb with apt, through a
# private configuration in $tbb/apt whose only sources are deb-src twins of the machine's `deb`
# entries for this release's suites (codename and codename-*: updates, security, backports).
# The system's configuration is read as it is (proxies, Acquire options, trusted keys) but
# its lists, cache and update hooks are not used.
fetch_source() {
  local apt="$tbb/apt" codename sl="" sp="" f
  codename="$(sed -n 's/^VERSION_CODENAME=//p' /etc/os-release 2>/dev/null | tr -d '"' || true)"
  if [ -z "$codename" ]; then
    echo "tsan.sh: no VERSION_CODENAME in /etc/os-release, so no deb-src entry can be derived" >&2
    exit 1
  fi
  eval "$(apt-config shell sl Dir::Etc::sourcelist/f sp Dir::Etc::sourceparts/d)"
  rm -rf "$apt"
  mkdir -p "$apt/sources.list.d" "$apt/lists/partial" "$apt/cache/archives/partial" "$apt/download"
  # One-line format: "deb [options] URI suite component..." becomes "deb-src [options] URI ...".
  for f in "$sl" "${sp%/}"/*.list; do
    [ -f "$f" ] || continue
    awk -v cn="$codename" '
      { sub(/#.*/, "") }
      $1 != "deb" { next }
      { i = 2; opts = ""
        if ($2 ~ /^\[/) {
          for (; i <= NF; i++) { opts = opts (opts == "" ? "" : " ") $i; if ($i ~ /\]$/) { i++; break } }
        }
        uri = $i; suite = $(i + 1)
        if (uri == "" || (suite != cn && index(suite, cn "-") != 1)) next
        line = "deb-src" (opts == "" ? "" : " " opts) " " uri " " suite
        for (j = i + 2; j <= NF; j++) line = line " " $j
        print line }' "$f" >>"$apt/sources.list"
  done
  # deb822 format: each enabled stanza whose Types has "deb" is copied with Types: deb-src and
  # its Suites cut down to this release's; the other fields (URIs, Components, Signed-By...) stay.
  for f in "${sp%/}"/*.sources; do
    [ -f "$f" ] || continue
    awk -v cn="$codename" '
      BEGIN { RS = ""; FS = "\n" }
      { n = 0; split("", key); split("", raw); split("", val)
        for (l = 1; l <= NF; l++) {
          line = $l
          if (line ~ /^#/) continue
          if (line ~ /^[ \t]/) { if (n > 0) { raw[n] = raw[n] "\n" line; val[n] = val[n] " " line }; continue }
          c = index(line, ":"); if (c == 0) continue
          n++; key[n] = tolower(substr(line, 1, c - 1)); raw[n] = line; val[n] = substr(line, c + 1)
        }
        types = ""; suites = ""; enabled = ""
        for (k = 1; k <= n; k++) {
          if (key[k] == "types") types = val[k]
          else if (key[k] == "suites") suites = val[k]
          else if (key[k] == "enabled") enabled = tolower(val[k])
        }
        gsub(/[ \t]/, "", enabled)
        if (enabled == "no" || enabled == "false" || (" " types " ") !~ /[ \t]deb[ \t]/) next
        m = split(suites, s, /[ \t]+/); keep = ""
        for (j = 1; j <= m; j++) if (s[j] == cn || index(s[j], cn "-") == 1) keep = keep " " s[j]
        if (keep == "") next
        if (out++) print ""
        print "Types: deb-src"; print "Suites:" keep
        for (k = 1; k <= n; k++) if (key[k] != "types" && key[k] != "suites") print raw[k] }' \
      "$f" >"$apt/sources.list.d/${f##*/}"
    [ -s "$apt/sources.list.d/${f##*/}" ] || rm -f "$apt/sources.list.d/${f##*/}"
  done
  if ! grep -qs '^deb-src \|^Types: deb-src$' "$apt/sources.list" "$apt/sources.list.d/"*.sources; then
    echo "tsan.sh: no deb-src entry for $codename can be derived from the apt sources in $sl and $sp" >&2
    exit 1
  fi
  cat >"$apt/apt.conf" <<CONF
#clear APT::Update::Pre-Invoke;
#clear APT::Update::Post-Invoke;
#clear APT::Update::Post-Invoke-Success;
Dir::Etc::SourceList "$apt/sources.list";
Dir::Etc::SourceParts "$apt/sources.list.d";
Dir::State::Lists "$apt/lists";
Dir::Cache "$apt/cache";
CONF
  # A failed update of some other source is no matter as long as the package can be found.
  apt-get -c "$apt/apt.conf" -q update >"$apt/apt.log" 2>&1 || true
  if ! (cd "$apt/download" &&
        apt-get -c "$apt/apt.conf" -q source --download-only "$srcpkg=$version") >>"$apt/apt.log" 2>&1; then
    echo "tsan.sh: apt could not download source package $srcpkg=$version (see $apt/apt.log)" >&2
    exit 1
  fi
  mv "$apt/download/"* "$tbb/"
  rm -rf "$apt/lists" "$apt/cache" "$apt/download"
}

if [ ! -f "$tbb/install/lib/cmake/TBB/TBBConfig.cmake" ]; then
  if ! command -v apt-get >/dev/null; then
    echo "tsan.sh: apt-get is needed to fetch oneTBB's Debian source package" >&2
    exit 2
  fi
  if ! command -v xz >/dev/null; then
    echo "tsan.sh: xz is needed to unpack oneTBB (Debian: apt-get install xz-utils)" >&2
    exit 2
  fi
  mkdir -p "$tbb"
  tarball="$(find "$tbb" -maxdepth 1 -name "${srcpkg}_${upstream}.orig.tar.*" -print -quit)"
  if [ -z "$tarball" ]; then
    fetch_source
    tarball="$(find "$tbb" -maxdepth 1 -name "${srcpkg}_${upstream}.orig.tar.*" -print -quit)"
    if [ -z "$tarball" ]; then
      echo "tsan.sh: apt fetched $srcpkg=$version but no ${srcpkg}_${upstream}.orig.tar.* came with it" >&2
      exit 1
    fi
  fi
  rm -rf "$tbb/src" "$tbb/build"
  mkdir -p "$tbb/src"
  tar -xf "$tarball" -C "$tbb/src" --strip-components=1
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
