#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Fetches the real volumes the tests, benchmarks and docs use, or checks a
folder of them: every file's size and SHA-256 against the table below (the
checksums of the project's reference copies). docs/data.md shows the same
table with links.

    scripts/fetch-data.py                 # download what is missing into $KDSKIP_DATA_DIR or data/
    scripts/fetch-data.py --dir DIR       # ... into DIR
    scripts/fetch-data.py --dry-run       # say what would be downloaded, from where
    scripts/fetch-data.py --verify        # check the files there; download nothing
                                          # (exit 77 if the folder is absent)
    scripts/fetch-data.py --only aneurism_256x256x256_uint8.raw ...

Files come as raw downloads, or as gzipped NIfTI-1 files whose voxels are
taken as they are (the header says where they start). The volumes that were
converted from other formats (VTK legacy, SLC, NumPy archives, DICOM) have
no automatic download: their origin is listed, and --verify checks a copy
made by hand. A download whose checksum differs is removed and reported
(exit status 1); nothing is kept half-written. Uses the Python standard
library only.
"""
from __future__ import annotations

import argparse
import gzip
import hashlib
import os
import struct
import sys
import tempfile
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OPEN_SCIVIS = "https://klacansky.com/open-scivis-datasets"
NEUROLABUSC = "https://github.com/neurolabusc/VolumeRenderingData/raw/HEAD"

# file, size in bytes, SHA-256, how to get it ("raw" or "nifti.gz" and a URL,
# or None: by hand), origin.
VOLUMES = [
    ("aneurism_256x256x256_uint8.raw", 16777216,
     "2826a66db406f19bdd9e38cfe42a80b861fbce34a947c24ce511f07f1c160b83",
     ("raw", f"{OPEN_SCIVIS}/aneurism/aneurism_256x256x256_uint8.raw"), "Open SciVis (Philips Research)"),
    ("bonsai_hazeremoved_256x256x256_uint8.raw", 16777216,
     "d5c346c6c7507e88ba2bb93700d1223188f0566a93956ede73ea2df9559c2e4e",
     ("nifti.gz", f"{NEUROLABUSC}/OpenSciVis/bonsai.nii.gz"), "neurolabusc/VolumeRenderingData (Open SciVis bonsai, haze removed)"),
    ("engine_256x256x128_uint8.raw", 8388608,
     "0824611d5656143ee2d6fb4ad5cec3b6f64e1736b34e66217f5375da9fb63575",
     ("nifti.gz", f"{NEUROLABUSC}/OpenSciVis/engine.nii.gz"), "neurolabusc/VolumeRenderingData (Open SciVis engine)"),
    ("csafe_heptane_302x302x302_uint8.raw", 27543608,
     "de7d3be08a2d553a62f77ca4614a55e844424b4bf87bb2b8d692df35a031d7af",
     ("nifti.gz", f"{NEUROLABUSC}/OpenSciVis/heptane.nii.gz"), "neurolabusc/VolumeRenderingData (Open SciVis heptane)"),
    ("fuel_cropped_64x33x32_uint8.raw", 67584,
     "ea73d22cc91396d4172c5b6f07bd7fc94af15e9493620005451ca73c739b7bea",
     ("nifti.gz", f"{NEUROLABUSC}/OpenSciVis/fuel.nii.gz"), "neurolabusc/VolumeRenderingData (Open SciVis fuel, cropped)"),
    ("mri_head_256x256x256_uint8.raw", 16777216,
     "772f4379f558967fd32656e9b2bdc4e25c81327d5d842c698c2c4ac1f1dba8d8", None, "vispy/demo-data brain/mri.npz"),
    ("stent_ct_128x128x256_int16.raw", 8388608,
     "8431cfdc59600c1a6e2b68adeac61a8535d01cfdba236150b92101f984454da1", None, "vispy/demo-data volume/stent.npz"),
    ("lidc2_ct_chest_256x256x133_uint8.raw", 8716288,
     "d697a46dadafc1b2e08b9c088e7e78b905c3ddfa602f397992f54cd593ec8b25", None, "Kitware/vtk-js Data/volume/LIDC2.vti"),
    ("vs_t1_mr_512x512x120_uint16.raw", 62914560,
     "9fc3973be4f83eafe4db691f98c8ccf474a9fe914bea66abb6589ed523361fae", None, "niivue/niivue-demo-images dicom/ (120 slices)"),
    ("neghip_66x66x66_uint8.raw", 287496,
     "a8032bb45132a1a87a0ef5989c37f7946fa42846c6016af5dddbbdb6fd3ec4cc", None, "pyvista/vtk-data neghip.slc"),
    ("hydrogen_64x64x64_float32.raw", 1048576,
     "789756a94c4e8b43d04f7f89455f568d2fdb8dcb2d2170b75e078edc1b56d0b2", None, "pyvista/vtk-data hydrogen.vti"),
    ("ironprot_68x68x68_uint8.raw", 314432,
     "e55377a16495bebf926293ad9b79205b6c47ce45f73186dfeb79c980de58899f", None, "pyvista/vtk-data ironProt.vtk"),
    ("headsq_ct_64x64x93_int16.raw", 761856,
     "35b0a0101e612dc83ff56295b09e1ac95c8462198def11a8db1297f8aed3e5f6", None, "pyvista/vtk-data headsq/quarter"),
    ("head_mr_48x62x42_uint8.raw", 124992,
     "714ff5b2db59d3867675d0f2419c24a71ed234985b39dc1ea83ee7d72110de4b", None, "pyvista/vtk-data HeadMRVolume"),
    ("nut_68x41x59_uint8.raw", 164492,
     "26996431ccf4e915cdfb08eda323aa13464a43deca96f8c8336d5d70addb4cd8", None, "pyvista/vtk-data nut.slc"),
    ("bolt_70x123x66_uint8.raw", 568260,
     "a162f0550b4b6682190fce5d1fe7b3bb0164aab412e3c4b82ebe3d3c0b5af920", None, "pyvista/vtk-data bolt.slc"),
    ("carotid_flow_76x49x45_float32.raw", 670320,
     "9a675d4040f6ce60e8b37deda7d615912c1567c9a2d9d82e9ea5c5fcb03d8d54", None, "pyvista/vtk-data carotid.vtk"),
    ("avg152t1_91x109x91_uint8.raw", 902629,
     "89555fdff914cd872026a217627d45b7d2bd6abdf0677415cb0f1c7beb665cb2", None, "pyvista/vtk-data avg152T1_RL_nifti"),
    ("tooth_103x94x161_uint16.raw", 3117604,
     "0149b5fa6dc38d5314bae74f2644b4f76b6da98129b0156a967960b450735a74", None, "CIBC-Internal/Seg3DData test/small_volumes"),
]


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def check(path: Path, size: int, digest: str) -> str | None:
    """None if the file is the one in the table, else what is wrong."""
    if not path.is_file():
        return "missing"
    if path.stat().st_size != size:
        return f"size {path.stat().st_size}, expected {size}"
    if sha256(path) != digest:
        return "SHA-256 differs from the table's"
    return None


def nifti_voxels(data: bytes, size: int) -> bytes:
    """The voxel bytes of a NIfTI-1 file (either byte order; stored as they are)."""
    if len(data) < 352:
        raise ValueError("too short for a NIfTI-1 header")
    for order in "<>":
        if struct.unpack(order + "i", data[:4])[0] == 348:
            offset = int(struct.unpack(order + "f", data[108:112])[0])
            break
    else:
        raise ValueError("not a NIfTI-1 file")
    if offset < 348 or offset + size > len(data):
        raise ValueError(f"voxels at {offset} do not fit the file of {len(data)} bytes")
    return data[offset:offset + size]


def download(url: str) -> bytes:
    with urllib.request.urlopen(url, timeout=120) as r:  # noqa: S310 (fixed https URLs)
        return r.read()


def fetch(dest: Path, size: int, digest: str, how: tuple[str, str]) -> str | None:
    kind, url = how
    data = download(url)
    if kind == "nifti.gz":
        data = nifti_voxels(gzip.decompress(data), size)
    # Written beside the target and renamed only once it checks out.
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", dir=dest.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        problem = check(Path(tmp), size, digest)
        if problem is None:
            os.replace(tmp, dest)
        return problem
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def main() -> int:
    default_dir = os.environ.get("KDSKIP_DATA_DIR") or str(REPO / "data")
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--dir", default=default_dir, help=f"the data folder (default: $KDSKIP_DATA_DIR or data/; now {default_dir})")
    p.add_argument("--verify", action="store_true", help="check the files in the folder; download nothing")
    p.add_argument("--dry-run", action="store_true", help="say what would be downloaded; download nothing")
    p.add_argument("--only", nargs="+", metavar="FILE", help="these files of the table only")
    p.add_argument("--require-all", action="store_true", help="with --verify: a missing file is an error too")
    p.add_argument("--markdown", action="store_true", help="print the table as docs/data.md shows it")
    args = p.parse_args()
    if args.markdown:
        print("| file | bytes | SHA-256 | download | origin |\n|---|---:|---|---|---|")
        for name, size, digest, how, origin in VOLUMES:
            link = f"[{how[0]}]({how[1]})" if how else "by hand"
            print(f"| `{name}` | {size:,} | `{digest}` | {link} | {origin} |")
        return 0

    table = {v[0]: v for v in VOLUMES}
    names = args.only or list(table)
    unknown = [n for n in names if n not in table]
    if unknown:
        print(f"fetch-data: unknown file(s) {', '.join(unknown)}; known: {', '.join(table)}", file=sys.stderr)
        return 2
    folder = Path(args.dir)
    if args.verify and not folder.is_dir():
        # 77: "skipped" to ctest (tests/CMakeLists.txt), unless the data are required.
        required = os.environ.get("KDSKIP_REQUIRE_DATA", "") not in ("", "0")
        # (The marker cmake/missing_data.sh counts.)
        print(f"kdskip: real-volume test without its data: {folder} is not a folder; nothing to verify")
        return 1 if required else 77
    failures = missing = 0
    for name in names:
        _, size, digest, how, origin = table[name]
        dest = folder / name
        problem = check(dest, size, digest) if dest.exists() else "missing"
        if problem is None:
            print(f"ok       {name}")
            continue
        if args.verify or args.dry_run or how is None:
            if problem == "missing":
                missing += 1
                where = f"from {how[1]}" if how else f"no download: convert by hand from {origin}"
                print(f"missing  {name} ({where})")
            else:
                failures += 1
                print(f"BAD      {name}: {problem}")
            continue
        if problem != "missing":
            print(f"BAD      {name}: {problem}; not replaced (remove it to download it again)")
            failures += 1
            continue
        folder.mkdir(parents=True, exist_ok=True)
        print(f"fetching {name} from {how[1]}", flush=True)
        try:
            problem = fetch(dest, size, digest, how)
        except (OSError, ValueError, EOFError) as e:
            problem = f"download failed: {e}"
        if problem:
            failures += 1
            print(f"BAD      {name}: {problem}")
        else:
            print(f"ok       {name}")
    if not args.verify and not args.dry_run and Path(args.dir).resolve() != Path(default_dir).resolve():
        print(f"fetch-data: run the tests on these with KDSKIP_DATA_DIR={folder.resolve()} make test")
    if failures or (args.require_all and missing):
        print(f"fetch-data: {failures} bad, {missing} missing", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
