# SPDX-License-Identifier: Apache-2.0
"""kdskip.load: raw (named, gzipped, explicit dims), NRRD spacing, real data."""
from __future__ import annotations

import gzip

import numpy as np
import pytest
from conftest import blobs, need_data, write_raw

import kdskip


@pytest.mark.parametrize("dtype", [d.name for d in kdskip.DTYPES])
def test_load_named_raw(tmp_path, dtype):
    vol = blobs(shape=(7, 6, 5), dtype=dtype)
    array, spacing = kdskip.load(write_raw(tmp_path, vol))
    assert array.dtype == vol.dtype and array.shape == (7, 6, 5)
    assert np.array_equal(array, vol, equal_nan=True)
    assert spacing == (1.0, 1.0, 1.0)
    assert array.flags.c_contiguous and array.flags.writeable
    array[0, 0, 0] = 1  # the array owns its memory


def test_load_gzip_and_explicit_dims(tmp_path):
    vol = blobs(shape=(9, 8, 7), dtype=np.int16)
    gz = tmp_path / "v_7x8x9_int16.raw.gz"
    gz.write_bytes(gzip.compress(vol.tobytes()))
    assert np.array_equal(kdskip.load(gz)[0], vol)
    plain = tmp_path / "anything.bin"
    plain.write_bytes(vol.tobytes())
    array, _ = kdskip.load(plain, dims=(7, 8, 9), dtype=np.int16)
    assert np.array_equal(array, vol)
    assert np.array_equal(kdskip.load(str(plain), dims=[7, 8, 9], dtype="int16")[0], vol)


def test_load_nrrd_spacing(tmp_path):
    vol = blobs(shape=(4, 3, 5), dtype=np.float32)
    path = tmp_path / "v.nrrd"
    header = ("NRRD0004\ntype: float\ndimension: 3\nsizes: 5 3 4\nspacings: 0.5 1.5 2\n"
              "endian: little\nencoding: raw\n\n")
    path.write_bytes(header.encode() + vol.astype("<f4").tobytes())
    array, spacing = kdskip.load(path)
    assert np.array_equal(array, vol)
    assert spacing == (0.5, 1.5, 2.0)  # x, y, z


def test_load_real(data):
    path = need_data(data / "head_mr_48x62x42_uint8.raw")
    array, spacing = kdskip.load(path)
    assert array.shape == (42, 62, 48)
    assert np.array_equal(array, np.fromfile(path, np.uint8).reshape(42, 62, 48))


def test_load_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such file"):
        kdskip.load(tmp_path / "missing_4x4x4_uint8.raw")
    with pytest.raises(OSError, match="is a directory") as e:
        kdskip.load(tmp_path)
    assert e.value.code == "io"
    short = tmp_path / "short_4x4x4_uint8.raw"
    short.write_bytes(b"\0" * 10)
    with pytest.raises(ValueError, match="truncated"):
        kdskip.load(short)
    noname = tmp_path / "noname.raw"
    noname.write_bytes(b"\0" * 64)
    with pytest.raises(ValueError, match="cannot tell the dims"):
        kdskip.load(noname)
    for half in (dict(dims=(4, 4, 4)), dict(dtype=np.uint8)):  # the library's rule
        with pytest.raises(ValueError, match="^load: dims and dtype go together: give both or neither$") as e:
            kdskip.load(noname, **half)
        assert e.value.code == "argument"
    with pytest.raises(ValueError, match="dims"):
        kdskip.load(noname, dims=(4, 4), dtype=np.uint8)
    with pytest.raises(TypeError, match="unsupported dtype"):
        kdskip.load(noname, dims=(2, 2, 2), dtype=np.uint64)
    with pytest.raises(ValueError):
        kdskip.load(noname, dims=(0, 4, 4), dtype=np.uint8)


def test_load_max_memory(tmp_path):
    vol = blobs(shape=(16, 16, 16), dtype=np.uint8)
    path = write_raw(tmp_path, vol)
    assert np.array_equal(kdskip.load(path, max_memory=4096)[0], vol)
    assert np.array_equal(kdskip.load(path, max_memory="4K")[0], vol)
    with pytest.raises(MemoryError, match="needs 4.0 KiB, more than the memory limit of 1.0 KiB"):
        kdskip.load(path, max_memory="1k")
    with pytest.raises(ValueError, match="not a size"):
        kdskip.load(path, max_memory="lots")
    with pytest.raises(ValueError, match="positive"):
        kdskip.load(path, max_memory=0)
    with pytest.raises(TypeError):
        kdskip.load(path, max_memory=1.5)


def test_load_large_file_is_a_private_copy(tmp_path):
    # Large enough to be memory-mapped: the array is writable and writes
    # never reach the file (copy-on-write).
    vol = blobs(shape=(8, 256, 512), dtype=np.uint16)
    path = write_raw(tmp_path, vol)
    before = path.read_bytes()
    array, _ = kdskip.load(path)
    assert np.array_equal(array, vol)
    array[:] = 7
    del array
    assert path.read_bytes() == before


def test_inspect_tells_the_axes_without_reading(tmp_path):
    vol = blobs(shape=(7, 6, 5), dtype=np.uint16)
    path = write_raw(tmp_path, vol)
    info = kdskip.inspect(path)
    assert info == {"format": "raw volume", "axes": [("z", 7), ("y", 6), ("x", 5)], "dtype": "uint16",
                    "spacing": (1.0, 1.0, 1.0), "details": []}
    short = tmp_path / "short_4x4x4_uint8.raw"  # inspect reads the header (here: the name) only; load reads all
    short.write_bytes(b"\0" * 10)
    assert kdskip.inspect(short)["axes"] == [("z", 4), ("y", 4), ("x", 4)]
    with pytest.raises(ValueError, match="truncated"):
        kdskip.load(short)


def test_spacing_channel_and_time_keywords(tmp_path):
    vol = blobs(shape=(7, 6, 5), dtype=np.uint8)
    path = write_raw(tmp_path, vol)
    array, spacing = kdskip.load(path, spacing=(0.5, 0.25, 4))
    assert spacing == (0.5, 0.25, 4.0) and np.array_equal(array, vol)
    assert np.array_equal(kdskip.load(path, channel=0, time=0)[0], vol)
    with pytest.raises(ValueError, match=r"--channel 1: the file has one channel only \(axes z 7, y 6, x 5"):
        kdskip.load(path, channel=1)
    with pytest.raises(ValueError, match="time must be >= 0"):
        kdskip.load(path, time=-1)
    with pytest.raises(ValueError, match="spacing must be"):
        kdskip.load(path, spacing=(1, 2))
    with pytest.raises(ValueError, match="spacing 0 on axis y"):
        kdskip.load(path, spacing=(1, 0, 2))
    with pytest.raises(TypeError, match="series must be"):
        kdskip.load(path, series=1.5)


def test_unknown_formats_are_refused_by_name(tmp_path):
    legacy = tmp_path / "head.vtk"
    legacy.write_text("# vtk DataFile Version 3.0\n")
    with pytest.raises(kdskip.UnsupportedError, match=r"unsupported volume format '.vtk'; kdskip reads raw"):
        kdskip.load(legacy)
    (tmp_path / "empty").mkdir()
    with pytest.raises(OSError, match="directory without TIFF slices, DICOM files or a Zarr store"):
        kdskip.load(tmp_path / "empty")
