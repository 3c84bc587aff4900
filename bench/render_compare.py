#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Side-by-side render timings of two kdskip binaries (e.g. main's and a
branch's), interleaved in one run so that machine load hits both alike:
for each volume and box TF (grey ramp, as ../shared/peers/vtk/matrix.sh
writes them), each skip mode of each binary, `render --repeat N --json`,
the whole matrix `--rounds` times; medians of the rounds.

  bench/render_compare.py OLD_KDSKIP NEW_KDSKIP [--rounds 3] [--repeat 5]
      [--threads 2] [--size 512x512] [--modes none,kdtree,grid,hybrid] VOLUME:LO[:HI] ...

HI (the top of the box and of the grey ramp) is 255 unless given: give the
data's maximum for 16-bit volumes (vs_t1_mr: 600:1826).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def box_tf(path, lo, hi, alpha):
    with open(path, "w") as f:
        f.write(f'[{{"Name":"box","ColorSpace":"RGB","RGBPoints":[0,0,0,0,{hi},1,1,1],'
                f'"Points":[0,0,0.5,0,{lo - 0.5},0,0.5,0,{lo},{alpha},0.5,0,{hi},{alpha},0.5,0]}}]\n')


def is_number(text):
    try:
        float(text)
        return True
    except ValueError:
        return False


def parse_spec(spec):
    """VOLUME:LO[:HI] -> (volume, lo, hi), split from the right (a path may hold colons)."""
    vol, _, lo = spec.rpartition(":")
    hi = "255"
    head, sep, last = vol.rpartition(":")
    if sep and is_number(last):  # VOLUME:LO:HI
        vol, lo, hi = head, last, lo
    if not vol or not is_number(lo):
        sys.exit(f"render_compare: expected VOLUME:LO[:HI], got '{spec}'")
    return vol, lo, hi


def modes(binary):
    help_text = subprocess.run([binary, "render", "--help"], capture_output=True, text=True).stdout
    return [m for m in ("none", "kdtree", "grid", "hybrid") if m == "none" or m in help_text]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("specs", nargs="+", help="VOLUME:LO[:HI]")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--size", default="512x512")
    ap.add_argument("--alphas", default="0.05,1")
    ap.add_argument("--modes", default="none,kdtree,grid,hybrid", help="skip modes to time (those a binary has)")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="render_compare_")
    rows = []
    for spec in a.specs:
        vol, lo, hi = parse_spec(spec)
        for alpha in a.alphas.split(","):
            tf = os.path.join(tmp, f"tf_{lo}_{hi}_{alpha}.json")
            box_tf(tf, float(lo), float(hi), float(alpha))
            for label, binary in (("old", a.old), ("new", a.new)):
                for m in (m for m in modes(binary) if m in a.modes.split(",")):
                    rows.append((os.path.basename(vol).split("_")[0], f"{lo}:{hi} A={alpha}", label, m, binary, vol, tf))
    times = {i: [] for i in range(len(rows))}
    info = {}
    for r in range(a.rounds):
        for i, (_, _, _, m, binary, vol, tf) in enumerate(rows):
            out = subprocess.run([binary, "render", vol, "--tf", tf, "--size", a.size, "--step", "0.5", "--skip", m,
                                  "--threads", str(a.threads), "--repeat", str(a.repeat), "--json", "--force",
                                  "--out", os.path.join(tmp, f"{i}.png")], capture_output=True, text=True)
            if out.returncode != 0:
                sys.exit(f"render failed: {out.stderr}")
            j = json.loads(out.stdout)
            times[i].append(j.get("frame_ms", j.get("time_ms")))
            info[i] = j
    print(f"{a.size}, --threads {a.threads}, median of {a.rounds} rounds of --repeat {a.repeat} (interleaved)\n")
    print("| volume | TF | binary | skip | frame ms | samples (M) | samples / occupied | steps (M) | M samples/s | build ms |")
    print("|---|---|---|---|---:|---:|---:|---:|---:|---:|")
    for i, (v, tf, label, m, *_ ) in enumerate(rows):
        j, t = info[i], statistics.median(times[i])
        occ = j.get("samples_occupied")
        ratio = f"{j['samples'] / occ:.2f}" if occ else "-"
        steps = f"{j['steps'] / 1e6:.2f}" if "steps" in j else "-"
        print(f"| {v} | {tf} | {label} | {m} | {t:.1f} | {j['samples'] / 1e6:.2f} | {ratio} | {steps} | "
              f"{j['samples'] / (t * 1e3):.0f} | {j['build_ms']:.2f} |")


if __name__ == "__main__":
    main()
