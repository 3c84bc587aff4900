# SPDX-License-Identifier: Apache-2.0
"""kdskip.load on MetaImage files written by SimpleITK (ITK's MetaIO): .mha
and .mhd + .raw, zlib-compressed (.mha, .mhd + .zraw), every kdskip type,
spacing, a 4-D image (time), a vector image (channels), a non-identity
direction (refused), and headers written by hand (LIST, a %d pattern,
hostile ones); arrays and spacing compared exactly with what was written."""
from __future__ import annotations

import os
import zlib
from pathlib import Path

import numpy as np
import pytest
from conftest import CLI, DTYPES, ramp, run_cli

import kdskip

sitk = pytest.importorskip("SimpleITK", reason="SimpleITK is not installed (python/setup-venv.sh installs it)")

SPACING = (0.5, 1.25, 3.0)  # x, y, z


def write(path: Path, vol: np.ndarray, compress=False, spacing=SPACING, **kw) -> Path:
    img = sitk.GetImageFromArray(vol, **kw)
    img.SetSpacing(spacing + (1.0,) * (img.GetDimension() - 3))
    sitk.WriteImage(img, str(path), useCompression=compress)
    return path


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("name,compress", [("v.mha", False), ("v.mhd", False), ("v.mha", True), ("v.mhd", True)])
def test_simpleitk_files(tmp_path, dtype, name, compress):
    vol = ramp((5, 7, 9), dtype)
    path = write(tmp_path / name, vol, compress)
    if name.endswith(".mhd"):  # the data beside the header
        assert (tmp_path / ("v.zraw" if compress else "v.raw")).is_file()
    array, spacing = kdskip.load(path)
    assert array.dtype == vol.dtype and np.array_equal(array, vol)
    assert spacing == SPACING
    info = kdskip.inspect(path)
    assert info["format"] == "MetaImage" and info["axes"] == [("z", 5), ("y", 7), ("x", 9)]


@pytest.mark.parametrize("compress", [False, True])
def test_4d_image_is_time(tmp_path, compress):
    steps = [ramp((4, 5, 6), "int16") + 100 * t for t in range(3)]
    img = sitk.JoinSeries([sitk.GetImageFromArray(s) for s in steps])
    img.SetSpacing(SPACING + (2.0,))
    path = tmp_path / "t.mha"
    sitk.WriteImage(img, str(path), useCompression=compress)
    assert kdskip.inspect(path)["axes"] == [("t", 3), ("z", 4), ("y", 5), ("x", 6)]
    with pytest.raises(ValueError, match="3 time steps: pick one with --time T"):
        kdskip.load(path)
    for t in range(3):
        array, spacing = kdskip.load(path, time=t)
        assert np.array_equal(array, steps[t]) and spacing == SPACING
    with pytest.raises(ValueError, match="--time 3 is not one of its 3 time steps"):
        kdskip.load(path, time=3)


@pytest.mark.parametrize("compress", [False, True])
def test_vector_image_is_channels(tmp_path, compress):
    a, b = ramp((4, 5, 6), "uint16"), ramp((4, 5, 6), "uint16")[::-1].copy()
    img = sitk.Compose(sitk.GetImageFromArray(a), sitk.GetImageFromArray(b))
    img.SetSpacing(SPACING)
    path = tmp_path / "c.mha"
    sitk.WriteImage(img, str(path), useCompression=compress)
    assert kdskip.inspect(path)["axes"] == [("z", 4), ("y", 5), ("x", 6), ("c", 2)]
    with pytest.raises(ValueError, match="2 channels: pick one with --channel C"):
        kdskip.load(path)
    for c, want in enumerate((a, b)):
        array, spacing = kdskip.load(path, channel=c)
        assert np.array_equal(array, want) and spacing == SPACING


def test_non_identity_direction_is_refused(tmp_path):
    img = sitk.GetImageFromArray(ramp((4, 5, 6), "uint8"))
    img.SetDirection((0, 1, 0, 1, 0, 0, 0, 0, 1))
    path = tmp_path / "r.mha"
    sitk.WriteImage(img, str(path))
    with pytest.raises(kdskip.UnsupportedError, match="TransformMatrix .* is not the identity: kdskip reads index space"):
        kdskip.load(path)


@pytest.mark.parametrize("dtype,met", [("uint32", "MET_UINT"), ("int64", "MET_LONG_LONG"), ("uint64", "MET_ULONG_LONG")])
def test_unsupported_types_are_refused_by_name(tmp_path, dtype, met):
    path = write(tmp_path / "u.mha", np.zeros((2, 3, 4), dtype))
    with pytest.raises(kdskip.UnsupportedError, match=f"unsupported MetaImage ElementType '{met}'"):
        kdskip.load(path)


def header(dims, met="MET_USHORT", data="LOCAL", **fields) -> bytes:
    fields = {"BinaryData": "True", **fields}
    lines = ["ObjectType = Image", f"NDims = {len(dims)}", f"DimSize = {' '.join(map(str, dims))}",
             f"ElementType = {met}"]
    lines += [f"{k} = {v}" for k, v in fields.items()]
    lines.append(f"ElementDataFile = {data}")
    return ("\n".join(lines) + "\n").encode()


def test_list_of_slices_and_pattern(tmp_path):
    vol = ramp((4, 5, 6), "uint16")
    for z in range(4):
        (tmp_path / f"s{z + 1:03d}.raw").write_bytes(vol[z].astype("<u2").tobytes())
    names = "".join(f"s{z + 1:03d}.raw\n" for z in range(4)).encode()
    (tmp_path / "list.mhd").write_bytes(header((6, 5, 4), data="LIST 2D", ElementSpacing="0.5 1.25 3") + names)
    array, spacing = kdskip.load(tmp_path / "list.mhd")
    assert np.array_equal(array, vol) and spacing == SPACING
    (tmp_path / "pattern.mhd").write_bytes(header((6, 5, 4), data="s%03d.raw 1 4 1"))
    assert np.array_equal(kdskip.load(tmp_path / "pattern.mhd")[0], vol)
    # One slice short: refused, naming the file.
    (tmp_path / "s003.raw").write_bytes(vol[2].astype("<u2").tobytes()[:-2])
    with pytest.raises(ValueError, match=r"s003\.raw: truncated"):
        kdskip.load(tmp_path / "list.mhd")
    (tmp_path / "short.mhd").write_bytes(header((6, 5, 4), data="LIST") + names[:-9])
    with pytest.raises(ValueError, match="names 3 files, DimSize needs 4"):
        kdskip.load(tmp_path / "short.mhd")


def test_big_endian_and_header_size(tmp_path):
    vol = ramp((3, 4, 5), "int16")
    (tmp_path / "be.raw").write_bytes(b"junk" * 8 + vol.astype(">i2").tobytes())
    (tmp_path / "be.mhd").write_bytes(header((5, 4, 3), "MET_SHORT", "be.raw", BinaryDataByteOrderMSB="True",
                                             HeaderSize="32"))
    assert np.array_equal(kdskip.load(tmp_path / "be.mhd")[0], vol)
    (tmp_path / "end.mhd").write_bytes(header((5, 4, 3), "MET_SHORT", "be.raw", ElementByteOrderMSB="True",
                                              HeaderSize="-1"))
    assert np.array_equal(kdskip.load(tmp_path / "end.mhd")[0], vol)


def test_hostile_files(tmp_path):
    vol = ramp((6, 7, 8), "uint8")
    good = write(tmp_path / "g.mha", vol).read_bytes()
    cut = tmp_path / "cut.mha"
    cut.write_bytes(good[:-10])
    with pytest.raises(ValueError, match="truncated"):
        kdskip.load(cut)
    packed = write(tmp_path / "z.mha", vol, compress=True).read_bytes()
    cut.write_bytes(packed[:-10])
    with pytest.raises(ValueError, match="truncated"):
        kdskip.load(cut)
    # A header that lies: far more voxels than the data holds.
    lying = tmp_path / "lying.mha"
    lying.write_bytes(header((64, 64, 64), "MET_UCHAR") + bytes(100))
    with pytest.raises(ValueError, match="truncated: file has 100 bytes"):
        kdskip.load(lying)
    lying.write_bytes(header((64, 64, 64), "MET_UCHAR", CompressedData="True") + zlib.compress(bytes(100)))
    with pytest.raises(ValueError, match="truncated: 64x64x64 uint8 needs 262144 bytes, but the file holds only"):
        kdskip.load(lying)
    # A 4-D header promising a time step more than the data holds: refused
    # whichever step is read, plain or compressed.
    steps = ramp((3, 4, 5, 6), "uint8").tobytes()
    lying.write_bytes(header((6, 5, 4, 4), "MET_UCHAR") + steps)
    with pytest.raises(ValueError, match="truncated: file has 360 bytes"):
        kdskip.load(lying, time=0)
    lying.write_bytes(header((6, 5, 4, 4), "MET_UCHAR", CompressedData="True") + zlib.compress(steps))
    with pytest.raises(ValueError, match="truncated zlib data: it holds 360 bytes, expected 480"):
        kdskip.load(lying, time=0)
    # A huge declared size: refused by the memory limit before anything is read.
    huge = tmp_path / "huge.mha"
    huge.write_bytes(header((1024, 1024, 256), "MET_FLOAT", CompressedData="True") + zlib.compress(bytes(100)))
    with pytest.raises(MemoryError, match="max memory"):
        kdskip.load(huge, max_memory="64M")
    for bad, message in [(b"NDims = 3\nDimSize = 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n", "does not give 3"),
                         (b"\x00\x01binary junk", "malformed MetaImage header line 1"),
                         (header((2, 2, 2), "MET_UCHAR", BinaryData="False") + b"0 " * 8, "BinaryData = False")]:
        lying.write_bytes(bad)
        with pytest.raises(ValueError, match=message):
            kdskip.load(lying)


def test_cli(tmp_path):
    vol = ramp((6, 7, 8), "uint16")
    path = write(tmp_path / "v.mhd", vol, compress=True)
    out = run_cli("info", path)
    assert out.returncode == 0, out.stderr
    assert "MetaImage, axes z 6, y 7, x 8" in out.stdout and "spacing 0.5 1.25 3" in out.stdout
    huge = tmp_path / "huge.mha"
    huge.write_bytes(header((1024, 1024, 256), "MET_FLOAT", CompressedData="True") + zlib.compress(bytes(100)))
    cut = tmp_path / "cut.mhd"
    cut.write_bytes(header((8, 7, 6), "MET_USHORT", "v.zraw", CompressedData="True"))
    (tmp_path / "v.zraw").write_bytes((tmp_path / "v.zraw").read_bytes()[:-20])
    for args in [("info", huge, "--max-memory", "64M"), ("info", cut)]:
        out = run_cli(*args)
        assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
        assert out.stderr.startswith("kdskip: error: ") and ("max memory" in out.stderr or "truncated" in out.stderr), out.stderr
