# SPDX-License-Identifier: Apache-2.0
"""The real axes of TIFF (ImageJ hyperstacks, OME-TIFF), NIfTI-1, NRRD and
.vti files: kdskip.inspect names their channel and time axes, kdskip.load
refuses them until channel= / time= pick one and then reads exactly that
volume (compared with the numpy array written, spacing included); nothing
is folded into z. Files written by tifffile and nibabel; NRRD and .vti by
hand (both are text headers)."""
from __future__ import annotations

import gzip
import struct

import numpy as np
import pytest

import kdskip
from conftest import CLI, run_cli

tifffile = pytest.importorskip("tifffile", reason="tifffile is not installed (python/setup-venv.sh installs it)")


def ramp(shape, dtype):
    n = int(np.prod(shape))
    d = np.dtype(dtype)
    if d.kind == "f":
        return ((np.arange(n) - n // 2) * 0.375).astype(d).reshape(shape)
    return (np.arange(n, dtype=np.int64) * 977 - 30000).astype(d).reshape(shape)


def axes_of(path):
    return [name for name, _ in kdskip.inspect(path)["axes"]]


def expect_refused_unpicked(path, *options):
    """load() without picking is refused, naming the options that pick."""
    with pytest.raises(ValueError) as e:
        kdskip.load(path)
    for option in options:
        assert option in str(e.value)


# --- ImageJ hyperstacks ------------------------------------------------------

@pytest.mark.parametrize("dtype", ["uint8", "uint16", "float32"])
@pytest.mark.parametrize("axes", ["ZCYX", "TZYX", "TZCYX"])
def test_imagej_hyperstack(tmp_path, dtype, axes):
    shape = {"ZCYX": (5, 2, 7, 9), "TZYX": (3, 5, 7, 9), "TZCYX": (3, 5, 2, 7, 9)}[axes]
    data = ramp(shape, dtype)
    path = tmp_path / "hyper.tif"
    tifffile.imwrite(path, data, imagej=True, resolution=(1 / 0.5, 1 / 0.5),
                     metadata={"axes": axes, "spacing": 2.0, "unit": "um"})
    info = kdskip.inspect(path)
    assert info["format"] == "TIFF (ImageJ hyperstack)"
    assert info["axes"] == [(a.lower(), n) for a, n in zip(axes, shape)]
    assert info["spacing"] == (0.5, 0.5, 2.0)
    assert any("spacing in" in line and "m" in line for line in info["details"])
    expect_refused_unpicked(path, *(["--channel"] if "C" in axes else []) + (["--time"] if "T" in axes else []))
    channels = shape[axes.index("C")] if "C" in axes else 1
    times = shape[0] if "T" in axes else 1
    for t in range(times):
        for c in range(channels):
            picked = {"channel": c} if "C" in axes else {}
            if "T" in axes:
                picked["time"] = t
            want = data
            if "T" in axes:
                want = want[t]
            if "C" in axes:
                want = want[:, c]
            array, spacing = kdskip.load(path, **picked)
            assert array.dtype == want.dtype and np.array_equal(array, want), (t, c)
            assert spacing == (0.5, 0.5, 2.0)


def test_imagej_hyperstack_cli(tmp_path):
    """The user's file: two channels, once interleaved along z without a word."""
    data = ramp((6, 2, 8, 10), "uint16")
    path = tmp_path / "two_channels.tif"
    tifffile.imwrite(path, data, imagej=True, metadata={"axes": "ZCYX"})
    r = run_cli("info", path)
    assert r.returncode == 0, r.stderr
    assert "TIFF (ImageJ hyperstack), axes z 6, c 2, y 8, x 10 (slowest first)" in r.stdout
    assert "pick one with --channel C" in r.stdout
    r = run_cli("build", path, "--alpha-range", "1:65535")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--channel" in r.stderr, r.stderr
    r = run_cli("info", path, "--channel", "1")
    assert r.returncode == 0 and "dims 10 x 8 x 6, uint16" in r.stdout, r.stderr
    r = run_cli("info", path, "--channel", "2")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--channel 2 is not one of its 2 channels" in r.stderr


def test_imagej_images_must_be_the_pages(tmp_path):
    data = ramp((4, 6, 5), "uint8")
    path = tmp_path / "lying.tif"
    tifffile.imwrite(path, data, imagej=True, metadata={"axes": "ZYX"})
    raw = path.read_bytes().replace(b"images=4", b"images=8")
    path.write_bytes(raw)
    with pytest.raises(kdskip.UnsupportedError, match="ImageJ says 8 images, the file has 4 pages"):
        kdskip.load(path)


# --- OME-TIFF ----------------------------------------------------------------

def test_ome_tiff_axes_and_mixed_units(tmp_path):
    data = ramp((4, 3, 6, 7), "uint16")  # z, c, y, x
    path = tmp_path / "cells.ome.tif"
    tifffile.imwrite(path, data, ome=True, metadata={
        "axes": "ZCYX", "PhysicalSizeX": 0.25, "PhysicalSizeXUnit": "µm", "PhysicalSizeY": 0.5,
        "PhysicalSizeYUnit": "µm", "PhysicalSizeZ": 1500, "PhysicalSizeZUnit": "nm"})
    info = kdskip.inspect(path)
    assert info["format"] == "OME-TIFF"
    assert info["axes"] == [("z", 4), ("c", 3), ("y", 6), ("x", 7)]
    assert info["spacing"] == (0.25, 0.5, 1.5)  # nm converted to µm
    assert "spacing in \u00b5m" in info["details"]
    expect_refused_unpicked(path, "--channel")
    for c in range(3):
        array, spacing = kdskip.load(path, channel=c)
        assert np.array_equal(array, data[:, c]) and spacing == (0.25, 0.5, 1.5)


@pytest.mark.parametrize("dtype", ["uint8", "int16", "float32"])
def test_ome_tiff_time_and_channels(tmp_path, dtype):
    data = ramp((2, 3, 2, 5, 6), dtype)  # t, z, c, y, x
    path = tmp_path / "tzc.ome.tif"
    tifffile.imwrite(path, data, ome=True, metadata={
        "axes": "TZCYX", "PhysicalSizeX": 2, "PhysicalSizeXUnit": "mm", "PhysicalSizeY": 2,
        "PhysicalSizeYUnit": "mm", "PhysicalSizeZ": 4, "PhysicalSizeZUnit": "mm"})
    info = kdskip.inspect(path)
    assert info["axes"] == [("t", 2), ("z", 3), ("c", 2), ("y", 5), ("x", 6)]
    assert info["spacing"] == (2.0, 2.0, 4.0) and "spacing in mm" in info["details"]
    expect_refused_unpicked(path, "--channel", "--time")
    for t in range(2):
        for c in range(2):
            array, spacing = kdskip.load(path, channel=c, time=t)
            assert array.dtype == data.dtype and np.array_equal(array, data[t, :, c])
            assert spacing == (2.0, 2.0, 4.0)


def test_ome_tiff_plain_stack_and_refusals(tmp_path):
    data = ramp((5, 6, 7), "uint8")
    path = tmp_path / "z.ome.tif"
    tifffile.imwrite(path, data, ome=True, metadata={"axes": "ZYX", "PhysicalSizeX": 0.125, "PhysicalSizeY": 0.125,
                                                     "PhysicalSizeZ": 0.5})
    array, spacing = kdskip.load(path)
    assert np.array_equal(array, data) and spacing == (0.125, 0.125, 0.5)  # µm by default
    assert axes_of(path) == ["z", "y", "x"]

    bad = tmp_path / "pixel.ome.tif"
    tifffile.imwrite(bad, data, ome=True, metadata={"axes": "ZYX", "PhysicalSizeX": 1, "PhysicalSizeXUnit": "pixel"})
    with pytest.raises(kdskip.UnsupportedError, match="PhysicalSizeXUnit 'pixel' is not a length"):
        kdskip.load(bad)
    r = run_cli("info", bad)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "'pixel'" in r.stderr

    two = tmp_path / "two.ome.tif"
    with tifffile.TiffWriter(two, ome=True) as w:
        w.write(data, metadata={"axes": "ZYX"})
        w.write(data[:2], metadata={"axes": "ZYX"})
    assert kdskip.inspect(two)["axes"] == []
    assert any("image 1" in line for line in kdskip.inspect(two)["details"])
    with pytest.raises(kdskip.UnsupportedError, match="OME-TIFF with 2 images"):
        kdskip.load(two)


# --- NIfTI-1 -----------------------------------------------------------------

nib = pytest.importorskip("nibabel", reason="nibabel is not installed (python/setup-venv.sh installs it)")


@pytest.mark.parametrize("gz", [False, True])
def test_nifti_4d_each_time_step(tmp_path, gz):
    xyzt = ramp((6, 5, 4, 3), "int16")  # nibabel's order: x, y, z, t
    img = nib.Nifti1Image(xyzt, np.diag([0.5, 0.75, 2.0, 1.0]))
    img.header.set_xyzt_units("mm", "sec")
    path = tmp_path / ("series.nii.gz" if gz else "series.nii")
    nib.save(img, path)
    info = kdskip.inspect(path)
    assert info["format"] == "NIfTI-1"
    assert info["axes"] == [("t", 3), ("z", 4), ("y", 5), ("x", 6)]
    assert info["spacing"] == (0.5, 0.75, 2.0) and "spacing in mm" in info["details"]
    expect_refused_unpicked(path, "--time")
    for t in range(3):
        array, spacing = kdskip.load(path, time=t)
        assert np.array_equal(array, xyzt[..., t].transpose(2, 1, 0)), t
        assert spacing == (0.5, 0.75, 2.0)
    with pytest.raises(ValueError, match="--time 3 is not one of its 3 time steps"):
        kdskip.load(path, time=3)
    r = run_cli("build", path, "--alpha-range", "0:100")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--time T" in r.stderr, r.stderr
    r = run_cli("info", path, "--time", "2")
    assert r.returncode == 0 and "dims 6 x 5 x 4, int16" in r.stdout, r.stderr


def test_nifti_5d_components(tmp_path):
    data = ramp((4, 3, 2, 1, 3), "float32")  # x, y, z, t = 1, 3 components (a vector field)
    img = nib.Nifti1Image(data, np.eye(4))
    img.header.set_intent("vector")
    path = tmp_path / "field.nii"
    nib.save(img, path)
    assert kdskip.inspect(path)["axes"] == [("c", 3), ("z", 2), ("y", 3), ("x", 4)]
    expect_refused_unpicked(path, "--channel")
    for c in range(3):
        assert np.array_equal(kdskip.load(path, channel=c)[0], data[:, :, :, 0, c].transpose(2, 1, 0))


def test_nifti_4d_truncated_is_refused(tmp_path):
    xyzt = ramp((4, 4, 4, 3), "uint8")
    path = tmp_path / "cut.nii"
    nib.save(nib.Nifti1Image(xyzt, np.eye(4)), path)
    path.write_bytes(path.read_bytes()[:-10])  # the last time step is cut
    with pytest.raises(ValueError, match="truncated"):
        kdskip.load(path, time=0)


# --- NRRD, written by hand ---------------------------------------------------

def nrrd(path, data_fastest_first, sizes, kinds=None, extra="", encoding="raw"):
    raw = np.ascontiguousarray(data_fastest_first).astype("<u2").tobytes()
    header = (f"NRRD0004\ntype: uint16\ndimension: {len(sizes)}\nsizes: {' '.join(map(str, sizes))}\n"
              f"endian: little\nencoding: {encoding}\n" + (f"kinds: {kinds}\n" if kinds else "") + extra + "\n")
    path.write_bytes(header.encode() + (gzip.compress(raw) if encoding == "gzip" else raw))
    return path


@pytest.mark.parametrize("encoding", ["raw", "gzip"])
def test_nrrd_time_and_interleaved_channels(tmp_path, encoding):
    # numpy order (slowest first) t, z, y, x, c: NRRD sizes fastest first c x y z t.
    data = ramp((2, 4, 5, 6, 3), "uint16")
    path = nrrd(tmp_path / "tc.nrrd", data, [3, 6, 5, 4, 2], "vector domain domain domain time",
                "space directions: none (0.5,0,0) (0,0.5,0) (0,0,2) none\n", encoding)
    info = kdskip.inspect(path)
    assert info["axes"] == [("t", 2), ("z", 4), ("y", 5), ("x", 6), ("c", 3)]
    assert info["spacing"] == (0.5, 0.5, 2.0)
    expect_refused_unpicked(path, "--channel", "--time")
    for t in range(2):
        for c in range(3):
            array, spacing = kdskip.load(path, channel=c, time=t)
            assert np.array_equal(array, data[t, ..., c]) and spacing == (0.5, 0.5, 2.0)

    plain = nrrd(tmp_path / "four.nrrd", data[:, :, :, :, 0], [6, 5, 4, 2])
    with pytest.raises(kdskip.UnsupportedError, match="4-D NRRD without kinds: say which axis is channel or time"):
        kdskip.load(plain)


# --- .vti of several components, written by hand ------------------------------

def vti_components(path, data):
    """An appended raw, uncompressed .vti of one Float32 array of data.shape[-1] components."""
    nz, ny, nx, nc = data.shape
    extent = f"0 {nx - 1} 0 {ny - 1} 0 {nz - 1}"
    raw = np.ascontiguousarray(data).astype("<f4").tobytes()
    path.write_bytes(
        (f'<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt32">\n'
         f'<ImageData WholeExtent="{extent}" Origin="0 0 0" Spacing="0.5 1 2">\n<Piece Extent="{extent}">\n<PointData>\n'
         f'<DataArray type="Float32" Name="velocity" NumberOfComponents="{nc}" format="appended" offset="0"/>\n'
         '</PointData>\n</Piece>\n</ImageData>\n<AppendedData encoding="raw">\n_').encode()
        + struct.pack("<I", len(raw)) + raw + b"\n</AppendedData>\n</VTKFile>\n")
    return path


def test_vti_components(tmp_path):
    data = ramp((3, 4, 5, 2), "float32")
    path = vti_components(tmp_path / "v.vti", data)
    assert axes_of(path) == ["z", "y", "x", "c"]
    expect_refused_unpicked(path, "--channel")
    for c in range(2):
        array, spacing = kdskip.load(path, channel=c)
        assert np.array_equal(array, data[..., c]) and spacing == (0.5, 1.0, 2.0)
