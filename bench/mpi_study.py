#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The measurements of docs/distributed.md: kdskip-mpi render and build on a
real volume for several process counts, beside single-process kdskip, on
this machine (more ranks than cores: oversubscribed). Prints Markdown tables.

  python3 bench/mpi_study.py [--build-dir build] [--volume V] [--tf TF] [--ranks 1,2,3,4,8]
"""
import argparse, json, os, statistics, subprocess, sys, tempfile

p = argparse.ArgumentParser()
p.add_argument("--build-dir", default="build")
p.add_argument("--volume", default="../shared/data/bonsai_hazeremoved_256x256x256_uint8.raw")
p.add_argument("--tf", default="docs/tf/bonsai.json")
p.add_argument("--ranks", default="1,2,3,4,8")
p.add_argument("--size", default="512x512")
p.add_argument("--repeat", type=int, default=5)
a = p.parse_args()
ranks = [int(r) for r in a.ranks.split(",")]
out = tempfile.mkdtemp()
mpirun = ["mpirun", "--allow-run-as-root", "--oversubscribe", "--bind-to", "none"]
common = ["--tf", a.tf, "--size", a.size, "--repeat", str(a.repeat), "--force", "--json"]

def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(" ".join(cmd) + ": " + r.stderr)
    return json.loads(r.stdout)

single = run([os.path.join(a.build_dir, "kdskip"), "render", a.volume, *common, "--out", os.path.join(out, "s.png")])
mpi = lambda n, *extra: run(mpirun + ["-n", str(n), os.path.join(a.build_dir, "kdskip-mpi"), "render", a.volume,
                                      *common, *extra, "--out", os.path.join(out, f"m{n}.png")])
base = mpi(1, "--threads", "1")
t1 = base["rank_render_cpu_ms"][0]
cores = os.cpu_count()
print(f"`kdskip render`: frame {single['frame_ms']:.1f} ms on {single['threads']} threads; one rank on one thread: "
      f"render {base['render_ms']:.1f} ms, CPU {t1:.1f} ms (T1); {cores} cores, ranks oversubscribed beyond that; "
      f"medians of {a.repeat} frames\n")
print("| ranks | compositing | render CPU ms per rank: max (mean) | sum / T1 | rendered again | render wall ms (slowest) | "
      "compositing wall ms (slowest): exscan + swap or send + gather | compositing CPU ms (max) | waiting for the slowest rank ms | "
      "TF rebuild ms (slowest) | brick MiB (largest) | peak RSS MiB (largest rank) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for n in ranks:
    j = mpi(n, "--threads", "1")
    rc = j["rank_render_cpu_ms"]
    again = sum(j["rank_rerendered_pixels"])
    brick = max(b["bytes"] for b in j["bricks"]) / 2**20
    rss = max(j["rank_max_rss_bytes"]) / 2**20
    print(f"| {n} | {j['compositing']} | {max(rc):.1f} ({statistics.mean(rc):.1f}) | {sum(rc) / t1:.2f} | {again} px | "
          f"{j['render_ms']:.1f} | {j['composite_ms']:.1f} = {max(j['rank_exscan_ms']):.1f} + {max(j['rank_swap_ms']):.1f} + "
          f"{max(j['rank_gather_ms']):.1f} | {max(j['rank_composite_cpu_ms']):.1f} | {max(j['rank_wait_ms']):.1f} | "
          f"{max(j['rank_build_ms']):.2f} | {brick:.1f} | {rss:.0f} |")
print()
print("| ranks | build: slowest rank's rebuild ms (median, every rebuild after a TF change) | gather ms | leaves | nodes |")
print("|---|---|---|---|---|")
for n in ranks:
    j = run(mpirun + ["-n", str(n), os.path.join(a.build_dir, "kdskip-mpi"), "build", a.volume, "--tf", a.tf,
                      "--repeat", str(a.repeat), "--alternate", "1:2", "--threads", "1", "--json"])
    print(f"| {n} | {j['timings_ms']['total']:.2f} | {j['gather_ms']:.2f} | {j['leaf_count']} | {j['node_count']} |")
