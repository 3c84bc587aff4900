#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs the Debian packages kdskip builds with, if any is missing; or, given
# package names, those (bench/render_study.sh installs VTK's this way).
set -euo pipefail
packages=(cmake make ninja-build ccache g++ zlib1g-dev libpng-dev nlohmann-json3-dev libcli11-dev libgtest-dev libbenchmark-dev libstb-dev libhwy-dev
          libtiff-dev libexpat1-dev
          libgdcm-dev libhdf5-dev libblosc-dev libzstd-dev  # DICOM, HDF5, Zarr's codecs
          libepoxy-dev libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri  # --device gl; Mesa's llvmpipe for its tests
          libglfw3-dev libimgui-dev xvfb xauth libglx-mesa0  # kdskip view and its tests (under Xvfb)
          libopenmpi-dev openmpi-bin  # kdskip-mpi (apps/mpi/, docs/distributed.md)
          clang libclang-rt-14-dev)  # the last two: make fuzz (libFuzzer)
[ $# -eq 0 ] || packages=("$@")
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "kdskip: installing ${missing[*]}" >&2
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
