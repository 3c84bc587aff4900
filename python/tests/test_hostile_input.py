# SPDX-License-Identifier: Apache-2.0
"""Issue 12's hostile inputs through the Python API: each one is read
correctly or raises a clear exception of the documented type (never a
RecursionError, OverflowError or "incompatible function arguments")."""
from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np
import pytest
from conftest import blobs

import kdskip

VOL = blobs(shape=(8, 9, 10))


def _deep_list(depth: int) -> list:
    x: list = []
    for _ in range(depth):
        x = [x]
    return x


def test_deeply_nested_preset_is_a_value_error():
    with pytest.raises(ValueError, match="nested too deeply"):
        kdskip.transfer_function(_deep_list(100_000))
    with pytest.raises(ValueError, match="nested too deeply"):
        kdskip.build(VOL, tf={"Points": _deep_list(100_000)})
    # within Python's recursion limit: the library's own depth limit
    with pytest.raises(ValueError, match="nested deeper than 64 levels") as e:
        kdskip.transfer_function(_deep_list(200))
    assert e.value.code == "format"


def test_deeply_nested_preset_file_is_a_value_error(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000)
    with pytest.raises(ValueError, match="nested deeper than 64 levels"):
        kdskip.transfer_function(path)


def test_preset_text_with_a_nul_is_refused():
    with pytest.raises(ValueError, match="NUL byte"):
        kdskip.TransferFunction.parse_paraview('[{"Points": [0, 1, 0.5, 0]}]\0junk')


def test_alpha_range_beyond_the_doubles_is_infinite():
    tree = kdskip.build(VOL, alpha_range=(-10**400, 10**400))
    assert tree == kdskip.build(VOL, alpha_range=(float("-inf"), float("inf")))
    assert tree == kdskip.build(VOL, alpha_range=(0, 255))
    assert kdskip.build(VOL, alpha_range=(10**400, 10**401)).root is None
    with pytest.raises(ValueError, match="LO must not exceed HI"):
        kdskip.build(VOL, alpha_range=(10**400, -10**400))
    with pytest.raises(ValueError, match="need finite lo < hi"):
        kdskip.transfer_function((np.ones((2, 4)), (0, 10**400)))


def _write_named(directory: Path, name: bytes, array: np.ndarray) -> bytes:
    path = os.path.join(os.fsencode(directory), name)
    with open(path, "wb") as f:
        f.write(array.tobytes())
    return path


def test_paths_that_are_not_utf8_open(tmp_path):
    array = (np.arange(4 * 4 * 4) % 7).astype(np.uint8).reshape(4, 4, 4)
    try:
        raw = _write_named(tmp_path, b"caf\xe9_4x4x4_uint8.raw", array)  # Latin-1, not UTF-8
    except OSError:
        pytest.skip("this file system refuses names that are not UTF-8")
    as_str = os.fsdecode(raw)  # "caf\udce9...", as os.listdir gives it
    for path in (raw, as_str, Path(as_str)):
        loaded, spacing = kdskip.load(path)
        np.testing.assert_array_equal(loaded, array)
    tree = kdskip.build(array, alpha_range=(3, 6))
    saved = os.path.join(os.fsencode(tmp_path), b"tr\xff.kdtree")
    tree.save(saved)
    assert kdskip.load_tree(os.fsdecode(saved)) == tree
    tf_path = os.path.join(os.fsencode(tmp_path), b"tf\xff.json")
    with open(tf_path, "w") as f:
        f.write('[{"Points": [3, 1, 0.5, 0, 6, 1, 0.5, 0]}]')
    assert kdskip.build(array, tf=Path(os.fsdecode(tf_path))) == kdskip.build(array, tf=tf_path)
    # an error names such a file readably (its byte escaped), not a UnicodeDecodeError
    with pytest.raises(FileNotFoundError, match=r"missing\\xff"):
        kdskip.load(os.path.join(os.fsencode(tmp_path), b"missing\xff_4x4x4_uint8.raw"))


def test_path_with_a_nul_is_a_clear_value_error():
    for call in (lambda: kdskip.load("vol\0_4x4x4_uint8.raw"), lambda: kdskip.load_tree(b"t\0.kdtree"),
                 lambda: kdskip.transfer_function("tf\0.json")):
        with pytest.raises(ValueError, match="a path cannot contain a NUL byte") as e:
            call()
        assert e.value.code == "argument"


def test_wrong_path_type_is_a_type_error():
    with pytest.raises(TypeError):
        kdskip.load(42)


def test_render_spacing_that_overflows_is_refused():
    with pytest.raises(ValueError, match="outside the supported range"):
        kdskip.render(VOL, alpha_range=(1, 255), spacing=(1e307,) * 3, size=(8, 8))
    with pytest.raises(ValueError, match="not a positive finite number"):
        kdskip.Renderer(VOL, spacing=(1, float("inf"), 1))


def test_nrrd_spacing_that_overflows_is_refused(tmp_path):
    path = tmp_path / "huge.nrrd"
    path.write_bytes(b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
                     b"spacings: 1e308 1e308 1e308\n\n" + bytes(8))
    with pytest.raises(ValueError, match="outside the supported range"):
        kdskip.load(path)


# --- NIfTI scl_slope / scl_inter --------------------------------------------

_NIFTI_CODES = {np.uint8: 2, np.int8: 256, np.int16: 4, np.uint16: 512, np.int32: 8, np.float32: 16, np.float64: 64}


def _nifti_bytes(array: np.ndarray, slope: float, inter: float) -> bytes:
    """A little-endian NIfTI-1 file of `array` ([z, y, x]) with scl_slope/inter."""
    header = bytearray(352)
    nz, ny, nx = array.shape
    struct.pack_into("<i", header, 0, 348)
    struct.pack_into("<8h", header, 40, 3, nx, ny, nz, 1, 1, 1, 1)
    struct.pack_into("<2h", header, 70, _NIFTI_CODES[array.dtype.type], array.dtype.itemsize * 8)
    struct.pack_into("<4f", header, 76, 1, 1, 1, 1)
    struct.pack_into("<3f", header, 108, 352, slope, inter)
    header[344:348] = b"n+1\0"
    return bytes(header) + array.astype(array.dtype.newbyteorder("<")).tobytes()


def _numpy_scaled(raw: np.ndarray, slope: float, inter: float) -> np.ndarray:
    """nibabel's values (double arithmetic on the float32 header fields), as
    kdskip stores them: float32 where that holds every raw value of the type
    and the scaled range, else float64."""
    value = raw.astype(np.float64) * float(np.float32(slope)) + float(np.float32(inter))
    narrow = raw.dtype in (np.uint8, np.int8, np.int16, np.uint16, np.float32)
    if narrow and raw.dtype.kind in "iu":
        info = np.iinfo(raw.dtype)
        ends = np.array([info.min, info.max], np.float64) * float(np.float32(slope)) + float(np.float32(inter))
        narrow = bool(np.all(np.abs(ends) <= np.finfo(np.float32).max))
    return value.astype(np.float32) if narrow else value


@pytest.mark.parametrize("dtype", [np.uint8, np.int8, np.int16, np.uint16, np.int32, np.float32, np.float64])
def test_nifti_scaling_matches_numpy(tmp_path, dtype):
    rng = np.random.default_rng(5)
    info = np.iinfo(dtype) if np.issubdtype(dtype, np.integer) else None
    raw = (rng.integers(info.min, info.max, (3, 4, 5), endpoint=True) if info else rng.normal(0, 100, (3, 4, 5)))
    raw = raw.astype(dtype)
    path = tmp_path / "s.nii"
    path.write_bytes(_nifti_bytes(raw, 0.37, -12.5))
    got, _ = kdskip.load(path)
    want = _numpy_scaled(raw, 0.37, -12.5)
    assert got.dtype == want.dtype
    np.testing.assert_array_equal(got, want)


def test_nifti_slope_two_inter_thousand(tmp_path):
    raw = np.arange(64, dtype=np.uint8).reshape(4, 4, 4) * 4
    path = tmp_path / "s.nii"
    path.write_bytes(_nifti_bytes(raw, 2, 1000))
    got, _ = kdskip.load(path)
    assert got.dtype == np.float32
    assert (got.min(), got.max()) == (1000, 1000 + 2 * 252)
    assert kdskip.build(got, alpha_range=(1000, 1510)).occupied == 64
    path.write_bytes(_nifti_bytes(raw, 0, 1000))  # slope 0: unscaled
    np.testing.assert_array_equal(kdskip.load(path)[0], raw)


@pytest.mark.parametrize("dtype", [np.uint8, np.int16, np.int32, np.float32, np.float64])
@pytest.mark.parametrize("slope, inter", [(2.0, 1000.0), (0.1, -3.3), (1.0, 0.5), (0.0, 7.0), (1e35, 0.0)])
def test_nifti_scaling_matches_nibabel(tmp_path, dtype, slope, inter):
    nib = pytest.importorskip("nibabel")
    rng = np.random.default_rng(7)
    raw = rng.integers(0, 120, (4, 5, 6)).astype(dtype)  # [x, y, z] for nibabel
    image = nib.Nifti1Image(raw, np.eye(4))
    image.header.set_data_dtype(dtype)
    path = tmp_path / "nib.nii"
    image.to_filename(path)
    # nibabel's writer sets its own scale factors; put ours in the file
    with open(path, "r+b") as f:
        f.seek(112)
        f.write(struct.pack("<2f", slope, inter))
    back = nib.load(path)
    assert back.get_data_dtype() == np.dtype(dtype)
    np.testing.assert_array_equal(back.dataobj.get_unscaled(), raw)
    want = np.asanyarray(back.dataobj)  # [x, y, z]
    got, _ = kdskip.load(path)  # [z, y, x]
    if slope == 0.0:
        assert got.dtype == want.dtype == np.dtype(dtype)  # unscaled
    else:  # nibabel's values, float32 where that holds the raw type exactly
        assert got.dtype == _numpy_scaled(raw, slope, inter).dtype
    np.testing.assert_array_equal(got, want.transpose(2, 1, 0).astype(got.dtype))
    np.testing.assert_array_equal(got, _numpy_scaled(raw, slope, inter).transpose(2, 1, 0)
                                  if slope != 0.0 else raw.transpose(2, 1, 0))


def _tiny_tiff(width: int, height: int, data: bytes) -> bytes:
    """A little-endian one-strip 8-bit TIFF whose header claims width x height."""
    tags = [(256, 4, width), (257, 4, height), (258, 3, 8), (259, 3, 1), (262, 3, 1),
            (273, 4, 8 + 2 + 12 * 9 + 4), (277, 3, 1), (278, 4, height), (279, 4, len(data))]
    ifd = struct.pack("<H", len(tags)) + b"".join(
        struct.pack("<HHI", tag, kind, 1) + (struct.pack("<HH", value, 0) if kind == 3 else struct.pack("<I", value))
        for tag, kind, value in tags) + struct.pack("<I", 0)
    return b"II*\0" + struct.pack("<I", 8) + ifd + data


def _peak_rss_of_load(path: Path, max_memory: str | None) -> tuple[str, int]:
    """kdskip.load in a fresh interpreter: the error's type and message, and its peak RSS in KiB."""
    import subprocess
    import sys
    code = (
        "import resource, sys, kdskip\n"
        "base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "try:\n"
        f"    kdskip.load(sys.argv[1]{'' if max_memory is None else ', max_memory=' + repr(max_memory)})\n"
        "    print('loaded')\n"
        "except Exception as e:\n"
        "    print(type(e).__name__ + ': ' + str(e))\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base)\n"
    )
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, check=True).stdout
    message, grown = out.strip().rsplit("\n", 1)
    return message, int(grown)


@pytest.mark.parametrize("max_memory", ["64M", None])
def test_tiff_and_vti_declaring_gigabytes_stay_within_the_limit(tmp_path, max_memory):
    """Issue 25: the TIFF and .vti readers took gigabytes from files of a few hundred bytes."""
    tif = tmp_path / "claim.tif"
    tif.write_bytes(_tiny_tiff(60000, 60000, bytes(16)))  # 3.6 GB declared
    vti = tmp_path / "claim.vti"
    vti.write_bytes(
        b'<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64">'
        b'<ImageData WholeExtent="0 2999 0 999 0 999" Origin="0 0 0" Spacing="1 1 1"><Piece Extent="0 2999 0 999 0 999">'
        b'<PointData><DataArray type="UInt8" Name="v" format="appended" offset="0"/></PointData></Piece></ImageData>'
        b'<AppendedData encoding="raw">_' + struct.pack("<Q", 3_000_000_000) + b"0123456789</AppendedData></VTKFile>\n")
    for path in (tif, vti):
        message, grown_kib = _peak_rss_of_load(path, max_memory)
        assert message.startswith(("MemoryError", "ValueError")), message
        assert "memory limit of 64.0 MiB" in message or "truncated" in message, message
        assert grown_kib < 64 * 1024, (path.name, message, grown_kib)
