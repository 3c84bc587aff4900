#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Big volumes without copies (docs/reliability.md, "Big volumes"): load time
# and peak RSS of `kdskip info` (load, then one pass over every voxel) on a
# synthetic N^3 uint16 volume (default 1024^3 = 2 GiB) as raw, NRRD, NIfTI
# and raw.gz, each generated into $TMPDIR, measured and deleted before the
# next. With BASE_KDSKIP=path/to/an/older/kdskip the same files are measured
# with it too, side by side, for a before/after table.
#   bench/load_big.sh [--write]   (--write: replace the table in docs/reliability.md)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
KDSKIP=${KDSKIP:-$BUILD/kdskip}
N=${N:-1024}
tmp=${TMPDIR:-/tmp}/kdskip_load_big.$$
bytes=$((N * N * N * 2))
need=$((bytes * 2 / 1024))  # KiB: the largest file plus its gzip at worst
avail=$(df -Pk "${TMPDIR:-/tmp}" | awk 'NR == 2 {print $4}')
[ "$avail" -gt "$need" ] || { echo "load_big: need $((need / 1024)) MiB free in ${TMPDIR:-/tmp}, have $((avail / 1024))" >&2; exit 1; }
[ -x "$KDSKIP" ] || { echo "load_big: no CLI at $KDSKIP (make build)" >&2; exit 1; }
mkdir -p "$tmp"
trap 'rm -rf "$tmp"' EXIT

# The voxels: one 2-byte pattern slice (x xor y, 12 bits) repeated N times;
# the format's header first. Python's standard library only.
generate() {  # FORMAT PATH
  python3 - "$1" "$2" "$N" <<'PY'
import array, struct, sys
fmt, path, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
slice_ = array.array("H")
for y in range(n):
    slice_.extend(((x ^ y) & 0xFFF) for x in range(n))
data = slice_.tobytes()
with open(path, "wb") as f:
    if fmt == "nrrd":
        f.write(f"NRRD0004\ntype: uint16\ndimension: 3\nsizes: {n} {n} {n}\nendian: little\nencoding: raw\n\n".encode())
    elif fmt == "nii":
        h = bytearray(352)
        struct.pack_into("<i", h, 0, 348)
        struct.pack_into("<8h", h, 40, 3, n, n, n, 1, 1, 1, 1)
        struct.pack_into("<hh", h, 70, 512, 16)
        struct.pack_into("<4f", h, 76, 1, 1, 1, 1)
        struct.pack_into("<ff", h, 108, 352, 1)
        h[344:348] = b"n+1\0"
        f.write(h)
    for _ in range(n):
        f.write(data)
PY
}

rows=()
measure() {  # LABEL CLI FILE
  local out
  out=$( { /usr/bin/time -f "%e %M" "$2" info "$3" >/dev/null; } 2>&1 | tail -1)
  rows+=("| $1 | $4 | $(echo "$out" | awk '{printf "%.1f", $1}') | $(echo "$out" | awk '{printf "%.0f", $2 / 1024}') |")
  echo "${rows[-1]}" >&2
}

name="big_${N}x${N}x${N}_uint16"
for fmt in raw nrrd nii raw.gz; do
  case $fmt in
    raw) file="$tmp/$name.raw"; generate raw "$file" ;;
    nrrd) file="$tmp/big.nrrd"; generate nrrd "$file" ;;
    nii) file="$tmp/big.nii"; generate nii "$file" ;;
    raw.gz) generate raw "$tmp/$name.raw"; gzip -1 "$tmp/$name.raw"; file="$tmp/$name.raw.gz" ;;
  esac
  # A first untimed read puts the file in the page cache for both CLIs.
  cat "$file" >/dev/null
  if [ -n "${BASE_KDSKIP:-}" ]; then
    measure "before ($(basename "$BASE_KDSKIP"))" "$BASE_KDSKIP" "$file" "$fmt"
  fi
  measure "this build" "$KDSKIP" "$file" "$fmt"
  rm -f "$file"
done

table=$(
  echo "Volume: ${N}^3 uint16 ($((bytes / 1048576)) MiB), \`kdskip info\` (load + one pass over the voxels), file in the page cache; $(nproc) cores; $(date -u +%Y-%m-%d)."
  echo
  echo "| CLI | file | seconds | peak RSS (MiB) |"
  echo "|---|---|---:|---:|"
  printf '%s\n' "${rows[@]}"
)
echo "$table"
if [ "${1:-}" = "--write" ]; then
  python3 - docs/reliability.md "$table" <<'PY'
import re, sys
path, table = sys.argv[1], sys.argv[2]
text = open(path).read()
begin, end = "<!-- load_big.sh: begin -->", "<!-- load_big.sh: end -->"
text = re.sub(re.escape(begin) + ".*?" + re.escape(end), lambda m: begin + "\n" + table + "\n" + end, text, flags=re.S)
open(path, "w").write(text)
PY
fi
