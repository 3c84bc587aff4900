#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The viewer's scripted TF drag (the session of tests/test_viewer.cpp), timed:
# 50 TF edits on aneurism under Xvfb, played twice. First with every frame
# waiting for its image (each edit rebuilt): the median rebuild and frame
# times from the per-frame log, the waits beyond rebuild + render, and for
# comparison `kdskip build --alternate` (rebuilds that each follow a TF
# change) of the same tree right after. Then as the window runs
# ("wait_for_images": false): the UI's frame times, which never include a
# rebuild or a render.
#   bench/viewer_drag.sh [BUILD_DIR] [DATA_DIR]
set -euo pipefail
build=${1:-build}
data=${2:-${KDSKIP_DATA_DIR:-../shared/data}}
here=$(cd "$(dirname "$0")/.." && pwd)
vol=$data/aneurism_256x256x256_uint8.raw
[ -f "$vol" ] || { echo "viewer_drag.sh: $vol is absent (set KDSKIP_DATA_DIR)" >&2; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/drag.json" <<'JSON'
{"actions": [
  {"do": "wait", "frames": 2},
  {"do": "drag_point", "point": 0, "to": [95, 0], "frames": 50},
  {"do": "wait", "frames": 1}]}
JSON
sed 's/^{"actions"/{"wait_for_images": false, "actions"/' "$tmp/drag.json" > "$tmp/free.json"
for run in drag free; do
  xvfb-run -a -s '-screen 0 1600x1200x24' "$build/kdskip" view "$vol" --tf "$here/docs/tf/aneurism.json" \
      --camera 30,20,3.5 --size 512x512 --threads "${THREADS:-2}" --script "$tmp/$run.json" --log "$tmp/$run.jsonl"
done
"$build/kdskip" build "$vol" --tf "$here/docs/tf/aneurism.json" --mode cell --dl 4 --leaf-div 1000 --gain-div 20 \
    --alternate 60:255 --repeat 50 --threads "${THREADS:-2}" --json > "$tmp/build.json"
python3 - "$tmp/drag.jsonl" "$tmp/build.json" "$tmp/free.jsonl" <<'PY'
import json, statistics, sys
frames = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
free = [json.loads(l) for l in open(sys.argv[3]) if l.strip()]
drag = [f for f in frames if f["action"] == "drag_point"]
rebuild = [f["rebuild_ms"] for f in drag if f["rebuilt"]]
render = [f["render_ms"] for f in drag]
frame = [f["frame_ms"] for f in drag]
# How long the UI waited beyond the work it waited for (the script waits for
# each frame's image; the interactive window never waits).
beyond = [f["wait_ms"] - f["rebuild_ms"] - f["render_ms"] for f in drag]
ui = [f["frame_ms"] - f["wait_ms"] for f in drag]
full = [f["render_ms"] for f in frames if f["new_image"] and not f["coarse"]]
build = json.load(open(sys.argv[2]))
print(f"drag: {len(drag)} TF edits, {len(rebuild)} rebuilds")
print(f"rebuild ms (set_transfer_function: tree + hybrid tables): median {statistics.median(rebuild):.2f}, max {max(rebuild):.2f}")
print(f"kdskip build --alternate, same minute: median total {build['timings_ms']['total']:.2f} ms")
print(f"coarse frame render ms: median {statistics.median(render):.1f}; full frames: {', '.join(f'{x:.1f}' for x in full)}")
print(f"frame ms (UI loop, waiting for the image): median {statistics.median(frame):.1f}, max {max(frame):.1f}")
print(f"wait beyond rebuild + render ms: median {statistics.median(beyond):.2f}, max {max(beyond):.2f}")
print(f"UI work per frame ms (ImGui, texture, swap): median {statistics.median(ui):.1f}")
fd = [f for f in free if f["action"] == "drag_point"]
work = [f["rebuild_ms"] + f["render_ms"] for f in free if f["new_image"]]
print(f"as the window runs: {len(fd)} drag frames, {sum(f['rebuilt'] for f in free)} rebuilds shown; frame ms median "
      f"{statistics.median(f['frame_ms'] for f in fd):.1f}, max {max(f['frame_ms'] for f in fd):.1f}; waits "
      f"{max(f['wait_ms'] for f in fd):.1f} ms; rebuild + render of the images shown: median {statistics.median(work):.1f}")
PY
