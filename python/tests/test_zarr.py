# SPDX-License-Identifier: Apache-2.0
"""Zarr v2 / v3 arrays written by zarr-python and OME-Zarr images written by
ome-zarr, read by kdskip.load (values and spacing exactly), and the stores
kdskip must refuse (by name, in one line)."""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import kdskip
from conftest import CLI, DTYPES

zarr = pytest.importorskip("zarr", reason="zarr is not installed (python/setup-venv.sh installs it)")
numcodecs = pytest.importorskip("numcodecs")
from zarr.codecs import BloscCodec, GzipCodec, ZstdCodec  # noqa: E402

SHAPE = (9, 10, 11)  # z, y, x: not a multiple of the chunks
CHUNKS = (4, 3, 5)


def volume(dtype, shape=SHAPE) -> np.ndarray:
    rng = np.random.default_rng(7)
    info = np.iinfo(dtype) if np.dtype(dtype).kind in "iu" else None
    if info:
        return rng.integers(info.min, info.max, size=shape, endpoint=True).astype(dtype)
    return rng.normal(0, 1e3, size=shape).astype(dtype)


def write(path: Path, a: np.ndarray, fmt: int, **kw):
    z = zarr.create_array(store=str(path), shape=a.shape, dtype=a.dtype, zarr_format=fmt,
                          chunks=kw.pop("chunks", CHUNKS), **kw)
    z[:] = a
    return path


def same(path, a, spacing=(1.0, 1.0, 1.0), **kw):
    got, got_spacing = kdskip.load(path, **kw)
    assert got.dtype == a.dtype and got.shape == a.shape
    np.testing.assert_array_equal(got, a)
    assert got_spacing == pytest.approx(spacing, rel=1e-12)


def cli(*args):
    if not CLI.is_file():
        pytest.skip(f"the C++ CLI {CLI} is not built")
    return subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True)


@pytest.mark.parametrize("fmt", [2, 3])
@pytest.mark.parametrize("dtype", DTYPES)
def test_every_dtype_with_edge_chunks(tmp_path, fmt, dtype):
    a = volume(dtype)
    same(write(tmp_path / "a.zarr", a, fmt), a)


V2_COMPRESSORS = {
    "none": None,
    "zlib": numcodecs.Zlib(level=3),
    "gzip": numcodecs.GZip(level=5),
    "zstd": numcodecs.Zstd(level=3),
    "blosc_lz4_shuffle": numcodecs.Blosc(cname="lz4", shuffle=numcodecs.Blosc.SHUFFLE),
    "blosc_zstd_bitshuffle": numcodecs.Blosc(cname="zstd", shuffle=numcodecs.Blosc.BITSHUFFLE),
    "blosc_zlib_noshuffle": numcodecs.Blosc(cname="zlib", shuffle=numcodecs.Blosc.NOSHUFFLE),
    "blosc_lz4hc": numcodecs.Blosc(cname="lz4hc"),
    "blosc_blosclz": numcodecs.Blosc(cname="blosclz"),
}
V3_COMPRESSORS = {
    "none": None,
    "gzip": GzipCodec(level=5),
    "zstd": ZstdCodec(level=3),
    "zstd_checksum": ZstdCodec(level=1, checksum=True),
    "blosc_lz4_shuffle": BloscCodec(cname="lz4", shuffle="shuffle"),
    "blosc_zstd_bitshuffle": BloscCodec(cname="zstd", shuffle="bitshuffle"),
}


@pytest.mark.parametrize("name", V2_COMPRESSORS)
def test_v2_compressors(tmp_path, name):
    a = volume("int16")
    c = V2_COMPRESSORS[name]
    same(write(tmp_path / "a.zarr", a, 2, compressors=None if c is None else [c]), a)


@pytest.mark.parametrize("name", V3_COMPRESSORS)
def test_v3_compressors(tmp_path, name):
    a = volume("float32")
    c = V3_COMPRESSORS[name]
    same(write(tmp_path / "a.zarr", a, 3, compressors=None if c is None else [c]), a)


@pytest.mark.parametrize("fmt,encoding", [(2, {"name": "v2", "separator": "/"}), (2, {"name": "v2", "separator": "."}),
                                          (3, {"name": "default", "separator": "/"}),
                                          (3, {"name": "default", "separator": "."}),
                                          (3, {"name": "v2", "separator": "."})])
def test_chunk_key_encodings(tmp_path, fmt, encoding):
    a = volume("uint16")
    path = write(tmp_path / "a.zarr", a, fmt, chunk_key_encoding=encoding)
    if fmt == 2:
        assert json.loads((path / ".zarray").read_text())["dimension_separator"] == encoding["separator"]
    assert any(p.is_dir() for p in path.iterdir()) == (encoding["separator"] == "/")
    same(path, a)


@pytest.mark.parametrize("fmt", [2, 3])
def test_big_endian(tmp_path, fmt):
    a = volume("float64").astype(">f8")
    path = tmp_path / "a.zarr"
    if fmt == 2:
        write(path, a, 2)
        assert json.loads((path / ".zarray").read_text())["dtype"] == ">f8"
    else:
        write(path, a, 3, serializer=zarr.codecs.BytesCodec(endian="big"))
        assert '"big"' in (path / "zarr.json").read_text()
    same(path, a.astype("<f8"))


@pytest.mark.parametrize("fmt", [2, 3])
@pytest.mark.parametrize("fill", [7, "nan"])
def test_missing_chunks_hold_the_fill_value(tmp_path, fmt, fill):
    dtype = "float32" if fill == "nan" else "int16"
    value = np.nan if fill == "nan" else fill
    z = zarr.create_array(store=str(tmp_path / "a.zarr"), shape=SHAPE, chunks=CHUNKS, dtype=dtype,
                          zarr_format=fmt, fill_value=value)
    a = np.full(SHAPE, value, dtype=dtype)
    a[4:8, 3:6, 5:10] = volume(dtype, (4, 3, 5))  # one chunk written, every other missing
    z[4:8, 3:6, 5:10] = a[4:8, 3:6, 5:10]
    chunk_files = [p for p in (tmp_path / "a.zarr").rglob("*") if p.is_file() and not p.name.startswith((".", "zarr.json"))]
    assert len(chunk_files) == 1
    same(tmp_path / "a.zarr", a)


def test_sharded_v3(tmp_path):
    a = volume("uint16", (9, 10, 11))
    path = write(tmp_path / "a.zarr", a, 3, chunks=(2, 3, 4), shards=(4, 6, 8))
    assert "sharding_indexed" in (path / "zarr.json").read_text()
    same(path, a)


def test_dimension_names_order_the_axes(tmp_path):
    a = volume("uint8", (5, 6, 7))  # stored x, y, z: x slowest
    write(tmp_path / "a.zarr", a, 3, dimension_names=["x", "y", "z"], chunks=(2, 4, 3))
    same(tmp_path / "a.zarr", a.transpose(2, 1, 0))
    assert kdskip.inspect(tmp_path / "a.zarr")["axes"] == [("x", 5), ("y", 6), ("z", 7)]


def test_xarray_dimension_names_pick_the_channel(tmp_path):
    a = volume("int16", (3, 5, 6, 7))
    path = write(tmp_path / "a.zarr", a, 2, chunks=(1, 2, 4, 3))
    (path / ".zattrs").write_text(json.dumps({"_ARRAY_DIMENSIONS": ["c", "z", "y", "x"]}))
    with pytest.raises(ValueError, match=r"3 channels: pick one with --channel.*axes c 3, z 5, y 6, x 7"):
        kdskip.load(path)
    same(path, a[2], channel=2)


def test_4d_without_axis_names_is_refused(tmp_path):
    path = write(tmp_path / "a.zarr", volume("uint8", (2, 3, 4, 5)), 3, chunks=(1, 3, 4, 5))
    with pytest.raises(kdskip.UnsupportedError, match="4-D array without axis names"):
        kdskip.load(path)


def test_refused_by_name(tmp_path):
    for dtype, name in (("uint32", "uint32"), ("int64", "int64"), ("float16", "float16"), ("bool", "bool")):
        for fmt in (2, 3):
            path = tmp_path / f"{dtype}{fmt}.zarr"
            zarr.create_array(store=str(path), shape=(2, 2, 2), dtype=dtype, zarr_format=fmt)
            with pytest.raises(kdskip.UnsupportedError, match=name):
                kdskip.load(path)
    path = write(tmp_path / "delta.zarr", volume("int16"), 2, filters=[numcodecs.Delta(dtype="int16")])
    with pytest.raises(kdskip.UnsupportedError, match="delta"):
        kdskip.load(path)
    path = write(tmp_path / "f.zarr", volume("int16"), 2, order="F")
    with pytest.raises(kdskip.UnsupportedError, match='order'):
        kdskip.load(path)
    path = write(tmp_path / "bz2.zarr", volume("int16"), 2, compressors=[numcodecs.BZ2()])
    with pytest.raises(kdskip.UnsupportedError, match="bz2"):
        kdskip.load(path)


def test_plain_group_lists_its_arrays(tmp_path):
    root = zarr.open_group(str(tmp_path / "g.zarr"), mode="w", zarr_format=3)
    root.create_array("raw", shape=(4, 5, 6), dtype="uint8")
    root.create_array("labels", shape=(4, 5, 6), dtype="int32")
    info = kdskip.inspect(tmp_path / "g.zarr")
    assert info["axes"] == [] and info["details"] == ["array 'labels': 4x5x6 int32", "array 'raw': 4x5x6 uint8"]
    with pytest.raises(ValueError, match="a Zarr group, not an array"):
        kdskip.load(tmp_path / "g.zarr")
    same(tmp_path / "g.zarr" / "raw", np.zeros((4, 5, 6), np.uint8))


# --- OME-Zarr, written by ome-zarr ---------------------------------------------

try:  # (without ome-zarr, only these tests are skipped)
    import ome_zarr.format as ome_format
    import ome_zarr.writer as ome_writer
except ImportError:
    ome_writer = None


def write_ome(path: Path, a: np.ndarray, axes: str, version="0.4", **kw):
    if ome_writer is None:
        pytest.skip("ome-zarr is not installed (python/setup-venv.sh installs it)")
    fmt = {"0.4": ome_format.FormatV04, "0.5": ome_format.FormatV05}[version]()
    root = zarr.open_group(str(path), mode="w", zarr_format=fmt.zarr_format)
    ome_writer.write_image(a, root, axes=axes, fmt=fmt,
                           scale_factors=[{"z": 2, "y": 2, "x": 2}, {"z": 4, "y": 4, "x": 4}], **kw)
    return path


@pytest.mark.parametrize("version", ["0.4", "0.5"])
def test_ome_zyx_levels_and_spacing(tmp_path, version):
    a = volume("uint16", (16, 20, 24))
    path = write_ome(tmp_path / "img.zarr", a, "zyx", version, scale={"z": 2.0, "y": 0.5, "x": 0.25},
                     axes_units={"z": "micrometer", "y": "micrometer", "x": "micrometer"})
    info = kdskip.inspect(path)
    assert info["format"] == f"OME-Zarr {version} (Zarr v{2 if version == '0.4' else 3})"
    assert info["axes"] == [("z", 16), ("y", 20), ("x", 24)]
    assert "level 0 of 3, the finest that fits" in info["details"][3]
    same(path, a, spacing=(0.25, 0.5, 2.0))
    for level in (1, 2):
        sub = zarr.open_array(str(path / f"s{level}"))[:]
        assert sub.shape == (16 // 2 ** level, 20 // 2 ** level, 24 // 2 ** level)
        f = 2 ** level
        same(path, sub, spacing=(0.25 * f, 0.5 * f, 2.0 * f), level=level)
    with pytest.raises(ValueError, match="--level 3 is not one of its 3 levels"):
        kdskip.load(path, level=3)


def test_ome_default_level_under_a_small_max_memory(tmp_path):
    a = volume("uint16", (16, 20, 24))  # 15360 bytes; level 1: 1920; level 2: 240
    path = write_ome(tmp_path / "img.zarr", a, "zyx")
    got, _ = kdskip.load(path, max_memory=4000)
    np.testing.assert_array_equal(got, zarr.open_array(str(path / "s1"))[:])
    got, _ = kdskip.load(path, max_memory=1000)
    assert got.shape == (4, 5, 6)
    with pytest.raises(MemoryError, match="no level of the 3-level OME-Zarr pyramid fits"):
        kdskip.load(path, max_memory=100)
    r = cli("info", path, "--max-memory", "4000")
    assert r.returncode == 0 and "level 1 of 3 (2x coarser), the finest that fits --max-memory" in r.stdout
    r = cli("info", path, "--max-memory", "100")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "no level" in r.stderr


@pytest.mark.parametrize("version", ["0.4", "0.5"])
def test_ome_channels_and_time(tmp_path, version):
    a = volume("int16", (3, 2, 8, 10, 12))
    path = write_ome(tmp_path / "t.zarr", a, "tczyx", version)
    with pytest.raises(ValueError, match=r"2 channels.*3 time steps.*axes t 3, c 2, z 8, y 10, x 12"):
        kdskip.load(path)
    same(path, a[2, 1], channel=1, time=2)
    path = write_ome(tmp_path / "c.zarr", a[0], "czyx", version)
    with pytest.raises(ValueError, match=r"2 channels: pick one with --channel.*axes c 2, z 8"):
        kdskip.load(path)
    same(path, a[0, 1], channel=1)
    r = cli("info", path)
    assert r.returncode == 0 and "axes c 2, z 8, y 10, x 12" in r.stdout


def test_ome_units_converted_to_the_unit_of_x(tmp_path):
    a = volume("uint8", (8, 8, 8))
    path = write_ome(tmp_path / "u.zarr", a, "zyx", scale={"z": 0.002, "y": 500.0, "x": 0.5},
                     axes_units={"z": "millimeter", "y": "nanometer", "x": "micrometer"})
    same(path, a, spacing=(0.5, 0.5, 2.0))
    assert "spacing in micrometer (z from millimeter, y from nanometer)" in kdskip.inspect(path)["details"]
    # The image's own scale multiplies each level's; a translation is the origin, ignored.
    meta = json.loads((path / ".zattrs").read_text())
    meta["multiscales"][0]["coordinateTransformations"] = [{"type": "scale", "scale": [3.0, 1.0, 2.0]},
                                                           {"type": "translation", "translation": [5.0, 6.0, 7.0]}]
    (path / ".zattrs").write_text(json.dumps(meta))
    same(path, a, spacing=(1.0, 0.5, 6.0))
    same(path, zarr.open_array(str(path / "s1"))[:], spacing=(2.0, 1.0, 12.0), level=1)


def test_ome_unknown_unit_is_refused(tmp_path):
    path = write_ome(tmp_path / "u.zarr", volume("uint8", (8, 8, 8)), "zyx")
    meta = json.loads((path / ".zattrs").read_text())
    for ax in meta["multiscales"][0]["axes"]:
        ax["unit"] = "furlong"
    (path / ".zattrs").write_text(json.dumps(meta))
    with pytest.raises(kdskip.UnsupportedError, match="unit 'furlong'"):
        kdskip.load(path)


# --- hostile stores -----------------------------------------------------------

def one_line_exit_2(*args, match: str):
    r = cli("info", *args)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and match in r.stderr, r.stderr


def test_truncated_and_wrong_size_chunks(tmp_path):
    for compressor in (None, numcodecs.Zlib(), numcodecs.Zstd(), numcodecs.Blosc(cname="lz4")):
        path = write(tmp_path / "a.zarr", volume("int16"), 2, compressors=None if compressor is None else [compressor],
                     overwrite=True)
        chunk = path / "0.0.0"
        data = chunk.read_bytes()
        chunk.write_bytes(data[: len(data) // 2])
        with pytest.raises(ValueError, match=r"0\.0\.0"):
            kdskip.load(path)
        one_line_exit_2(path, match="0.0.0")
    # A whole, valid chunk of another array's chunk size.
    path = write(tmp_path / "b.zarr", volume("int16"), 2, compressors=[numcodecs.Zlib()])
    other = write(tmp_path / "c.zarr", volume("int16"), 2, compressors=[numcodecs.Zlib()], chunks=(2, 3, 5))
    (path / "0.0.0").write_bytes((other / "0.0.0").read_bytes())
    with pytest.raises(ValueError, match=r"0\.0\.0: zlib chunk decodes to 60 bytes, the chunk has 120 bytes"):
        kdskip.load(path)


def test_lying_shape_and_max_memory(tmp_path):
    path = write(tmp_path / "a.zarr", volume("uint8"), 2)
    meta = json.loads((path / ".zarray").read_text())
    meta["shape"] = [1024, 1024, 1024]  # 1 GiB of fill value, chunks missing
    (path / ".zarray").write_text(json.dumps(meta))
    with pytest.raises(MemoryError):
        kdskip.load(path, max_memory="1M")
    one_line_exit_2(path, "--max-memory", "1M", match="max memory")


def test_malformed_json_and_unknown_codec(tmp_path):
    path = write(tmp_path / "a.zarr", volume("uint8"), 3)
    text = (path / "zarr.json").read_text()
    (path / "zarr.json").write_text(text[:-20])
    with pytest.raises(ValueError, match="malformed JSON"):
        kdskip.load(path)
    one_line_exit_2(path, match="malformed JSON")
    meta = json.loads(text)
    meta["codecs"].append({"name": "lzma"})
    (path / "zarr.json").write_text(json.dumps(meta))
    with pytest.raises(kdskip.UnsupportedError, match="codec 'lzma'"):
        kdskip.load(path)
    meta["codecs"] = "bytes"
    (path / "zarr.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="codecs"):
        kdskip.load(path)
