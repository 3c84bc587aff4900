#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Rebuilds and renders on a loaded machine (issue 12): the fast and par
# rebuilds and a render, on the default threads and on --threads 1, with 0,
# 1 and 2 other processes keeping cores busy (bounded busy loops started and
# stopped here), and beside a second kdskip process. Writes the medians and the ratio default / 1 thread into the
# under-load section of docs/reliability.md (only that section).
#
# Target: with one core busy, default threads at most 1.5x the --threads 1
# time under the same load. Ratios come from runs side by side (the cases
# interleaved, per load), so a noisy machine shifts both sides alike.
#
#   bench/under_load.sh                    # or: make bench-load
#   BASE=/path/to/old/kdskip bench/under_load.sh   # also time another binary
#
# Environment: BUILD (build), KDSKIP (its kdskip), BASE (another kdskip
# binary timed side by side, e.g. one built from an older commit), VOLUME
# (aneurism in KDSKIP_DATA_DIR), RUNS (3: runs per cell, median), LOADS
# ("0 1 2 kdskip": busy processes; kdskip: a second kdskip process
# rebuilding the same volume on the default threads, over and over), DOC (docs/reliability.md; "-" prints the table
# instead), SAVE / FROM (below). About 2-4 minutes on a 2-core machine
# (longer with BASE if that binary stalls under load).
set -euo pipefail
cd "$(dirname "$0")/.."
# The whole script is one block, read before it runs (editing it while it
# runs does not change the run).
{

BUILD=${BUILD:-build}
KDSKIP=${KDSKIP:-$BUILD/kdskip}
BASE=${BASE:-}
DATA=${KDSKIP_DATA_DIR:-../shared/data}
VOLUME=${VOLUME:-$DATA/aneurism_256x256x256_uint8.raw}
RUNS=${RUNS:-3}
LOADS=${LOADS:-0 1 2 kdskip}
DOC=${DOC:-docs/reliability.md}
# No command may hang the script: one that runs longer is reported as such.
LIMIT_S=${LIMIT_S:-60}
# SAVE=FILE keeps the raw times (TSV); FROM="FILE..." makes the table from
# saved ones instead of measuring (e.g. runs of different LOADS together).
SAVE=${SAVE:-}
FROM=${FROM:-}
NOTE=${NOTE:-}  # a sentence for the section (e.g. what else ran on the machine)

[[ -x $KDSKIP ]] || { echo "under_load: no $KDSKIP (make build first)" >&2; exit 2; }
[[ -f $VOLUME ]] || { echo "under_load: no volume $VOLUME (set VOLUME or KDSKIP_DATA_DIR)" >&2; exit 2; }
[[ -z $BASE || -x $BASE ]] || { echo "under_load: BASE=$BASE is not an executable" >&2; exit 2; }

tmp=$(mktemp -d)
busy=()
stop_busy() {
    local p
    for p in "${busy[@]}"; do kill "$p" 2>/dev/null || true; done
    for p in "${busy[@]}"; do wait "$p" 2>/dev/null || true; done
    busy=()
}
trap 'stop_busy; rm -rf "$tmp"' EXIT
trap 'exit 130' INT TERM
start_busy() {  # $1 busy loops (or "kdskip": a second kdskip rebuilding), each ending by itself after 15 minutes at most
    local i
    if [[ $1 == kdskip ]]; then
        timeout 900 bash -c 'while :; do "$0" build "$1" --alpha-range 40:255 --repeat 500 >/dev/null; done' "$KDSKIP" "$VOLUME" &
        busy+=($!)
        sleep 0.5
        return
    fi
    for ((i = 0; i < $1; ++i)); do
        timeout 900 bash -c 'while :; do :; done' &
        busy+=($!)
    done
    sleep 0.5  # let the scheduler spread them
}

# The cases: name, then the arguments (the binary and --threads 1 are added).
# A case's time is the command's own median: timings_ms.total of a rebuild,
# frame_ms of a render.
cases=(fast par render)
case_args() {
    case $1 in
        fast) echo "build $VOLUME --alpha-range 40:255 --builder fast --repeat 20 --json" ;;
        par) echo "build $VOLUME --alpha-range 40:255 --builder par --repeat 2 --json" ;;
        render) echo "render $VOLUME --alpha-range 40:255 --out $tmp/x.png --repeat 3 --json --force" ;;
    esac
}
case_label() {
    case $1 in
        fast) echo "\`fast\` rebuild (median of 20)" ;;
        par) echo "\`par\` rebuild (median of 2)" ;;
        render) echo "render 512x512, hybrid (median of 3 frames)" ;;
    esac
}

# time_ms BINARY CASE THREADS(default|1): the case's time in ms, or "timeout".
time_ms() {
    local extra=""
    [[ $3 == 1 ]] && extra="--threads 1"
    local status=0
    # shellcheck disable=SC2046
    timeout "$LIMIT_S" "$1" $(case_args "$2") $extra >"$tmp/out.json" 2>"$tmp/err" || status=$?
    if [[ $status -eq 124 ]]; then
        echo timeout
        return
    elif [[ $status -ne 0 ]]; then
        echo "under_load: $1 $(case_args "$2") $extra failed (exit $status):" >&2
        cat "$tmp/err" >&2
        exit 1
    fi
    [[ $3 == default ]] && cp "$tmp/out.json" "$tmp/default.json"
    python3 -c '
import json, sys
j = json.load(open(sys.argv[1]))
print(j["timings_ms"]["total"] if "timings_ms" in j else j["frame_ms"])' "$tmp/out.json"
}

binaries=("$KDSKIP")
[[ -n $BASE ]] && binaries+=("$BASE")
results="$tmp/results.tsv"  # load binary case threads run ms
: >"$results"
if [[ -n $FROM ]]; then  # no measuring: the table of earlier SAVE files
    # shellcheck disable=SC2086
    cat $FROM >"$results"
    LOADS=$(cut -f1 "$results" | awk '!seen[$0]++' | tr '\n' ' ')
    RUNS=$(cut -f5 "$results" | sort -u | wc -l)
fi
[[ -n $FROM ]] || for load in $LOADS; do
    start_busy "$load"
    echo "under_load: $load busy process(es)" >&2
    for ((run = 0; run < RUNS; ++run)); do
        # Interleaved: every (binary, case, threads) once per run, so each
        # pair is measured under the same conditions.
        for c in "${cases[@]}"; do
            for b in "${!binaries[@]}"; do
                for t in default 1; do
                    ms=$(time_ms "${binaries[$b]}" "$c" "$t")
                    printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$load" "$b" "$c" "$t" "$run" "$ms" >>"$results"
                done
            done
        done
    done
    stop_busy
done
[[ -z $SAVE ]] || cp "$results" "$SAVE"

cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//' || true)
cores=$(nproc)
default_threads=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["threads"])' "$tmp/default.json" 2>/dev/null || echo "$(nproc)")
labels=""
for c in "${cases[@]}"; do labels+="$c=$(case_label "$c")"$'\n'; done
names="0=this build ($KDSKIP)"
[[ -n $BASE ]] && names+=$'\n'"1=BASE ($BASE)"

table=$(python3 - "$results" "$LOADS" "$RUNS" "$cpu" "$cores" "$default_threads" "$LIMIT_S" "$labels" "$names" "$NOTE" <<'EOF'
import statistics, sys
from collections import defaultdict
path, loads, runs, cpu, cores, dthreads, limit, labels, names, note = sys.argv[1:]
loads = loads.split()
labels = dict(l.split("=", 1) for l in labels.splitlines() if l)
names = dict(l.split("=", 1) for l in names.splitlines() if l)
times = defaultdict(list)
for line in open(path):
    load, b, case, t, run, ms = line.split()
    times[(load, b, case, t)].append(None if ms == "timeout" else float(ms))
def median(xs):
    if any(x is None for x in xs):
        return None
    return statistics.median(xs)
def fmt(ms):
    if ms is None:
        return f"> {limit} s"
    return f"{ms:.3g}" if ms < 100 else f"{ms:.0f}"
busy = {"0": "idle", "1": "1 core busy", "2": "2 cores busy", "kdskip": "a second kdskip rebuilding"}
out = []
out.append(f"Measured by `bench/under_load.sh` on {cpu or 'this CPU'}, {cores} cores, default threads "
           f"{dthreads}: other processes busy-looping (none, 1, 2; or a second kdskip process, this build, rebuilding on the default threads) while kdskip runs; each cell is the median "
           f"of {runs} run{'s' if runs != '1' else ''} of the command's own median, as *default threads / `--threads 1`* in ms, and their ratio. "
           "Both sides of a ratio ran side by side (interleaved) under the same load, so the ratios hold on a "
           "noisy machine where the times themselves do not. Target: at most 1.5x with one core busy.")
out.append("")
out.append("| case | binary | " + " | ".join(busy.get(l, f"{l} busy") for l in loads) + " |")
out.append("|---|---|" + "---|" * len(loads))
cases = []
for (load, b, case, t) in times:
    if (case, b) not in cases:
        cases.append((case, b))
order = list(labels)
cases.sort(key=lambda cb: (order.index(cb[0]) if cb[0] in order else 99, cb[1]))
for case, b in cases:
    cells = []
    for l in loads:
        d, s = median(times.get((l, b, case, "default"), [None])), median(times.get((l, b, case, "1"), [None]))
        ratio = f"{d / s:.2f}x" if d is not None and s else "-"
        cells.append(f"{fmt(d)} / {fmt(s)} = **{ratio}**")
    out.append(f"| {labels.get(case, case)} | {names.get(b, b).split(' (')[0]} | " + " | ".join(cells) + " |")
if len(names) > 1:
    out.append("")
    out.append("Binaries: " + "; ".join(names.values()) + ".")
if note:
    out.append("")
    out.append(note)
print("\n".join(out))
EOF
)

if [[ $DOC == - ]]; then
    echo "$table"
    exit 0
fi
begin='<!-- under-load:begin -->'
end='<!-- under-load:end -->'
if [[ ! -f $DOC ]]; then
    printf '# Reliability\n\nHow kdskip behaves when things are not ideal.\n' >"$DOC"
fi
if ! grep -qF "$begin" "$DOC"; then
    printf '\n## Under load\n\n%s\n%s\n' "$begin" "$end" >>"$DOC"
fi
python3 - "$DOC" "$begin" "$end" "$table" <<'EOF'
import sys
path, begin, end, table = sys.argv[1:]
text = open(path).read()
head, rest = text.split(begin, 1)
_, tail = rest.split(end, 1)
open(path, "w").write(head + begin + "\n" + table + "\n" + end + (tail or "\n"))
EOF
echo "under_load: wrote the under-load section of $DOC" >&2
exit 0
}
