# SPDX-License-Identifier: Apache-2.0
"""kdskip.build / Builder / Tree: the same trees as the C++ CLI, zero copy,
rebuilds."""
from __future__ import annotations

import json
import threading

import numpy as np
import pytest
from conftest import blobs, cli_tree, need_data, write_raw

import kdskip

MODES = ("voxel", "cell")
# A TF range of the 0..255 test values in each dtype (see conftest.scale).
RANGES = {"uint8": (40, 255), "int8": (-88, 127), "uint16": (4000, 25500), "int16": (4000, 25500),
          "int32": (4000, 25500), "float32": (40.5, 300), "float64": (40.5, 300)}


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("builder", kdskip.BUILDERS)
def test_procedural_equals_cli(tmp_path, cli, mode, builder):
    vol = blobs()
    path = write_raw(tmp_path, vol)
    for params in ({}, {"dl": 2, "leaf_div": 40, "gain_div": 8}):
        args = [f"--{k.replace('_', '-')}={v}" for k, v in params.items()]
        want = cli(path, "--alpha-range", "40:255", "--mode", mode, "--builder", builder, *args)
        tree = kdskip.build(vol, alpha_range=(40, 255), mode=mode, builder=builder, **params)
        assert len(tree.leaves) > 1
        assert tree.as_dict() == cli_tree(want)


@pytest.mark.parametrize("dtype", [d.name for d in kdskip.DTYPES])
@pytest.mark.parametrize("mode", MODES)
def test_every_dtype_equals_cli(tmp_path, cli, dtype, mode):
    vol = blobs(shape=(19, 23, 29), seed=7, dtype=dtype)
    lo, hi = RANGES[dtype]
    want = cli(write_raw(tmp_path, vol), "--alpha-range", f"{lo}:{hi}", "--mode", mode)
    tree = kdskip.build(vol, alpha_range=(lo, hi), mode=mode)
    assert tree.occupied > 0
    assert tree.as_dict() == cli_tree(want)


def test_float_nan_never_visible(tmp_path, cli):
    vol = blobs(dtype=np.float32)
    vol[vol > 200] = np.nan
    want = cli(write_raw(tmp_path, vol), "--alpha-range", "40:1000")
    tree = kdskip.build(vol, alpha_range=(40, 1000))
    assert tree.as_dict() == cli_tree(want)
    assert tree.occupied == int(np.count_nonzero(vol >= 40))


REAL = [("tooth_103x94x161_uint16.raw", np.uint16, "600:2000"),
        ("hydrogen_64x64x64_float32.raw", np.float32, "0.1:1"),
        ("headsq_ct_64x64x93_int16.raw", np.int16, "1200:4000")]


@pytest.mark.parametrize("name,dtype,alpha", REAL)
@pytest.mark.parametrize("mode", MODES)
def test_real_volume_equals_cli(data, cli, name, dtype, alpha, mode):
    path = need_data(data / name)
    nx, ny, nz = (int(v) for v in name.split("_")[-2].split("x"))
    vol = np.fromfile(path, dtype=dtype).reshape(nz, ny, nx)  # the documented layout
    # One thread: the tree does not depend on it, and it keeps the test fast on a busy machine.
    want = cli(path, "--alpha-range", alpha, "--mode", mode, "--threads", 1)
    lo, hi = (float(v) for v in alpha.split(":"))
    tree = kdskip.build(vol, alpha_range=(lo, hi), mode=mode, threads=1)
    assert tree.as_dict() == cli_tree(want)
    assert tree == kdskip.build(kdskip.load(path)[0], alpha_range=(lo, hi), mode=mode, threads=1)


def test_real_volume_preset_equals_cli(data, cli, tmp_path):
    path = need_data(data / "aneurism_256x256x256_uint8.raw")
    preset = [{"Name": "vessels", "Points": [0, 0, 0.5, 0, 60, 0, 0.5, 0, 120, 0.6, 0.5, 0, 255, 1, 0.5, 0],
               "RGBPoints": [0, 1, 0, 0, 255, 1, 1, 1]}]
    tf_file = tmp_path / "preset.json"
    tf_file.write_text(json.dumps(preset))
    vol = np.fromfile(path, dtype=np.uint8).reshape(256, 256, 256)
    for mode in MODES:
        want = cli_tree(cli(path, "--tf", tf_file, "--mode", mode, "--threads", 1))
        tree = kdskip.build(vol, tf=str(tf_file), mode=mode, threads=1)
        assert tree.as_dict() == want
        assert tree.rebuild(tf=tf_file).as_dict() == want  # a Path
        assert tree.rebuild(tf=preset[0]).as_dict() == want  # a dict


def test_tree_attributes():
    vol = blobs()
    tree = kdskip.build(vol, alpha_range=(40, 255), threads=1)
    assert tree.leaves.dtype == np.int64 and tree.leaves.shape == (len(tree.leaves), 6)
    assert tree.nodes.dtype == kdskip.NODE_DTYPE
    assert tree.root == tuple(tree.nodes[0]["box"])
    leaf = tree.nodes["axis"] < 0
    assert np.array_equal(tree.nodes["box"][leaf], tree.leaves)
    assert np.all(tree.nodes["split"][leaf] == -1) and np.all(tree.nodes["children"][leaf] == -1)
    assert tree.grid_dims == (45, 41, 37)  # (nx, ny, nz) of a [z, y, x] array
    assert tree.occupied == int(np.count_nonzero(vol >= 40))
    assert set(tree.timings_ms) == {"prepare", "classify", "index", "split", "total"}
    assert all(t >= 0 for t in tree.timings_ms.values())
    assert tree.mode == "voxel" and tree.builder.name == kdskip.DEFAULT_BUILDER and tree.builder.threads == 1
    assert tree.params == {"dl": 4, "leaf_div": 10, "gain_div": 20}
    assert 0 < tree.empty_space_removed < 1
    # Every occupied voxel in exactly one leaf.
    cover = np.zeros(vol.shape, np.int32)
    for x0, y0, z0, x1, y1, z1 in tree.leaves:
        cover[z0:z1, y0:y1, x0:x1] += 1
    assert cover.max() == 1 and np.all(cover[vol >= 40] == 1)
    assert "leaves" in repr(tree)


def test_empty_tree():
    tree = kdskip.build(blobs(), alpha_range=(300, 400))
    assert tree.root is None and tree.occupied == 0
    assert tree.leaves.shape == (0, 6) and len(tree.nodes) == 0
    assert tree.as_dict()["nodes"] == [] and tree.empty_space_removed == 1.0


def test_cell_mode_grid_dims():
    tree = kdskip.build(blobs(), alpha_range=(40, 255), mode="cell")
    assert tree.grid_dims == (44, 40, 36)
    flat = kdskip.build(np.full((1, 5, 5), 100, np.uint8), alpha_range=(40, 255), mode="cell")
    assert flat.root is None  # a dimension of 1 has no cells


def test_zero_copy():
    vol = blobs()
    b = kdskip.Builder(vol)
    assert b.shares_memory(vol) and b.data_address == vol.ctypes.data
    assert np.shares_memory(b.array, vol)
    # Read-only arrays and memory maps are viewed too.
    ro = vol.copy()
    ro.setflags(write=False)
    assert kdskip.Builder(ro).shares_memory(ro)


def test_zero_copy_memmap(tmp_path):
    vol = blobs()
    path = write_raw(tmp_path, vol)
    mm = np.memmap(path, dtype=np.uint8, mode="r", shape=vol.shape)
    b = kdskip.Builder(mm)
    assert b.shares_memory(mm)
    assert b.build(alpha_range=(40, 255)) == kdskip.build(vol, alpha_range=(40, 255))


def test_builder_keeps_array_alive():
    b = kdskip.Builder(blobs(), threads=1)  # no other reference to the array
    want = kdskip.build(blobs(), alpha_range=(40, 255), threads=1)
    for _ in range(3):
        junk = [np.full(blobs().shape, 255, np.uint8) for _ in range(4)]  # reuse freed memory, if any
        assert b.build(alpha_range=(40, 255)) == want
        del junk


@pytest.mark.parametrize("view", ["strided", "fortran", "transposed", "byteswapped"])
def test_non_contiguous_is_copied(view):
    base = blobs(shape=(30, 34, 80), dtype=np.uint16)
    vol = {"strided": base[:, :, ::2], "fortran": np.asfortranarray(base),
           "transposed": base.transpose(2, 1, 0),
           "byteswapped": base.astype(base.dtype.newbyteorder("S"))}[view]
    b = kdskip.Builder(vol)
    assert not b.shares_memory(vol)
    assert b.array.flags.c_contiguous and np.array_equal(b.array, vol)
    want = kdskip.build(np.ascontiguousarray(vol, dtype=np.uint16), alpha_range=(4000, 25500))
    assert b.build(alpha_range=(4000, 25500)) == want
    assert want.grid_dims == vol.shape[::-1]


def test_rebuild_equals_fresh_build():
    vol = blobs(shape=(40, 40, 40), dtype=np.float32)
    for mode in MODES:
        tree = kdskip.build(vol, alpha_range=(40, 255), mode=mode, dl=2, threads=1)
        for lo, hi in ((100, 255), (10, 60), (40, 255), (500, 600)):
            again = tree.rebuild(alpha_range=(lo, hi))
            assert again.builder is tree.builder  # the prepared volume, not a new one
            assert again.params["dl"] == 2
            assert again == kdskip.build(vol, alpha_range=(lo, hi), mode=mode, dl=2, threads=1)
        assert tree.rebuild(alpha_range=(40, 255), dl=4) == kdskip.build(vol, alpha_range=(40, 255), mode=mode,
                                                                         threads=1)
        assert tree.rebuild(alpha_range=(40, 255)) == tree


def test_builders_agree():
    vol = blobs(dtype=np.int16)
    trees = [kdskip.build(vol, alpha_range=(5000, 9000), builder=b) for b in kdskip.BUILDERS]
    assert all(t == trees[0] for t in trees)


def test_concurrent_builds_on_one_builder():
    vol = blobs(shape=(64, 64, 64))
    b = kdskip.Builder(vol, threads=1)
    ranges = [(lo, 255) for lo in range(20, 200, 15)]
    want = [kdskip.build(vol, alpha_range=r, threads=1) for r in ranges]
    got = [None] * len(ranges)

    def work(i):
        got[i] = b.build(alpha_range=ranges[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(ranges))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert got == want

