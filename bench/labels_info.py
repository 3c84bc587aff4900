#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Timings of `kdskip info VOLUME --labels [TABLE]` (docs/labels.md) beside
plain `info` of the same files, interleaved so that machine load hits all
alike; medians of the rounds. The label volumes are stand-ins made from a
real volume: its values in bands of 6, as uint8, uint16 and int32 (times
1000: ids 0..40000, which the 15000-entry table does not all hold), in a
temporary folder; the table is FreeSurfer-style, 15000 entries.

  bench/labels_info.py [KDSKIP] [--volume ../shared/data/mri_head_256x256x256_uint8.raw] [--rounds 7]
"""
import argparse
import os
import statistics
import subprocess
import tempfile
import time


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kdskip", nargs="?", default=os.path.join(here, "..", "build", "kdskip"))
    p.add_argument("--volume", default=os.path.join(here, "..", "..", "shared", "data", "mri_head_256x256x256_uint8.raw"))
    p.add_argument("--rounds", type=int, default=7)
    a = p.parse_args()
    name = os.path.basename(a.volume)
    dims = name.rsplit("_", 2)[1]  # name_XxYxZ_uint8.raw
    with open(a.volume, "rb") as f:
        bands = [b // 6 for b in f.read()]
    with tempfile.TemporaryDirectory() as tmp:
        volumes = []
        for type_name, size, scale in (("uint8", 1, 1), ("uint16", 2, 1), ("int32", 4, 1000)):
            path = os.path.join(tmp, f"bands_{dims}_{type_name}.raw")
            with open(path, "wb") as f:
                f.write(b"".join((v * scale).to_bytes(size, "little", signed=type_name == "int32") for v in bands))
            volumes.append((type_name, path))
        table = os.path.join(tmp, "lut.txt")
        with open(table, "w") as f:
            f.write("#No. Label Name: R G B A\n")
            for i in range(15000):
                f.write(f"{i} Structure-{i} {i % 256} {i * 7 % 256} {i * 13 % 256} 0\n")
        cases = []
        for type_name, path in volumes:
            cases += [(f"{type_name} info", [a.kdskip, "info", path]),
                      (f"{type_name} info --labels", [a.kdskip, "info", path, "--labels"]),
                      (f"{type_name} info --labels TABLE", [a.kdskip, "info", path, "--labels", table])]
        times = {label: [] for label, _ in cases}
        for _ in range(a.rounds):
            for label, command in cases:
                start = time.perf_counter()
                subprocess.run(command, stdout=subprocess.DEVNULL, check=True)
                times[label].append(time.perf_counter() - start)
    print(f"{name} in bands of 6, {a.rounds} rounds, medians of the whole command:")
    for label, _ in cases:
        print(f"  {label:28s} {1000 * statistics.median(times[label]):7.1f} ms")


if __name__ == "__main__":
    main()
