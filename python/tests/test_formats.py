# SPDX-License-Identifier: Apache-2.0
"""kdskip.load on TIFF stacks written by tifffile and on .vti files written by
VTK itself (vtkXMLImageDataWriter, through a Python that has the `vtk`
module: Debian's python3-vtk9, or $KDSKIP_VTK_PYTHON) in every data mode, and
the array= keyword; compared with the numpy arrays exactly."""
from __future__ import annotations

import os
import shutil
import struct
import subprocess
import textwrap
import zlib
from pathlib import Path

import numpy as np
import pytest

from conftest import DTYPES, ramp

import kdskip

tifffile = pytest.importorskip("tifffile", reason="tifffile is not installed (python/setup-venv.sh installs it)")


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("layout", [{}, {"compression": "zlib"}, {"tile": (16, 16), "compression": "zlib"},
                                    {"byteorder": ">"}])
def test_tiff_multipage(tmp_path, dtype, layout):
    vol = ramp((5, 21, 18), dtype)  # (nz, ny, nx): one page per z
    path = tmp_path / "stack.tif"
    tifffile.imwrite(path, vol, photometric="minisblack", **layout)
    array, spacing = kdskip.load(path)
    assert array.dtype == vol.dtype and np.array_equal(array, vol)
    assert spacing == (1.0, 1.0, 1.0)


def test_tiff_folder_and_glob_in_natural_order(tmp_path):
    vol = ramp((12, 6, 7), "uint16")
    folder = tmp_path / "slices"
    folder.mkdir()
    for z in range(12):  # slice_1 .. slice_12: slice_10 after slice_9
        tifffile.imwrite(folder / f"slice_{z + 1}.tif", vol[z])
    assert np.array_equal(kdskip.load(folder)[0], vol)
    assert np.array_equal(kdskip.load(str(folder / "slice_*.tif"))[0], vol)


def test_tiff_imagej_spacing(tmp_path):
    vol = ramp((4, 10, 9), "float32")
    path = tmp_path / "imagej.tif"
    tifffile.imwrite(path, vol, imagej=True, resolution=(1 / 0.25, 1 / 0.5),
                     metadata={"axes": "ZYX", "spacing": 1.5, "unit": "um"})
    array, spacing = kdskip.load(path)
    assert np.array_equal(array, vol)
    assert spacing == (0.25, 0.5, 1.5)
    # Without axes tifffile makes a 3-D array ImageJ's channels (it reads it back as CYX): so does kdskip.
    tifffile.imwrite(path, vol, imagej=True, metadata={"spacing": 1.5})
    assert tifffile.TiffFile(path).series[0].axes == "CYX"
    assert kdskip.inspect(path)["axes"] == [("z", 1), ("c", 4), ("y", 10), ("x", 9)]
    assert np.array_equal(kdskip.load(path, channel=3)[0], vol[3:4])


def test_tiff_bad_stacks(tmp_path):
    rgb = tmp_path / "rgb.tif"
    tifffile.imwrite(rgb, np.zeros((2, 8, 8, 3), np.uint8), photometric="rgb")
    with pytest.raises(kdskip.UnsupportedError, match="3 samples per pixel"):
        kdskip.load(rgb)
    folder = tmp_path / "mixed"
    folder.mkdir()
    tifffile.imwrite(folder / "a1.tif", np.zeros((8, 8), np.uint8))
    tifffile.imwrite(folder / "a2.tif", np.zeros((8, 9), np.uint8))
    with pytest.raises(ValueError, match="same size and type"):
        kdskip.load(folder)
    u32 = tmp_path / "u32.tif"
    tifffile.imwrite(u32, np.zeros((2, 5, 6), np.uint32), photometric="minisblack")
    with pytest.raises(kdskip.UnsupportedError, match="32-bit unsigned"):
        kdskip.load(u32)
    cut = tmp_path / "cut.tif"
    tifffile.imwrite(cut, ramp((3, 64, 64), "uint16"), photometric="minisblack")
    cut.write_bytes(cut.read_bytes()[:5000])
    with pytest.raises(ValueError, match="TIFF"):
        kdskip.load(cut)


# --- .vti -------------------------------------------------------------------

def small_vti(path: Path, arrays: dict, spacing=(1.0, 1.0, 1.0)):
    """A .vti as vtkXMLImageDataWriter writes it by default: appended raw,
    zlib-compressed (one block per array), UInt64 headers."""
    nz, ny, nx = next(iter(arrays.values())).shape
    extent = f"0 {nx - 1} 0 {ny - 1} 0 {nz - 1}"
    names = {"uint8": "UInt8", "int8": "Int8", "uint16": "UInt16", "int16": "Int16", "int32": "Int32",
             "float32": "Float32", "float64": "Float64"}
    xml, appended = [], b""
    for name, a in arrays.items():
        raw = np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<")).tobytes()
        packed = zlib.compress(raw)
        xml.append(f'<DataArray type="{names[a.dtype.name]}" Name="{name}" format="appended" offset="{len(appended)}"/>')
        appended += struct.pack("<4Q", 1, len(raw), len(raw), len(packed)) + packed
    path.write_bytes(
        (f'<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" '
         f'header_type="UInt64" compressor="vtkZLibDataCompressor">\n<ImageData WholeExtent="{extent}" '
         f'Origin="0 0 0" Spacing="{" ".join(map(str, spacing))}">\n<Piece Extent="{extent}">\n<PointData>\n'
         + "\n".join(xml) + '\n</PointData>\n</Piece>\n</ImageData>\n<AppendedData encoding="raw">\n_').encode()
        + appended + b"\n</AppendedData>\n</VTKFile>\n")
    return path


def test_vti_array_keyword(tmp_path):
    a, b = ramp((3, 4, 5), "uint8"), ramp((3, 4, 5), "float64")
    path = small_vti(tmp_path / "two.vti", {"first": a, "second": b}, spacing=(0.5, 1.0, 2.0))
    array, spacing = kdskip.load(path)
    assert np.array_equal(array, a) and spacing == (0.5, 1.0, 2.0)
    assert np.array_equal(kdskip.load(path, array="second")[0], b)
    with pytest.raises(ValueError, match="no PointData array named 'third'"):
        kdskip.load(path, array="third")
    with pytest.raises(ValueError, match="only for .vti files"):
        kdskip.load(tmp_path / "x_2x2x2_uint8.raw", array="first")
    with pytest.raises(TypeError):
        kdskip.load(path, array=3)


def vtk_python():
    """A Python interpreter that can import vtk, or None."""
    for candidate in [os.environ.get("KDSKIP_VTK_PYTHON"), "/usr/bin/python3", shutil.which("python3")]:
        if candidate and Path(candidate).is_file():
            ok = subprocess.run([candidate, "-c", "import vtk"], capture_output=True).returncode == 0
            if ok:
                return candidate
    return None


# Writes every (dtype, mode) with vtkXMLImageDataWriter; the arrays come as .npy files.
VTK_WRITER = textwrap.dedent("""
    import sys, numpy as np, vtk
    from vtk.util import numpy_support
    out = sys.argv[1]
    for dtype in sys.argv[2].split(","):
        a = np.load(f"{out}/{dtype}.npy")
        img = vtk.vtkImageData()
        img.SetDimensions(a.shape[2], a.shape[1], a.shape[0])
        img.SetSpacing(0.5, 1.0, 2.0)
        img.SetOrigin(3.0, 4.0, 5.0)
        arr = numpy_support.numpy_to_vtk(a.ravel(), deep=True)
        arr.SetName("density")
        img.GetPointData().SetScalars(arr)
        vec = numpy_support.numpy_to_vtk(np.zeros((a.size, 3), np.float32), deep=True)
        vec.SetName("velocity")
        img.GetPointData().AddArray(vec)
        for mode in ("ascii", "binary", "appended"):
            for compressed in (False, True):
                for encode in ((False, True) if mode == "appended" else (False,)):
                    for big in (False, True):
                        for header64 in (False, True):
                            w = vtk.vtkXMLImageDataWriter()
                            w.SetInputData(img)
                            {"ascii": w.SetDataModeToAscii, "binary": w.SetDataModeToBinary,
                             "appended": w.SetDataModeToAppended}[mode]()
                            if not compressed:
                                w.SetCompressorTypeToNone()
                            else:
                                w.SetCompressorTypeToZLib()
                                w.SetBlockSize(1000)  # several blocks
                            w.SetEncodeAppendedData(encode)
                            w.SetByteOrderToBigEndian() if big else w.SetByteOrderToLittleEndian()
                            w.SetHeaderTypeToUInt64() if header64 else w.SetHeaderTypeToUInt32()
                            name = f"{dtype}_{mode}_{int(compressed)}{int(encode)}{int(big)}{int(header64)}.vti"
                            w.SetFileName(f"{out}/{name}")
                            assert w.Write() == 1, name
""")


def test_vti_written_by_vtk(tmp_path):
    python = vtk_python()
    if python is None:
        pytest.skip("no Python with the vtk module (apt-get install python3-vtk9, or set KDSKIP_VTK_PYTHON)")
    vols = {d: ramp((6, 9, 11), d) for d in DTYPES}
    for d, v in vols.items():
        np.save(tmp_path / f"{d}.npy", v)
    subprocess.run([python, "-c", VTK_WRITER, str(tmp_path), ",".join(DTYPES)], check=True, timeout=300)
    files = sorted(tmp_path.glob("*.vti"))
    assert len(files) == len(DTYPES) * 32
    for f in files:
        vol = vols[f.name.split("_")[0]]
        array, spacing = kdskip.load(f)
        assert array.dtype == vol.dtype, f.name
        assert np.array_equal(array, vol), f.name
        assert spacing == (0.5, 1.0, 2.0), f.name
        with pytest.raises(ValueError, match="3 channels: pick one with --channel"):
            kdskip.load(f, array="velocity")
        velocity, _ = kdskip.load(f, array="velocity", channel=2)
        assert velocity.dtype == np.float32 and velocity.shape == vol.shape and not velocity.any(), f.name
