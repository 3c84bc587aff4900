#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""The render benchmark: VTK's CPU ray caster against `kdskip render`.

For every row (volume, transfer function, image size) it renders, side by side
in one run, with VTK's vtkFixedPointVolumeRayCastMapper (the peer script
../shared/peers/vtk/vtk_render.py, kdskip's camera) and with `kdskip render
--skip MODE` for every mode of MODES; it reports frame ms, samples,
samples / samples_occupied and M samples/s per mode, the mean absolute
difference of kdskip's image to VTK's, whether all skip modes gave identical
images, and writes the section between the render-study markers of
docs/rendering.md, a chart and results.json / results.csv.

Run it through bench/render_study.sh (installs VTK and starts Xvfb), e.g.
  bench/render_study.sh                 # every row, writes the docs (make bench-render)
  bench/render_study.sh --quick         # the aneurism rows only, docs untouched
  ROWS=engine,1024 bench/render_study.sh
Fields of `render --json` that are missing (older renderer) show as "—"; a
mode the CLI rejects (`--skip hybrid` before it exists) shows as "—" too
and is left out of the later rows. What to adjust when the renderer changes
(mode names, the default mode, JSON field names) is at the top of this file.
"""
import argparse
import csv
import datetime
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time

import numpy as np

# ---- What to adjust when the renderer changes (also settable by options / env). ----
# kdskip --skip values, in table order.
MODES = ["none", "kdtree", "grid", "hybrid"]
# The mode compared with VTK (speed-up, image difference). If the CLI does not
# accept it, FALLBACK_DEFAULT (today's default) stands in, and the docs say so.
DEFAULT_MODE = "hybrid"
FALLBACK_DEFAULT = "kdtree"
# Fields of `kdskip render --json`.
TIME_FIELD = "frame_ms"            # median frame ms
FRAMES_FIELD = "frames_ms"         # every frame's ms, if given: warm-up frames dropped exactly
SAMPLES_FIELD = "samples"          # samples interpolated and classified
OCCUPIED_FIELD = "samples_occupied"  # lattice samples whose cell is occupied (lossless lower bound)
STEPS_FIELD = "steps"              # traversal steps, if given
EXTRA_FIELDS = ["build_ms", "prepare_ms", "rays", "boxes"]  # kept in results.json / .csv
# Frames: like the peer script (two untimed frames, then FRAMES timed ones).
WARMUP = 2
FRAMES = 5
# Rounds: the whole matrix run this many times, one round after the other, and
# every frame time the median over the rounds (the machine's load drifts over
# minutes; one round alone put VTK's time on a row 20-50 % apart between runs).
ROUNDS = 3
STEP = 0.5
CAMERA = (30, 20)
CALL_TIMEOUT_S = 300  # one renderer call; the whole study is about 16 rows x 5 calls
MAD_LIMIT = 2.0       # /255, box-TF rows: VTK and kdskip must agree this well
DASH = "\u2014"
BEGIN = "<!-- render-study:begin -->"
END = "<!-- render-study:end -->"

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
DOC = os.path.join(ROOT, "docs", "rendering.md")
IMAGES = os.path.join(ROOT, "docs", "images", "render-study")

# Type ranges: VTK's box TF ramps its grey over these (integer types), so the
# TF file for kdskip does the same.
TYPE_RANGE = {"uint8": (0, 255), "int8": (-128, 127), "uint16": (0, 65535), "int16": (-32768, 32767)}
BOX_EDGE = 0.02  # the width of the box's edges in vtk_render.py's box_tf


class Row:
    def __init__(self, name, volume, tf, size="512x512", colour="ramp", short=None):
        self.name, self.volume, self.tf, self.size, self.colour = name, volume, tf, size, colour
        self.dtype = volume.rsplit("_", 1)[1].split(".")[0]
        if isinstance(tf, tuple):  # box (LO, HI, A)
            lo, hi, a = tf
            self.box = True
            self.tf_label = "%g:%g A=%g" % (lo, hi, a) + ("" if colour == "ramp" else " (white)")
            tag = ("%g" % a).lstrip("0") or "0"
        else:  # a ParaView preset of docs/tf
            self.box = False
            self.tf_label = "docs/tf/" + tf
            tag = "tf"
        self.short = (short or name) + " " + tag + ("" if size == "512x512" else " " + size.split("x")[0])
        self.id = "%s %s %s" % (name, self.tf_label, size)


ANEURISM = "aneurism_256x256x256_uint8.raw"
BONSAI = "bonsai_hazeremoved_256x256x256_uint8.raw"
ENGINE = "engine_256x256x128_uint8.raw"
MRI = "mri_head_256x256x256_uint8.raw"
VS_T1 = "vs_t1_mr_512x512x120_uint16.raw"
STENT = "stent_ct_128x128x256_int16.raw"
# LO of the box TFs of the rows beyond the issue's six, read off `kdskip info VOLUME`'s
# histogram so that the image shows the object, not the background or a solid
# blob (LO_CHOICE says why, in the generated section).
ROWS = [
    Row("aneurism", ANEURISM, (40, 255, 0.05)),
    Row("aneurism", ANEURISM, (40, 255, 1)),
    Row("bonsai", BONSAI, (40, 255, 0.05)),
    Row("bonsai", BONSAI, (40, 255, 1)),
    Row("engine", ENGINE, (64, 255, 0.05)),
    Row("engine", ENGINE, (64, 255, 1)),
    Row("mri_head", MRI, (40, 255, 0.05), short="mri"),
    Row("mri_head", MRI, (40, 255, 1), short="mri"),
    # 16-bit: a grey ramp over the whole type range would leave values of a
    # few thousand nearly black (the image comparison then says nothing), so white.
    Row("vs_t1_mr", VS_T1, (600, 1826, 0.05), colour="white", short="vs_t1"),
    Row("vs_t1_mr", VS_T1, (600, 1826, 1), colour="white", short="vs_t1"),
    Row("stent_ct", STENT, (500, 2000, 0.05), colour="white", short="stent"),
    Row("stent_ct", STENT, (500, 2000, 1), colour="white", short="stent"),
    Row("aneurism", ANEURISM, "aneurism.json"),
    Row("bonsai", BONSAI, "bonsai.json"),
    Row("engine", ENGINE, "engine.json"),
    Row("aneurism", ANEURISM, (40, 255, 0.05), size="1024x1024"),
]
LO_CHOICE = ("mri_head (values 0..242; 0..15 holds 76 % of the voxels) from 40: above the background "
             "and its noise, skin and tissue, 21 % of the voxels; vs_t1_mr (0..1826) from 600: above its "
             "two soft-tissue peaks (228..570), which at 300 already fill the box with a solid blob: brain "
             "surface, vessels and fat, 4.9 %; stent_ct (0..2000) from 500: above the soft tissue "
             "(125..500): contrast-filled vessels, bone and the stent, 0.6 %")
QUICK_ROWS = "aneurism"


def log(msg):
    print("render_study: " + msg, file=sys.stderr, flush=True)


def die(msg):
    log("error: " + msg)
    sys.exit(2)


def env_list(name, default):
    v = os.environ.get(name)
    return [x for x in v.split(",") if x] if v else default


def box_preset(row):
    """The box TF as a ParaView preset, the same function vtk_render.py builds for --tf box."""
    lo, hi, a = row.tf
    tmin, tmax = TYPE_RANGE[row.dtype]
    pts = []
    if lo - BOX_EDGE > tmin:
        pts += [tmin, 0, lo - BOX_EDGE, 0]
    pts += [lo, a, hi, a]
    if hi + BOX_EDGE < tmax:
        pts += [hi + BOX_EDGE, 0, tmax, 0]
    opacity = []
    for i in range(0, len(pts), 2):
        opacity += [pts[i], pts[i + 1], 0.5, 0]
    grey = (0, 1) if row.colour == "ramp" else (1, 1)
    return [{"Name": "box %s" % row.tf_label, "ColorSpace": "RGB", "Points": opacity,
             "RGBPoints": [tmin, grey[0], grey[0], grey[0], tmax, grey[1], grey[1], grey[1]]}]


def run(cmd, what):
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=CALL_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        die("%s took over %d s: %s" % (what, CALL_TIMEOUT_S, " ".join(cmd)))
    return p


def read_png(path):
    import vtk  # Debian's python3-vtk9: the study needs it anyway, so no other PNG reader
    from vtkmodules.util import numpy_support
    r = vtk.vtkPNGReader()
    r.SetFileName(path)
    r.Update()
    img = r.GetOutput()
    w, h, _ = img.GetDimensions()
    px = numpy_support.vtk_to_numpy(img.GetPointData().GetScalars())
    return px.reshape(h, w, -1)


def vtk_render(args, row, vol, prefix):
    cmd = [sys.executable, os.path.join(args.vtk_peer, "vtk_render.py"), vol, "--size", row.size,
           "--frames", str(args.frames), "--warmup", str(WARMUP - 1), "--azimuth", str(CAMERA[0]),
           "--elevation", str(CAMERA[1]), "--sample-distance", str(STEP), "--mapper", "fixed",
           "--threads", str(args.vtk_threads), "--out-prefix", prefix]
    if row.box:
        cmd += ["--tf", "box:%g:%g:%g" % row.tf, "--color", row.colour]
    else:
        cmd += ["--preset", os.path.join(ROOT, "docs", "tf", row.tf), "--preset-range", "none"]
    p = run(cmd, "VTK")
    if p.returncode != 0:
        die("VTK's renderer failed (exit %d): %s\n%s" % (p.returncode, " ".join(cmd), p.stderr.strip()[-2000:]))
    try:
        out = json.loads(p.stdout)
        fixed = out["results"]["fixed"]
    except (ValueError, KeyError) as e:
        die("VTK's renderer printed no result (%s): %s\n%s" % (e, " ".join(cmd), p.stderr.strip()[-2000:]))
    if "error" in fixed:
        die("VTK's fixed-point mapper failed: %s (%s)" % (fixed["error"], " ".join(cmd)))
    return {"time_ms": fixed["median_ms"], "frames_ms": fixed["frames_ms"], "png": fixed["png"],
            "threads": fixed["settings"]["threads"], "version": out["vtk_version"],
            "nonblack_pixel_fraction": fixed["nonblack_pixel_fraction"]}


def kdskip_render(args, row, vol, tf, mode, png):
    cmd = [args.kdskip, "render", vol, "--tf", tf, "--size", row.size, "--camera", "%g,%g" % CAMERA,
           "--step", str(STEP), "--skip", mode, "--threads", str(args.threads),
           "--repeat", str(WARMUP + args.frames), "--out", png, "--force", "--json"]
    p = run(cmd, "kdskip")
    if p.returncode != 0:
        if "--skip" in p.stderr:
            return None  # a mode this renderer does not have
        die("kdskip render failed (exit %d): %s\n%s" % (p.returncode, " ".join(cmd), p.stderr.strip()))
    j = json.loads(p.stdout)
    frames = j.get(FRAMES_FIELD)
    r = {"time_ms": statistics.median(frames[WARMUP:]) if frames else j[TIME_FIELD],
         "frames_exact": bool(frames), "png": png}
    for key, field in (("samples", SAMPLES_FIELD), ("samples_occupied", OCCUPIED_FIELD), ("steps", STEPS_FIELD)):
        r[key] = j.get(field)
    for f in EXTRA_FIELDS:
        r[f] = j.get(f)
    if frames:
        r["frames_ms"] = frames
    return r


def mad(a, b):
    """Mean absolute difference of two images' RGB, in 1/255 (plus the largest)."""
    a, b = a[..., :3].astype(np.int32), b[..., :3].astype(np.int32)
    if a.shape != b.shape:
        die("images differ in size: %s vs %s" % (a.shape, b.shape))
    d = np.abs(a - b)
    return float(d.mean()), int(d.max())


def study_rounds(args, rows, modes):
    """study() args.rounds times; the first round's results with every time the median over the
    rounds (each round's in round_times_ms), and images identical across modes in every round."""
    start = time.time()
    runs = []
    for n in range(args.rounds):
        if args.rounds > 1:
            log("round %d of %d" % (n + 1, args.rounds))
        runs.append(study(args, rows, modes))
    results, unsupported, _ = runs[0]
    for i, res in enumerate(results):
        cells = [("vtk", None)] + [("kdskip", m) for m in res["kdskip"]]
        for kind, m in cells:
            own = res[kind] if m is None else res[kind][m]
            times = []
            for r, _, _ in runs:
                other = r[i][kind] if m is None else r[i][kind].get(m)
                if other is not None:
                    times.append(other["time_ms"])
            own["round_times_ms"] = times
            own["time_ms"] = statistics.median(times)
        res["modes_identical"] = all(r[i]["modes_identical"] for r, _, _ in runs)
    return results, unsupported, time.time() - start


def study(args, rows, modes):
    os.makedirs(args.work, exist_ok=True)
    results, unsupported = [], []
    start = time.time()
    for i, row in enumerate(rows, 1):
        vol = os.path.join(args.data, row.volume)
        if not os.path.isfile(vol):
            die("%s is absent (set KDSKIP_DATA_DIR)" % vol)
        tag = "%02d_%s" % (ROWS.index(row) + 1, re.sub(r"[^A-Za-z0-9.]+", "_", row.id).strip("_"))
        if row.box:
            tf = os.path.join(args.work, tag + "_tf.json")
            with open(tf, "w") as f:
                json.dump(box_preset(row), f)
        else:
            tf = os.path.join(ROOT, "docs", "tf", row.tf)
        eta = ""
        if i > 1:
            eta = ", about %.0f s to go" % ((time.time() - start) / (i - 1) * (len(rows) - i + 1))
        log("row %d of %d: %s (%.0f s so far%s)" % (i, len(rows), row.id, time.time() - start, eta))
        res = {"row": row.id, "volume": row.volume, "tf": row.tf_label, "size": row.size, "box": row.box,
               "vtk": vtk_render(args, row, vol, os.path.join(args.work, tag + "_vtk")), "kdskip": {}}
        for m in modes:
            if m in unsupported:
                continue
            r = kdskip_render(args, row, vol, tf, m, os.path.join(args.work, "%s_kd_%s.png" % (tag, m)))
            if r is None:
                log("kdskip render does not accept --skip %s: shown as %s" % (m, DASH))
                unsupported.append(m)
                continue
            res["kdskip"][m] = r
        ran = res["kdskip"]
        if not ran:
            die("kdskip rendered no mode of %s" % ",".join(modes))
        ref_mode = args.default_mode if args.default_mode in ran else (
            FALLBACK_DEFAULT if FALLBACK_DEFAULT in ran else next(iter(ran)))
        images = {m: read_png(r["png"]) for m, r in ran.items()}
        vtk_img = read_png(res["vtk"]["png"])
        res["default_mode"] = ref_mode
        res["mad_to_vtk"], res["max_diff_to_vtk"] = mad(images[ref_mode], vtk_img)
        res["modes_identical"] = all(np.array_equal(images[ref_mode], im) for im in images.values())
        occ = [r["samples_occupied"] for r in ran.values() if r.get("samples_occupied") is not None]
        res["samples_occupied"] = occ[0] if occ else None
        results.append(res)
        log("  VTK %.1f ms; %s; |kdskip %s - VTK| = %.2f/255%s" % (
            res["vtk"]["time_ms"], ", ".join("%s %.1f ms" % (m, r["time_ms"]) for m, r in ran.items()),
            ref_mode, res["mad_to_vtk"], "" if res["modes_identical"] else "; SKIP MODES' IMAGES DIFFER"))
    return results, unsupported, time.time() - start


# ---- Report ----

def fmt_ms(v):
    return DASH if v is None else ("%.0f" % v if v >= 100 else "%.1f" % v)


def fmt_m(v):
    return DASH if v is None else "%.2f" % (v / 1e6)


def ratio(a, b, digits=2):
    return DASH if a is None or b in (None, 0) else "%.*f" % (digits, a / b)


def machine():
    cpu = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "kernel": platform.release(),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def loadavg():
    try:
        return open("/proc/loadavg").read().split()[0]
    except OSError:
        return "?"


def tables(results, modes):
    ran = [m for m in modes if any(m in r["kdskip"] for r in results)]
    cols = modes  # every mode asked for keeps its column; missing ones read as a dash
    default = results[0]["default_mode"] if results else DEFAULT_MODE
    out = []
    out.append("| volume | TF | size | VTK fixed-point ms | " + " | ".join("%s ms" % m for m in cols) +
               " | VTK / %s | VTK / best | \\|%s - VTK\\| (/255) | modes identical |" % (default, default))
    out.append("|---|---|---|---:|" + "---:|" * len(cols) + "---:|---:|---:|---|")
    for r in results:
        k = r["kdskip"]
        t = {m: k[m]["time_ms"] if m in k else None for m in cols}
        skipping = [t[m] for m in cols if m != "none" and t[m] is not None]
        mark = "" if not r["box"] or r["mad_to_vtk"] < MAD_LIMIT else " (over %g)" % MAD_LIMIT
        out.append("| %s | %s | %s | %s | %s | %s | %s | %.2f%s | %s |" % (
            r["row"].split()[0], r["tf"], r["size"], fmt_ms(r["vtk"]["time_ms"]),
            " | ".join(fmt_ms(t[m]) for m in cols), ratio(r["vtk"]["time_ms"], t.get(r["default_mode"]), 1) + "x",
            (ratio(r["vtk"]["time_ms"], min(skipping), 1) + "x") if skipping else DASH,
            r["mad_to_vtk"], mark, "yes" if r["modes_identical"] else "**NO**"))
    samples = ["", "Samples (M) per mode and, in brackets, samples / `samples_occupied` (the fewest "
               "samples any lossless skipping takes):", "",
               "| volume | TF | size | samples_occupied (M) | " + " | ".join(cols) + " |",
               "|---|---|---|---:|" + "---:|" * len(cols)]
    for r in results:
        occ = r["samples_occupied"]
        cells = []
        for m in cols:
            s = r["kdskip"].get(m, {}).get("samples")
            cells.append(DASH if s is None else "%s (%s)" % (fmt_m(s), ratio(s, occ)))
        samples.append("| %s | %s | %s | %s | %s |" % (r["row"].split()[0], r["tf"], r["size"], fmt_m(occ),
                                                       " | ".join(cells)))
    speed = ["", "Throughput, M samples/s (samples / frame time; `none` is the bare marching loop):", "",
             "| volume | TF | size | " + " | ".join(cols) + " |", "|---|---|---|" + "---:|" * len(cols)]
    for r in results:
        cells = []
        for m in cols:
            k = r["kdskip"].get(m)
            cells.append(DASH if not k or k.get("samples") is None else "%.0f" % (k["samples"] / k["time_ms"] / 1e3))
        speed.append("| %s | %s | %s | %s |" % (r["row"].split()[0], r["tf"], r["size"], " | ".join(cells)))
    steps = []
    if any(k.get("steps") is not None for r in results for k in r["kdskip"].values()):
        steps = ["", "Traversal steps (M, `steps` of `render --json`):", "",
                 "| volume | TF | size | " + " | ".join(cols) + " |", "|---|---|---|" + "---:|" * len(cols)]
        for r in results:
            steps.append("| %s | %s | %s | %s |" % (r["row"].split()[0], r["tf"], r["size"], " | ".join(
                fmt_m(r["kdskip"].get(m, {}).get("steps")) for m in cols)))
    return "\n".join(out + samples + speed + steps), ran


def targets(results, default):
    """How the default mode compares, counted over the rows (None: it did not run)."""
    rows = [r for r in results if default in r["kdskip"]]
    if not rows:
        return None
    d = {r["row"]: r["kdskip"][default] for r in rows}
    speedups = [r["vtk"]["time_ms"] / d[r["row"]]["time_ms"] for r in rows]
    out = ["%.1fx to %.1fx faster than VTK (4x or more on %d of %d rows)" % (
        min(speedups), max(speedups), sum(x >= 4 for x in speedups), len(rows))]
    for other in ("kdtree", "grid"):
        if other != default and all(other in r["kdskip"] for r in rows):
            out.append("at least as fast as %s on %d of %d" % (other, sum(
                d[r["row"]]["time_ms"] <= r["kdskip"][other]["time_ms"] for r in rows), len(rows)))
    with_occ = [r for r in rows if r["samples_occupied"] and d[r["row"]].get("samples") is not None]
    if with_occ:
        out.append("samples at most 1.25x samples_occupied on %d of %d" % (sum(
            d[r["row"]]["samples"] <= 1.25 * r["samples_occupied"] for r in with_occ), len(with_occ)))
    return out


def chart(args, results, modes, png):
    """Speed-up over VTK per row and mode, through `kdskip chart`."""
    series = [m for m in modes if any(m in r["kdskip"] for r in results)]
    groups = []
    for r in results:
        bars = []
        for i, m in enumerate(series):
            k = r["kdskip"].get(m)
            x = r["vtk"]["time_ms"] / k["time_ms"] if k else 0.0
            seg = [0.0] * len(series)
            seg[i] = x
            bars.append({"label": m, "segments": seg, "top": "%.1f" % x if k else DASH})
        groups.append({"label": next(row.short for row in ROWS if row.id == r["row"]), "bars": bars})
    spec = {"title": "kdskip render: speed-up over VTK's fixed-point ray caster (frame ms ratio)",
            "y_label": "VTK ms / kdskip ms", "series": series, "groups": groups}
    path = os.path.join(args.work, "chart.json")
    with open(path, "w") as f:
        json.dump(spec, f)
    p = run([args.kdskip, "chart", path, "--out", png, "--force"], "kdskip chart")
    if p.returncode != 0:
        die("kdskip chart failed: %s" % p.stderr.strip())


def write_csv(path, results):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["row", "volume", "tf", "size", "renderer", "time_ms", "samples", "samples_occupied",
                    "samples_per_occupied", "msamples_per_s", "steps", "mad_to_vtk_255", "modes_identical"])
        for r in results:
            w.writerow([r["row"], r["volume"], r["tf"], r["size"], "vtk-fixed", "%.2f" % r["vtk"]["time_ms"],
                        "", "", "", "", "", "", ""])
            for m, k in r["kdskip"].items():
                s, occ = k.get("samples"), r["samples_occupied"]
                w.writerow([r["row"], r["volume"], r["tf"], r["size"], "kdskip-" + m, "%.2f" % k["time_ms"],
                            "" if s is None else s, "" if occ is None else occ,
                            "" if s is None or not occ else "%.3f" % (s / occ),
                            "" if s is None else "%.1f" % (s / k["time_ms"] / 1e3),
                            "" if k.get("steps") is None else k["steps"],
                            "%.3f" % r["mad_to_vtk"] if m == r["default_mode"] else "",
                            "yes" if r["modes_identical"] else "no"])


def section(args, results, modes, unsupported, seconds, mach, load, chart_rel):
    table, ran = tables(results, modes)
    vtk = results[0]["vtk"]
    default = results[0]["default_mode"]
    exact = all(k["frames_exact"] for r in results for k in r["kdskip"].values())
    box_mads = [r["mad_to_vtk"] for r in results if r["box"]]
    other_mads = [r["mad_to_vtk"] for r in results if not r["box"]]
    lines = [BEGIN, "## Against VTK's CPU ray caster", "",
             "Generated by `make bench-render` (`bench/render_study.sh`); do not edit by hand. "
             "Measured %s on %s, %d cores (load average %s before the run, %s after); the whole "
             "study took %.0f s." % (mach["date"], mach["cpu"], mach["cores"], load[0], load[1], seconds), "",
             "- VTK %s `vtkFixedPointVolumeRayCastMapper` (via `%s/vtk_render.py`, %d threads: "
             "multi-threaded, 4³ min/max space leaping, early ray termination, 15-bit fixed point) "
             "against `kdskip render --skip MODE --threads %d`; same camera (%g, %g), view angle 30, "
             "step %g voxel, trilinear, no shading, opacity corrected per step."
             % (vtk["version"], os.path.relpath(args.vtk_peer, ROOT), vtk["threads"], args.threads,
                CAMERA[0], CAMERA[1], STEP),
             "- Frame ms: the median over %d rounds of the whole matrix, one after the other; in each, "
             "VTK the median of %d frames after %d untimed ones; kdskip %s." % (
                 args.rounds, args.frames, WARMUP,
                 "the same (`%s` of `render --json`)" % FRAMES_FIELD if exact else
                 "the median of `--repeat %d` (`render --json` gives only the median, so the %d "
                 "warm-up frames are among the %d)" % (WARMUP + args.frames, WARMUP, WARMUP + args.frames)),
             "- Box TFs: opacity A from LO to HI (edges %g wide, as the peer script's), grey ramp over the "
             "type's range (white for the 16-bit volumes: a ramp over 0..65535 leaves their values nearly "
             "black); kdskip gets the same function as a preset file. HI is 255 for uint8, the data's "
             "maximum for 16-bit. LO 40 (aneurism, bonsai) and 64 (engine), else from `kdskip info`'s "
             "histogram: %s. Colour TFs: [`docs/tf/`](tf/), given to VTK as ParaView "
             "presets with `--preset-range none` (the file's values, as kdskip reads them)." % (BOX_EDGE, LO_CHOICE),
             "- Default mode: `%s`%s; `\\|%s - VTK\\|` is the mean absolute difference of the RGB "
             "of its image and VTK's, in 1/255 (box TF rows: %s); \"modes identical\": every mode's image "
             "byte for byte the same as the default's." % (
                 default, "" if default == args.default_mode else
                 " (`%s` not accepted by this renderer, so today's default stands in)" % args.default_mode,
                 default, "max %.2f, limit %g" % (max(box_mads), MAD_LIMIT) if box_mads else "none ran"),
             ]
    met = targets(results, args.default_mode)
    if met:
        lines.append("- `%s` in this run: %s." % (args.default_mode, "; ".join(met)))
    if unsupported:
        lines.append("- Not accepted by this renderer, shown as %s: `--skip %s`." % (DASH, "`, `--skip ".join(unsupported)))
    missing = [f for f in (SAMPLES_FIELD, OCCUPIED_FIELD) if all(
        k.get({SAMPLES_FIELD: "samples", OCCUPIED_FIELD: "samples_occupied"}[f]) is None
        for r in results for k in r["kdskip"].values())]
    if missing:
        lines.append("- Not in this renderer's `render --json`, shown as %s: `%s`." % (DASH, "`, `".join(missing)))
    lines += ["- Rerun: `make bench-render` (or `bench/render_study.sh`; `--help` for rows, modes, frames). "
              "Raw results: [`images/render-study/results.json`](images/render-study/results.json), "
              "[`results.csv`](images/render-study/results.csv).", "", table, "",
              "![speed-up of each kdskip mode over VTK per row](%s)" % chart_rel, ""]
    if other_mads:
        lines.append("Colour TF rows: \\|%s - VTK\\| %s /255." % (default, ", ".join("%.2f" % v for v in other_mads)))
        lines.append("")
    lines.append(END)
    return "\n".join(lines)


def write_doc(text):
    doc = open(DOC).read()
    if BEGIN in doc and END in doc:
        head, rest = doc.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
        doc = head + text + tail
    else:
        doc = doc.rstrip("\n") + "\n\n" + text + "\n"
    with open(DOC, "w") as f:
        f.write(doc)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kdskip", default="build/kdskip", help="the kdskip CLI (render_study.sh passes BUILD/kdskip)")
    ap.add_argument("--list", action="store_true", help="print the rows' ids and exit")
    ap.add_argument("--rows", default=os.environ.get("ROWS", ""),
                    help="comma list: run only rows whose id (e.g. 'engine 64:255 A=1 512x512', "
                         "'bonsai docs/tf/bonsai.json 512x512') contains one of these; env ROWS")
    ap.add_argument("--quick", action="store_true", help="only the rows matching '%s' (docs untouched)" % QUICK_ROWS)
    ap.add_argument("--modes", default=",".join(env_list("MODES", MODES)), help="kdskip --skip modes; env MODES")
    ap.add_argument("--default-mode", default=os.environ.get("DEFAULT_MODE", DEFAULT_MODE),
                    help="the mode compared with VTK (falls back to %s); env DEFAULT_MODE" % FALLBACK_DEFAULT)
    ap.add_argument("--frames", type=int, default=int(os.environ.get("FRAMES", FRAMES)), help="timed frames; env FRAMES")
    ap.add_argument("--rounds", type=int, default=int(os.environ.get("ROUNDS", ROUNDS)),
                    help="run the whole matrix this many times; times are the medians over the rounds; env ROUNDS")
    ap.add_argument("--threads", type=int, default=int(os.environ.get("THREADS", os.cpu_count() or 1)),
                    help="kdskip --threads and VTK's threads (default: the cores); env THREADS")
    ap.add_argument("--data", default=os.environ.get("KDSKIP_DATA_DIR", os.path.join(ROOT, "..", "shared", "data")))
    ap.add_argument("--vtk-peer", default=os.environ.get("VTK_PEER", os.path.join(ROOT, "..", "shared", "peers", "vtk")))
    ap.add_argument("--work", default=None, help="PNGs and per-run files (default BUILD/render-study)")
    ap.add_argument("--docs", dest="docs", action="store_true", default=None,
                    help="write docs/rendering.md and docs/images/render-study/ (default: only when every row runs)")
    ap.add_argument("--no-docs", dest="docs", action="store_false")
    args = ap.parse_args()
    args.kdskip = os.path.abspath(args.kdskip)
    args.vtk_peer = os.path.abspath(args.vtk_peer)
    args.data = os.path.abspath(args.data)
    args.vtk_threads = args.threads
    if args.work is None:
        args.work = os.path.join(os.path.dirname(args.kdskip), "render-study")
    if args.list:
        print("\n".join(r.id for r in ROWS))
        return
    modes = [m for m in args.modes.split(",") if m]
    patterns = [p for p in (QUICK_ROWS if args.quick else args.rows).split(",") if p]
    rows = [r for r in ROWS if not patterns or any(p in r.id for p in patterns)]
    if not rows:
        die("no row matches %s (rows: %s)" % (",".join(patterns), "; ".join(r.id for r in ROWS)))
    if args.docs is None:
        args.docs = len(rows) == len(ROWS)
    if not os.path.isdir(args.data):
        die("the real volumes (%s) are absent; nothing to measure" % args.data)
    if args.rounds < 1:
        die("--rounds must be at least 1")

    load_before = loadavg()
    log("%d rows, modes %s, %d threads, %d frames after %d warm-up, %d round(s)" % (
        len(rows), ",".join(modes), args.threads, args.frames, WARMUP, args.rounds))
    results, unsupported, seconds = study_rounds(args, rows, modes)
    mach, load = machine(), (load_before, loadavg())

    out_dir = IMAGES if args.docs else args.work
    os.makedirs(out_dir, exist_ok=True)
    png = os.path.join(out_dir, "speedup.png")
    chart(args, results, modes, png)
    doc = {"machine": mach, "load_average": load, "seconds": seconds, "threads": args.threads,
           "frames": args.frames, "rounds": args.rounds, "warmup": WARMUP, "step": STEP, "camera": CAMERA, "modes": modes,
           "unsupported_modes": unsupported, "results": results}
    # Image paths point into the work folder, which is not published: relative to the repository.
    for r in results:
        for k in [r["vtk"]] + list(r["kdskip"].values()):
            k["png"] = os.path.relpath(k["png"], ROOT)
    with open(os.path.join(out_dir, "results.json"), "w") as f:
        json.dump(doc, f, indent=1)
    write_csv(os.path.join(out_dir, "results.csv"), results)
    text = section(args, results, modes, unsupported, seconds, mach, load,
                   os.path.relpath(png, os.path.dirname(DOC)))
    if args.docs:
        write_doc(text)
        log("wrote %s and %s" % (os.path.relpath(DOC, ROOT), os.path.relpath(out_dir, ROOT)))
    else:
        print(text)
        log("wrote %s; docs untouched (%s)" % (out_dir, "--no-docs" if len(rows) == len(ROWS) else
                                                "a subset of rows; --docs writes them anyway"))
    log("the study took %.0f s" % seconds)

    bad_mad = [r for r in results if r["box"] and r["mad_to_vtk"] >= MAD_LIMIT]
    bad_modes = [r for r in results if not r["modes_identical"]]
    for r in bad_mad:
        log("FAIL: %s: |kdskip - VTK| = %.2f/255, over %g" % (r["row"], r["mad_to_vtk"], MAD_LIMIT))
    for r in bad_modes:
        log("FAIL: %s: the skip modes' images differ" % r["row"])
    sys.exit(1 if bad_mad or bad_modes else 0)


if __name__ == "__main__":
    main()
