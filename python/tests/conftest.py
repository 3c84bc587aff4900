# SPDX-License-Identifier: Apache-2.0
"""Shared fixtures: the C++ CLI to compare with, the real volumes, test volumes."""
from __future__ import annotations

import json
import locale
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
# The release CLI `make build` makes; `make test-python` passes its path.
CLI = Path(os.environ.get("KDSKIP_CLI", REPO / "build" / "kdskip"))
# The real volumes: $KDSKIP_DATA_DIR, else ../shared/data next to the repository
# (the C++ tests read the same variable, tests/real_data.hpp).
DATA = Path(os.environ.get("KDSKIP_DATA_DIR") or REPO.parent / "shared" / "data")
# In the reason of every test skipped for want of real data; the summary counts them.
NO_DATA = "real-volume test without its data"

# The voxel dtypes kdskip reads, by name (the format tests write each).
DTYPES = ["uint8", "int8", "uint16", "int16", "int32", "float32", "float64"]

TREE_KEYS = ("grid_dims", "occupied", "root", "nodes", "leaves", "node_count", "leaf_count", "empty_removed")


@pytest.fixture(autouse=True)
def _keep_the_locale():
    """Restores the process's locale after each test: SimpleITK's DICOM series
    writer (ITK's GDCM image IO) sets it to "C", after which Python would
    read every later test's text files as ASCII."""
    saved = locale.setlocale(locale.LC_ALL)
    yield
    locale.setlocale(locale.LC_ALL, saved)


@pytest.fixture(scope="session")
def cli():
    """Runs `kdskip build ... --json` and returns the parsed output."""
    if not CLI.is_file() or not os.access(CLI, os.X_OK):
        pytest.skip(f"the C++ CLI {CLI} is not built (run `make build`, or set KDSKIP_CLI)")

    def run(*args: str) -> dict:
        out = subprocess.run([str(CLI), "build", *map(str, args), "--json"], check=True,
                             capture_output=True, text=True)
        return json.loads(out.stdout)

    return run


def need_data(path: Path) -> Path:
    """`path` (a real volume or its folder), or the end of the test: skipped
    without the data, failed if KDSKIP_REQUIRE_DATA=1 (CI) asks for it."""
    if not path.exists():
        if os.environ.get("KDSKIP_REQUIRE_DATA", "") not in ("", "0"):
            pytest.fail(f"{path} is absent (KDSKIP_REQUIRE_DATA is set)", pytrace=False)
        pytest.skip(f"{NO_DATA}: {path} is absent (set KDSKIP_DATA_DIR)")
    return path


@pytest.fixture(scope="session")
def data():
    """The directory of the real volumes (KDSKIP_DATA_DIR)."""
    return need_data(DATA)


def pytest_terminal_summary(terminalreporter):
    """Says how many real-volume tests did not run, so that a run without the
    data cannot pass for a full one."""
    missing = sum(NO_DATA in str(r.longrepr) for r in terminalreporter.stats.get("skipped", []))
    if missing:
        terminalreporter.write_line(f"kdskip: {missing} real-volume tests did not run: no data at {DATA} "
                                    "(set KDSKIP_DATA_DIR)", yellow=True, bold=True)


def cli_tree(result: dict) -> dict:
    """The tree part of the CLI's JSON, as Tree.as_dict() gives it."""
    return {k: result[k] for k in TREE_KEYS}


def blobs(shape=(37, 41, 45), seed=1, dtype=np.uint8, count=6) -> np.ndarray:
    """A sparse procedural volume [z, y, x]: soft spheres on a zero
    background with faint noise, values 0..255 scaled to `dtype`."""
    rng = np.random.default_rng(seed)
    z, y, x = np.meshgrid(*(np.arange(n, dtype=np.float64) for n in shape), indexing="ij")
    v = rng.uniform(0, 6, size=shape)
    for _ in range(count):
        c = rng.uniform(0, 1, 3) * shape
        r = rng.uniform(0.08, 0.2) * min(shape)
        d2 = ((z - c[0]) ** 2 + (y - c[1]) ** 2 + (x - c[2]) ** 2) / r**2
        v = np.maximum(v, rng.uniform(120, 255) * np.exp(-d2))
    return scale(v, dtype)


def scale(v: np.ndarray, dtype) -> np.ndarray:
    """Values 0..255 mapped into `dtype`'s range (int8: -128..127)."""
    dtype = np.dtype(dtype)
    if dtype == np.int8:
        v = v - 128
    elif dtype in (np.uint16, np.int16, np.int32):
        v = v * 100
    if dtype.kind in "iu":
        v = np.round(v)
    return v.astype(dtype)


def write_raw(directory: Path, volume: np.ndarray, stem: str = "vol") -> Path:
    """The volume as `stem_XxYxZ_type.raw`, the naming the CLI reads."""
    nz, ny, nx = volume.shape
    path = directory / f"{stem}_{nx}x{ny}x{nz}_{volume.dtype.name}.raw"
    np.ascontiguousarray(volume).astype(volume.dtype.newbyteorder("<")).tofile(path)
    return path


def ramp(shape, dtype):
    """Values over the dtype's range, extremes included (byte order and sign show)."""
    n = int(np.prod(shape))
    d = np.dtype(dtype)
    if d.kind == "f":
        v = ((np.arange(n) - n // 2) * 0.375).astype(d)
    else:
        v = (np.arange(n, dtype=np.int64) * 977 - 30000).astype(d)  # wraps for narrow types
        v[0], v[-1] = np.iinfo(d).min, np.iinfo(d).max
    return v.reshape(shape)


def run_cli(*args):
    """Runs the C++ CLI with `args`: its CompletedProcess (text, status unchecked)."""
    if not CLI.is_file():
        pytest.skip(f"the C++ CLI {CLI} is not built")
    return subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True)
