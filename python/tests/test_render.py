# SPDX-License-Identifier: Apache-2.0
"""kdskip.render / Renderer: the CLI's images, identical across skipping modes."""
from __future__ import annotations

import struct
import subprocess
import zlib

import numpy as np
import pytest
from conftest import CLI, blobs, write_raw

import kdskip


def read_png(path) -> np.ndarray:
    """A minimal decoder for the 8-bit RGBA, non-interlaced PNGs the CLI writes."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,), kind = struct.unpack(">I", data[pos:pos + 4]), data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    w, h, depth, color, _, _, interlace = header
    assert (depth, color, interlace) == (8, 6, 0), "expected 8-bit RGBA, not interlaced"
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + 4 * w)
    out = np.zeros((h, 4 * w), np.int32)
    for y in range(h):  # undo the per-row filters (PNG spec, section 9)
        f, row = raw[y, 0], raw[y, 1:].astype(np.int32)
        up = out[y - 1] if y else np.zeros(4 * w, np.int32)
        if f in (0, 2):
            out[y] = (row + (up if f == 2 else 0)) % 256
            continue
        cur = np.zeros(4 * w, np.int32)
        for i in range(4 * w):
            a = cur[i - 4] if i >= 4 else 0
            c = up[i - 4] if i >= 4 else 0
            if f == 1:
                pred = a
            elif f == 3:
                pred = (a + up[i]) // 2
            else:  # Paeth
                p = a + up[i] - c
                pa, pb, pc = abs(p - a), abs(p - up[i]), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (up[i] if pb <= pc else c)
            cur[i] = (row[i] + pred) % 256
        out[y] = cur
    return out.astype(np.uint8).reshape(h, w, 4)


def test_skip_modes_give_identical_images():
    vol = blobs(shape=(30, 34, 38))
    images = [kdskip.render(vol, alpha_range=(40, 255), size=(48, 40), skip=s, camera=(40, 25))
              for s in ("none", "kdtree", "grid", "hybrid")]
    assert images[0].shape == (40, 48, 4) and images[0].dtype == np.uint8
    assert images[0][..., 3].max() == 255 and images[0][..., :3].max() > 0  # something is visible
    assert all(np.array_equal(images[0], im) for im in images[1:])


def test_default_skip_is_hybrid_and_takes_only_occupied_samples():
    vol = blobs(shape=(30, 34, 38))
    r = kdskip.Renderer(vol, threads=1)
    assert r.skip == kdskip.DEFAULT_SKIP == "hybrid"
    r.set_transfer_function(alpha_range=(40, 255))
    r.render(size=(32, 24), count_occupied=True)
    assert r.stats["samples"] == r.stats["samples_occupied"] > 0 and r.stats["steps"] > 0


def test_renderer_reuse_and_stats():
    vol = blobs(shape=(30, 34, 38), dtype=np.float32)
    r = kdskip.Renderer(vol, spacing=(1, 1, 2), skip="kdtree", threads=1)
    assert r.data_address == vol.ctypes.data  # no copy
    with pytest.raises(ValueError, match="no transfer function"):
        r.render()
    r.set_transfer_function(alpha_range=(40, 300))
    a = r.render(size=(32, 24), camera=(10, 5, 3.0), transparent=True)
    assert a.shape == (24, 32, 4) and r.stats["rays"] > 0 and r.stats["samples"] > 0 and r.boxes > 0
    r.set_transfer_function(alpha_range=(1000, 2000))  # nothing visible
    empty = r.render(size=(32, 24), camera=(10, 5, 3.0), transparent=True)
    assert not empty.any()
    assert kdskip.render(vol, alpha_range=(40, 300), size=(32, 24), camera=(10, 5, 3.0),
                         transparent=True, spacing=(1, 1, 2), skip="none").tolist() == a.tolist()


def test_render_equals_cli(tmp_path):
    if not CLI.is_file():
        pytest.skip(f"the C++ CLI {CLI} is not built")
    vol = blobs(shape=(30, 34, 38))
    src = write_raw(tmp_path, vol)
    png = tmp_path / "out.png"
    args = [str(CLI), "render", str(src), "--alpha-range", "40:255", "--out", str(png), "--size", "40x30",
            "--camera", "35,20", "--shading"]
    if subprocess.run([str(CLI), "render", "--help"], capture_output=True).returncode != 0:
        pytest.skip(f"{CLI} has no render command")
    out = subprocess.run(args, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    image = kdskip.render(vol, alpha_range=(40, 255), size=(40, 30), camera=(35, 20), shading=True)
    assert np.array_equal(image, read_png(png))


def test_render_errors():
    vol = blobs(shape=(10, 10, 10))
    with pytest.raises(ValueError, match="unknown mode"):
        kdskip.Renderer(vol, skip="octree")
    with pytest.raises(ValueError, match="camera"):
        kdskip.render(vol, alpha_range=(1, 2), camera=(1,))
    with pytest.raises(ValueError):
        kdskip.render(vol, alpha_range=(1, 2), size=(0, 10))
    with pytest.raises(ValueError):
        kdskip.render(vol, alpha_range=(1, 2), step=0)
    with pytest.raises(ValueError, match="draw_boxes"):
        kdskip.render(vol, alpha_range=(1, 2), skip="none", draw_boxes=True)
    with pytest.raises(ValueError, match="spacing"):
        kdskip.Renderer(vol, spacing=(1, 1))
    with pytest.raises(TypeError, match="unsupported volume dtype"):
        kdskip.render(vol.astype(np.uint32), alpha_range=(1, 2))


def _gl_context_or_reason():
    """Why device="gl" cannot run here (None when it can)."""
    try:
        kdskip.render(blobs((12, 10, 8)), alpha_range=(100, 255), size=(4, 4), device="gl")
    except (RuntimeError, ValueError) as e:
        return str(e)
    return None


def test_gl_device_matches_the_cpu_and_reports_itself():
    why = _gl_context_or_reason()
    if why is not None and "built without OpenGL" in why:
        pytest.skip(why)
    assert why is None, why  # the GL path is built: its context must come up (Mesa's llvmpipe in CI)
    v = blobs((40, 34, 28))
    cpu = kdskip.render(v, alpha_range=(90, 255), size=(48, 40), shading=True)
    r = kdskip.Renderer(v, device="gl")
    assert r.device == "gl"
    r.set_transfer_function(alpha_range=(90, 255))
    gl = r.render(size=(48, 40), shading=True)
    assert gl.shape == cpu.shape == (40, 48, 4)
    off = (np.abs(gl.astype(int) - cpu.astype(int)).max(axis=2) > 2).sum()
    assert off <= max(1, gl.shape[0] * gl.shape[1] // 1000)
    assert (gl[..., :3] > 0).any()
    assert r.stats["device"] == "gl" and r.stats["gl_renderer"]
    assert r.stats["gpu_frame_ms"] >= 0
    with pytest.raises(ValueError, match="device"):
        kdskip.Renderer(v, device="vulkan")
