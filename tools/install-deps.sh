#!/usr/bin/env bash
# Installs, with apt, whatever of tbe's Debian 12 build dependencies is missing. Uses sudo when
# not run as root. Does nothing (and needs no network) when everything is already there.
# libosmesa6-dev and liblodepng-dev are optional (tbe_sim render is built only with them), ffmpeg
# is optional at run time (tbe_sim render --video).
set -euo pipefail
packages=(cmake ninja-build g++ pkg-config
  libmujoco-dev libqhull-dev libeigen3-dev libtbb-dev libxsimd-dev
  libbenchmark-dev doctest-dev libcli11-dev libyaml-cpp-dev nlohmann-json3-dev libfmt-dev libssl-dev
  python3-matplotlib python3-numpy valgrind clang libclang-rt-14-dev
  pybind11-dev python3-pybind11 python3-dev python3-pytest
  libosmesa6-dev liblodepng-dev ffmpeg
  slurm-wlm munge parallel)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "install-deps: installing ${missing[*]}" >&2
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
