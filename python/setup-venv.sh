#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Creates the virtual environment the Python tests run in (`make test-python`)
# if it is missing, as on a fresh CI machine, with numpy and pytest in it, the
# test helpers (the programs whose files the format tests read: tifffile,
# nibabel, SimpleITK, pydicom, h5py, zarr, ome-zarr; scipy and scikit-image,
# whose connected components are the label tests' volumes) and pyproject.toml's
# build requirements (scikit-build-core, nanobind), so that
# `pip install --no-build-isolation .` builds without downloading them again.
# Usage: python/setup-venv.sh PYTHON VENV
set -euo pipefail
python=${1:-python3}
venv=${2:-.venv-py}

apt_install() {  # Debian's python3 needs these for venv and for building extensions
  command -v apt-get >/dev/null || return 1
  echo "kdskip: installing $*" >&2
  local sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

if [ ! -x "$venv/bin/python" ]; then
  if ! "$python" -m venv "$venv" >/dev/null 2>&1; then
    rm -rf "$venv"
    apt_install python3-venv python3-dev
    "$python" -m venv "$venv"
  fi
fi
# The extension module needs Python.h.
if ! "$venv/bin/python" -c 'import os, sys, sysconfig
sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))'; then
  apt_install python3-dev
fi
# The build requirements as pyproject.toml's [build-system] lists them (one list).
build_requires=$("$venv/bin/python" -c '
import re, sys
section = open(sys.argv[1]).read().split("[build-system]", 1)[1]
print(" ".join(re.findall("\"([^\"]+)\"", re.search(r"requires\s*=\s*\[([^\]]*)\]", section).group(1))))
' "$(dirname "$0")/../pyproject.toml")
# Only when something is missing: a complete environment works offline.
if ! "$venv/bin/python" -c 'import numpy, pytest, tifffile, nibabel, SimpleITK, pydicom, h5py, zarr, ome_zarr, scipy, skimage, scikit_build_core, nanobind' 2>/dev/null; then
  # shellcheck disable=SC2086  # one word per requirement
  "$venv/bin/python" -m pip install -q --disable-pip-version-check numpy pytest tifffile nibabel SimpleITK pydicom h5py zarr ome-zarr scipy scikit-image $build_requires
fi
