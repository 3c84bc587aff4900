# SPDX-License-Identifier: Apache-2.0
"""kdskip.load on HDF5 files written by h5py: contiguous, chunked + gzip,
shuffle + gzip, big-endian, every kdskip type, groups and several datasets
(listed, picked as FILE.h5:/path), 4-D datasets with dimension labels (time,
channels), element_size_um spacing, and refusals by name (unsupported
types, lzf, unlabelled 4-D, hostile files); arrays and spacing compared
exactly with what was written."""
from __future__ import annotations


import numpy as np
import pytest
from conftest import CLI, DTYPES, ramp, run_cli

import kdskip

h5py = pytest.importorskip("h5py", reason="h5py is not installed (python/setup-venv.sh installs it)")


@pytest.mark.parametrize("dtype", DTYPES + [">u2", ">i4", ">f8"])
@pytest.mark.parametrize("layout", [{}, {"chunks": (2, 3, 4), "compression": "gzip"},
                                    {"chunks": (3, 7, 9), "compression": "gzip", "shuffle": True, "fletcher32": True}])
def test_h5py_datasets(tmp_path, dtype, layout):
    vol = ramp((5, 7, 9), dtype)
    path = tmp_path / "v.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("volume", data=vol, **layout)
    array, spacing = kdskip.load(path)
    assert array.dtype == vol.dtype.newbyteorder("=") and np.array_equal(array, vol)
    assert spacing == (1.0, 1.0, 1.0)


def test_groups_several_datasets_and_spacing(tmp_path):
    a, b = ramp((4, 5, 6), "uint8"), ramp((3, 4, 5), "float32")
    path = tmp_path / "many.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("raw/a", data=a).attrs["element_size_um"] = [3.0, 1.25, 0.5]  # z, y, x
        f.create_dataset("seg/b", data=b)
        f.create_dataset("table", data=np.arange(10))
    info = kdskip.inspect(path)
    assert info["axes"] == [] and info["details"] == ["/raw/a (4, 5, 6) uint8", "/seg/b (3, 4, 5) float32",
                                                     "/table (10,) int64"]
    with pytest.raises(ValueError, match=r"holds 2 datasets: name one as .*many\.h5:/path \(/raw/a \(4, 5, 6\) uint8"):
        kdskip.load(path)
    array, spacing = kdskip.load(f"{path}:/raw/a")
    assert np.array_equal(array, a) and spacing == (0.5, 1.25, 3.0)
    assert np.array_equal(kdskip.load(f"{path}:seg/b")[0], b)
    with pytest.raises(FileNotFoundError, match="no such dataset; the file's datasets: /raw/a"):
        kdskip.load(f"{path}:/nothing")
    with pytest.raises(FileNotFoundError, match="is not a dataset"):
        kdskip.load(f"{path}:/raw")
    with pytest.raises(kdskip.UnsupportedError, match="1-D dataset"):
        kdskip.load(f"{path}:/table")


@pytest.mark.parametrize("labels,pick", [("tzyx", "time"), ("czyx", "channel"), ("zcyx", "channel")])
def test_labelled_4d(tmp_path, labels, pick):
    shape = {"t": 3, "c": 3, "z": 4, "y": 5, "x": 6}
    vol = ramp(tuple(shape[a] for a in labels), "uint16")
    path = tmp_path / "4d.h5"
    with h5py.File(path, "w") as f:
        d = f.create_dataset("v", data=vol, chunks=(1,) + vol.shape[1:], compression="gzip")
        for i, a in enumerate(labels):
            d.dims[i].label = a
    assert kdskip.inspect(path)["axes"] == [(a, shape[a]) for a in labels]
    with pytest.raises(ValueError, match=f"3 {pick}"):
        kdskip.load(path)
    axis = labels.index("t" if pick == "time" else "c")
    for i in range(3):
        array, _ = kdskip.load(path, **{pick: i})
        assert np.array_equal(array, np.take(vol, i, axis=axis))


def test_5d_and_unlabelled_4d(tmp_path):
    vol = ramp((2, 3, 4, 5, 6), "float32")
    path = tmp_path / "5d.h5"
    with h5py.File(path, "w") as f:
        d = f.create_dataset("v", data=vol)
        for i, a in enumerate(["time", "Channel", "z", "y", "x"]):
            d.dims[i].label = a
        f.create_dataset("u", data=vol[0])
        e = f.create_dataset("xyz", data=vol[0, 0])
        for i, a in enumerate("xyz"):
            e.dims[i].label = a
    assert np.array_equal(kdskip.load(f"{path}:/v", time=1, channel=2)[0], vol[1, 2])
    with pytest.raises(kdskip.UnsupportedError, match=r"4-D dataset without dimension labels: label its axes \(h5py: "):
        kdskip.load(f"{path}:/u")
    with pytest.raises(kdskip.UnsupportedError, match="kdskip reads z, y, x in that order"):
        kdskip.load(f"{path}:/xyz")


@pytest.mark.parametrize("dtype,name", [("uint32", "uint32"), ("int64", "int64"), ("float16", "float16"),
                                        ("bool", "bool"), ("complex64", "compound")])
def test_unsupported_types_are_refused_by_name(tmp_path, dtype, name):
    path = tmp_path / "u.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("v", data=np.zeros((2, 3, 4), dtype))
    with pytest.raises(kdskip.UnsupportedError, match=f"unsupported HDF5 type {name} "):
        kdskip.load(path)


def test_lzf_is_refused_by_name(tmp_path):
    path = tmp_path / "lzf.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("v", data=ramp((4, 5, 6), "uint8"), compression="lzf")
    with pytest.raises(kdskip.UnsupportedError, match=r"HDF5 filter 'lzf' \(id 32000\), which kdskip's libhdf5 cannot decode"):
        kdskip.load(path)


def test_hostile_files(tmp_path):
    vol = ramp((16, 16, 16), "uint16")
    path = tmp_path / "v.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("v", data=vol)
        f.create_dataset("z", data=vol, chunks=(4, 4, 4), compression="gzip")
    data = path.read_bytes()
    cut = tmp_path / "cut.h5"
    for n in (len(data) - 100, len(data) // 2, 100, 7):
        cut.write_bytes(data[:n])
        with pytest.raises(ValueError, match="not a readable HDF5 file|cannot read"):
            kdskip.load(f"{cut}:/z")
    # A huge declared dataset (h5py allocates nothing until written).
    huge = tmp_path / "huge.h5"
    with h5py.File(huge, "w") as f:
        f.create_dataset("v", shape=(256, 1024, 1024), dtype="float32", chunks=(1, 64, 64), compression="gzip")
    with pytest.raises(MemoryError, match="max memory"):
        kdskip.load(huge, max_memory="64M")
    empty = tmp_path / "empty.h5"
    with h5py.File(empty, "w") as f:  # no chunk written: no data to read
        f.create_dataset("v", shape=(64, 256, 256), dtype="float32", chunks=(1, 64, 64), compression="gzip")
    with pytest.raises(ValueError, match="truncated: .* the file holds only 0 compressed bytes"):
        kdskip.load(empty)
    out = run_cli("info", huge, "--max-memory", "64M")
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and out.stderr.startswith("kdskip: error: "), out.stderr
    cut.write_bytes(data[: len(data) // 2])
    out = run_cli("build", cut, "--alpha-range", "1:2")
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr


def test_cli_info_lists_datasets(tmp_path):
    path = tmp_path / "two.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("a", data=ramp((4, 5, 6), "uint8"))
        f.create_dataset("b/c", data=ramp((2, 3, 4), "int16"))
    out = run_cli("info", path)
    assert out.returncode == 0, out.stderr
    assert "HDF5\n  /a (4, 5, 6) uint8\n  /b/c (2, 3, 4) int16\n" in out.stdout
    out = run_cli("info", f"{path}:/b/c")
    assert out.returncode == 0 and "HDF5, axes z 2, y 3, x 4" in out.stdout, out.stderr
    out = run_cli("build", path, "--alpha-range", "1:2")
    assert out.returncode == 2 and "holds 2 datasets: name one as" in out.stderr, out.stderr


def test_loads_from_several_threads(tmp_path):
    """libhdf5 (serial) is not thread-safe: kdskip serialises its calls, and
    kdskip.load releases the GIL, so that these loads run at once."""
    from concurrent.futures import ThreadPoolExecutor

    vols = [ramp((6, 7, 8), "uint16") + i for i in range(4)]
    paths = []
    for i, v in enumerate(vols):
        paths.append(tmp_path / f"v{i}.h5")
        with h5py.File(paths[-1], "w") as f:
            f.create_dataset("v", data=v, chunks=(2, 7, 8), compression="gzip")
            f.create_dataset("w", data=v[:2])  # a second dataset: the listing runs too
    with ThreadPoolExecutor(8) as pool:
        got = list(pool.map(lambda i: kdskip.load(f"{paths[i % 4]}:/v")[0], range(64)))
    assert all(np.array_equal(g, vols[i % 4]) for i, g in enumerate(got))
