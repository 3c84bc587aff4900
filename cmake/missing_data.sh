#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# After ctest in BUILD_DIR: says how many tests of that run were skipped for
# want of the real volumes (tests/real_data.hpp marks them), so that a green
# run without the data does not pass for a full one. Usage: missing_data.sh BUILD_DIR
set -euo pipefail
log="$1/Testing/Temporary/LastTest.log"
[ -f "$log" ] || exit 0
missing=$(grep -c 'kdskip: real-volume test without its data:' "$log" || true)
if [ "$missing" -gt 0 ]; then
  echo "kdskip: $missing real-volume tests did not run: no data at ${KDSKIP_DATA_DIR:-../shared/data} (set KDSKIP_DATA_DIR)" >&2
fi
