#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The render benchmark of issue 11 (`make bench-render`): VTK's CPU ray caster
# (vtkFixedPointVolumeRayCastMapper, ../shared/peers/vtk) and `kdskip render`
# with every skip mode, side by side in one run, on the rows of
# bench/render_study.py; writes the section between the render-study markers
# of docs/rendering.md, docs/images/render-study/ (chart, results.json/.csv).
#
# Installs what VTK needs (Debian packages) if any is missing, then runs
# bench/render_study.py under one Xvfb server (Debian's VTK 9.1 is a GLX build).
# Arguments go to render_study.py (`bench/render_study.sh --help`).
#
# Environment: BUILD (build folder with kdskip, default build), VTK_PEER (the
# peer renderer's folder, default ../shared/peers/vtk), KDSKIP_DATA_DIR
# (default ../shared/data); ROWS, MODES, DEFAULT_MODE, FRAMES, THREADS as the
# options of the same names (see --help).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
export VTK_PEER=${VTK_PEER:-../shared/peers/vtk}
PYTHON=/usr/bin/python3  # Debian's, where python3-vtk9 and python3-numpy live

fail() { echo "render_study: error: $*" >&2; exit 2; }

scripts/install-deps.sh python3-vtk9 python3-numpy libgl1-mesa-dri xauth xvfb bc ||
  fail "could not install VTK's packages (apt-get failed); VTK's renderer needs them"
[ -f "$VTK_PEER/vtk_render.py" ] || fail "$VTK_PEER/vtk_render.py is absent (set VTK_PEER)"
"$PYTHON" -c 'import numpy, vtk' 2>/dev/null ||
  fail "$PYTHON cannot import numpy and vtk: $("$PYTHON" -c 'import numpy, vtk' 2>&1 | tail -1)"
command -v xvfb-run >/dev/null || fail "xvfb-run is missing (package xvfb)"
[ -x "$BUILD/kdskip" ] || fail "$BUILD/kdskip is not built (make build)"

exec xvfb-run -a -s "-screen 0 1280x1024x24" "$PYTHON" bench/render_study.py --kdskip "$BUILD/kdskip" "$@"
