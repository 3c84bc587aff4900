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
print(f"single process (`kdskip render`, {single['threads']} threads): frame {single['frame_ms']:.1f} ms (median of {a.repeat})\n")
print("| ranks | compositing | render ms (slowest / mean rank) | rendered again | composite ms (slowest) | of which exscan | frame ms (render + composite) | TF rebuild ms | brick MiB (largest) | peak RSS MiB per rank (max) |")
print("|---|---|---|---|---|---|---|---|---|---|")
for n in ranks:
    j = run(mpirun + ["-n", str(n), os.path.join(a.build_dir, "kdskip-mpi"), "render", a.volume, *common,
                      "--out", os.path.join(out, f"m{n}.png")])
    rr = j["rank_render_ms"]
    again = sum(j["rank_rerendered_pixels"])
    brick = max(b["bytes"] for b in j["bricks"]) / 2**20
    rss = max(j["rank_max_rss_bytes"]) / 2**20
    print(f"| {n} | {j['compositing']} | {max(rr):.1f} / {statistics.mean(rr):.1f} | {again} px | {j['composite_ms']:.1f} | "
          f"{max(j['rank_exscan_ms']):.1f} | {max(rr) + j['composite_ms']:.1f} | {max(j['rank_build_ms']):.2f} | {brick:.1f} | {rss:.0f} |")
print()
print("| ranks | build: slowest rank's rebuild ms | gather ms | leaves | nodes |")
print("|---|---|---|---|---|")
for n in ranks:
    j = run(mpirun + ["-n", str(n), os.path.join(a.build_dir, "kdskip-mpi"), "build", a.volume, "--tf", a.tf,
                      "--repeat", str(a.repeat), "--alternate", "1:2", "--json"])
    print(f"| {n} | {j['timings_ms']['total']:.2f} | {j['gather_ms']:.2f} | {j['leaf_count']} | {j['node_count']} |")
