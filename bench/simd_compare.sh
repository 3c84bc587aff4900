#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# A build with runtime SIMD dispatch against a reference binary (e.g. one
# built with -march=x86-64-v3), side by side on the same volumes:
#  - instructions of 5 fast rebuilds (callgrind, one thread, only inside
#    FastBuilder::do_build; valgrind hides AVX-512, so dispatch picks AVX2);
#  - wall-clock: the median over RUNS alternating runs of the median of
#    --repeat REPEAT rebuilds (THREADS threads, default all cores; on a
#    loaded machine THREADS=1 keeps descheduled threads out of the split's
#    barriers), for the reference, the new build
#    as dispatched, and the new build capped at AVX2 (KDSKIP_SIMD=avx2).
# Usage: bench/simd_compare.sh REFERENCE_KDSKIP NEW_KDSKIP [VOLUME...]
# (default volumes: aneurism, bonsai, vs_t1_mr of ../shared/data, TF
# alpha-range 40:255). Prints a Markdown table.
set -euo pipefail
cd "$(dirname "$0")/.."
REF=${1:?reference kdskip binary}; NEW=${2:?new kdskip binary}; shift 2
DATA=../shared/data
VOLS=("$@")
[ ${#VOLS[@]} -gt 0 ] || VOLS=("$DATA"/aneurism_256x256x256_uint8.raw "$DATA"/bonsai_hazeremoved_256x256x256_uint8.raw
                               "$DATA"/vs_t1_mr_512x512x120_uint16.raw)
RUNS=${RUNS:-5}
REPEAT=${REPEAT:-51}
RANGE=${RANGE:-40:255}
THREADS=${THREADS:-$(nproc)}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

instructions() {  # binary volume -> instructions of 5 rebuilds
  valgrind --tool=callgrind --callgrind-out-file="$tmp/cg" --toggle-collect='kdskip::detail::FastBuilder::do_build*' \
    "$1" build "$2" --alpha-range "$RANGE" --repeat 5 --threads 1 >/dev/null 2>"$tmp/cg.err"
  sed -n 's/.*Collected : \([0-9]*\).*/\1/p' "$tmp/cg.err" | head -1
}
total_ms() { python3 -c 'import json,sys; print(json.load(sys.stdin)["timings_ms"]["total"])'; }

echo "| volume | instr. ref | instr. new | new / ref | ms ref | ms new ($("$NEW" build "${VOLS[0]}" --alpha-range "$RANGE" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["simd_target"])')) | ms new (AVX2) | new / ref | AVX2 / ref |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
for v in "${VOLS[@]}"; do
  name=$(basename "$v" .raw)
  ir=$(instructions "$REF" "$v"); in=$(instructions "$NEW" "$v")
  : > "$tmp/ref"; : > "$tmp/new"; : > "$tmp/avx2"
  for run in $(seq "$RUNS"); do  # alternating, so slow and fast spells of a shared machine hit all three alike
    "$REF" build "$v" --alpha-range "$RANGE" --repeat "$REPEAT" --threads "$THREADS" --json | total_ms >> "$tmp/ref"
    "$NEW" build "$v" --alpha-range "$RANGE" --repeat "$REPEAT" --threads "$THREADS" --json | total_ms >> "$tmp/new"
    KDSKIP_SIMD=avx2 "$NEW" build "$v" --alpha-range "$RANGE" --repeat "$REPEAT" --threads "$THREADS" --json | total_ms >> "$tmp/avx2"
  done
  python3 - "$name" "$ir" "$in" "$tmp/ref" "$tmp/new" "$tmp/avx2" <<'PY'
import statistics, sys
name, ir, inew = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
med = [statistics.median(float(x) for x in open(p)) for p in sys.argv[4:7]]
print(f"| {name} | {ir:,} | {inew:,} | {inew / ir:.3f} | {med[0]:.3f} | {med[1]:.3f} | {med[2]:.3f} | {med[1] / med[0]:.2f} | {med[2] / med[0]:.2f} |")
PY
done
