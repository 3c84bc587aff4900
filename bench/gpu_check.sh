#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The GPU check of the GL ray caster (--device gl), for a machine with a GPU
# (e.g. 16 cores and an NVIDIA H100): builds kdskip with the GL path, runs
# the GL equality tests (GL against the CPU on every image-equality case),
# then times 1024x1024 frames of the aneurism, the bonsai and a 1024^3
# resampling of the bonsai for each skip mode, and prints a table. At most
# ~5 minutes: each step has its time limit, and what does not fit is
# reported as skipped.
#
#   bench/gpu_check.sh                 # the real check (GPU; refuses llvmpipe)
#   bench/gpu_check.sh --quick         # small sizes, llvmpipe allowed (CI, here)
#
# Options: --quick, --build DIR (default build-gpu), --jobs N (default: all
# cores), --data DIR (default ../shared/data or $KDSKIP_DATA_DIR), --tmp DIR
# (where the resampled volume goes; default a fresh folder in $TMPDIR).
# If the GPU's driver offers no EGL (NVIDIA's libEGL_nvidia is a separate
# package on some systems), the script says so and exits 0.
set -euo pipefail

quick=0
build=build-gpu
jobs=$(nproc)
data=${KDSKIP_DATA_DIR:-../shared/data}
tmp=""
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) quick=1 ;;
    --build) build=$2; shift ;;
    --jobs) jobs=$2; shift ;;
    --data) data=$2; shift ;;
    --tmp) tmp=$2; shift ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "gpu_check: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done
cd "$(dirname "$0")/.."
start=$(date +%s)
elapsed() { echo $(( $(date +%s) - start )); }

if [ "$quick" = 1 ]; then
  size=256x256; big=320; repeat=2; budget=600
else
  size=1024x1024; big=1024; repeat=3; budget=300
fi

echo "== gpu_check: build ($build, -j$jobs)"
if ! cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DKDSKIP_GL=ON >"$build.configure.log" 2>&1; then
  tail -5 "$build.configure.log"
  echo "gpu_check: configuring failed (build dependencies missing? scripts/install-deps.sh lists them; the GL path needs libepoxy-dev and libegl-dev)"
  exit 1
fi
rm -f "$build.configure.log"
cmake --build "$build" -j"$jobs" --target kdskip_cli kdskip_gl_tests >/dev/null
kdskip="$build/kdskip"

echo "== gpu_check: EGL devices ($(elapsed) s)"
if ! devices=$("$kdskip" info --devices 2>&1); then
  echo "$devices"
  echo "gpu_check: this machine's driver offers no usable EGL (no OpenGL 4.3 context without a window): nothing to check"
  exit 0
fi
echo "$devices"
renderer=$("$kdskip" info --devices --json | python3 -c '
import json, sys
d = [x for x in json.load(sys.stdin)["displays"] if x["renderer"]]
print(d[0]["renderer"] if d else "")')
if [ -z "$renderer" ]; then
  echo "gpu_check: no EGL display offers OpenGL 4.3 here (for NVIDIA: install its EGL library, libnvidia-egl / libEGL_nvidia.so.0): nothing to check"
  exit 0
fi
software=0
case "$renderer" in *llvmpipe*|*softpipe*|*SWR*) software=1 ;; esac
if [ "$software" = 1 ] && [ "$quick" = 0 ]; then
  if command -v nvidia-smi >/dev/null 2>&1; then
    echo "gpu_check: the NVIDIA driver is there, but its EGL is not (only Mesa's $renderer): install the driver's EGL library (libEGL_nvidia.so.0); nothing to check"
  else
    echo "gpu_check: no GPU behind EGL, only $renderer: run with --quick to check on it; nothing to check"
  fi
  exit 0
fi
echo "renderer: $renderer"

echo "== gpu_check: GL equality tests ($(elapsed) s)"
quick_env=()
[ "$quick" = 1 ] && quick_env=(KDSKIP_TEST_QUICK=1)
env "${quick_env[@]}" KDSKIP_DATA_DIR="$data" timeout 150 "$build/tests/kdskip_gl_tests" --gtest_brief=1 || {
  rc=$?
  [ "$rc" = 124 ] && echo "gpu_check: the GL tests ran past 150 s" || echo "gpu_check: GL tests FAILED"
  exit 1
}

volumes=()
for f in aneurism_256x256x256_uint8.raw:aneurism bonsai_hazeremoved_256x256x256_uint8.raw:bonsai; do
  file=${f%%:*}
  if [ -f "$data/$file" ]; then volumes+=("$data/$file:docs/tf/${f##*:}.json:${f##*:}"); else echo "gpu_check: no $data/$file, skipped"; fi
done
if [ -f "$data/bonsai_hazeremoved_256x256x256_uint8.raw" ]; then
  if [ -z "$tmp" ]; then
    tmp=$(mktemp -d)
    trap 'rm -rf "$tmp"' EXIT
  fi
  resampled="$tmp/bonsai_${big}x${big}x${big}_uint8.raw"
  echo "== gpu_check: resample the bonsai to ${big}^3 ($(elapsed) s)"
  [ -f "$resampled" ] || "$kdskip" resample "$data/bonsai_hazeremoved_256x256x256_uint8.raw" "$resampled" --dims "$big,$big,$big" >/dev/null
  volumes+=("$resampled:docs/tf/bonsai.json:bonsai ${big}^3")
fi

echo "== gpu_check: frames ($size, median of $repeat; $(elapsed) s)"
results=$(mktemp)
for entry in "${volumes[@]}"; do
  IFS=: read -r vol tf name <<<"$entry"
  for skip in none kdtree grid hybrid; do
    left=$(( budget - $(elapsed) ))
    if [ "$left" -lt 10 ]; then
      printf '%s\t%s\tskipped (time)\n' "$name" "$skip" >>"$results"
      continue
    fi
    png="$(mktemp -u).png"
    if json=$(timeout "$left" "$kdskip" render "$vol" --tf "$tf" --size "$size" --device gl --skip "$skip" \
                --repeat "$repeat" --json --out "$png" 2>/dev/null); then
      python3 - "$json" "$name" "$skip" >>"$results" <<'PY'
import json, sys
j = json.loads(sys.argv[1])
print("\t".join([sys.argv[2], sys.argv[3], "%.2f" % j["gpu_frame_ms"], "%.2f" % j["dispatch_ms"], "%.2f" % j["frame_ms"],
                 "%.2f" % (j["samples"] / 1e6), "%.1f" % j["volume_upload_ms"], "%.1f" % j["tf_upload_ms"],
                 "%.1f" % j["build_ms"]]))
PY
    else
      printf '%s\t%s\tfailed or ran out of time\n' "$name" "$skip" >>"$results"
    fi
    rm -f "$png"
  done
done

echo
echo "GL ray caster on: $renderer"
echo "frames $size, median of $repeat. GPU ms: GL_TIME_ELAPSED of the dispatch (llvmpipe reports ~0);"
echo "dispatch ms: wall clock from the dispatch to glFinish; render ms: the whole render() call (uniforms, read-back)"
echo
echo "| volume | skip | GPU ms | dispatch ms | render ms | samples (M) | volume upload ms | TF upload ms | TF build+upload ms (wall) |"
echo "|---|---|---:|---:|---:|---:|---:|---:|---:|"
while IFS=$'\t' read -r -a row; do
  printf '| %s |\n' "$(IFS='|'; echo "${row[*]}" | sed 's/|/ | /g')"
done <"$results"
rm -f "$results"
echo
echo "gpu_check: done in $(elapsed) s"
