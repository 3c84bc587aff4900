# SPDX-License-Identifier: Apache-2.0
"""Tree files from Python: save / load round trips, the zero-copy node buffer,
files the CLI saved, the errors of bad files, and the example reader of
docs/tree-format.md run against real files."""
from __future__ import annotations

import os
import re
import subprocess

import numpy as np
import pytest
from conftest import CLI, REPO, blobs, write_raw

import kdskip

MODES = ("voxel", "cell")


def same(a: kdskip.Tree, b: kdskip.Tree) -> None:
    assert a == b
    assert (a.mode, a.params, a.tf_hash, a.volume_dims, a.volume_dtype, a.depth) == \
        (b.mode, b.params, b.tf_hash, b.volume_dims, b.volume_dtype, b.depth)
    assert np.array_equal(a.nodes_array, b.nodes_array)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("builder", kdskip.BUILDERS)
def test_save_load_round_trip(tmp_path, mode, builder):
    vol = blobs(shape=(21, 26, 30), seed=3)
    tree = kdskip.build(vol, alpha_range=(40, 255), mode=mode, builder=builder, dl=3, leaf_div=30)
    assert len(tree.leaves) > 1
    path = tmp_path / "t.kdt"
    tree.save(path)
    back = kdskip.Tree.load(path)
    same(back, tree)
    assert back.builder is None and back.tf is None and back.timings_ms is None
    assert back.params == {"dl": 3, "leaf_div": 30, "gain_div": 20}
    assert back.volume_dims == (30, 26, 21) and back.volume_dtype == np.uint8
    assert back.tf_hash == kdskip.TransferFunction.alpha_range(40, 255).visible_set_hash()
    assert back.as_dict() == tree.as_dict()
    same(kdskip.load_tree(str(path)), tree)
    same(kdskip.Tree.from_bytes(tree.to_bytes()), tree)
    assert path.read_bytes() == tree.to_bytes()
    assert "loaded" in repr(back)


def test_empty_and_single_leaf_trees(tmp_path):
    vol = np.zeros((5, 6, 7), np.uint8)
    empty = kdskip.build(vol, alpha_range=(1, 255))
    assert len(empty.nodes) == 0 and empty.nodes_array.shape == (0,)
    assert empty.nodes_array.dtype == kdskip.NODE_RECORD_DTYPE
    same(kdskip.Tree.from_bytes(empty.to_bytes()), empty)
    assert len(empty.to_bytes()) == 160
    vol[2, 3, 4] = 9
    one = kdskip.build(vol, alpha_range=(1, 255), mode="cell")
    assert len(one.nodes) == 1 and one.depth == 1
    one.save(tmp_path / "one.kdt")
    same(kdskip.Tree.load(tmp_path / "one.kdt"), one)


def test_nodes_array_views_the_node_buffer(tmp_path):
    tree = kdskip.build(blobs(), alpha_range=(40, 255))
    a = tree.nodes_array
    assert a.dtype == kdskip.NODE_RECORD_DTYPE and a.dtype.itemsize == 40 and a.shape == (len(tree.nodes),)
    assert a.__array_interface__["data"][0] == tree._native.node_address, "a view, not a copy"
    assert not a.flags.writeable
    with pytest.raises(ValueError):
        a["axis"][0] = 1
    # The same values as the int64 nodes (where leaves' split is -1 rather than 0).
    n = tree.nodes
    assert np.array_equal(np.hstack([a["lo"], a["hi"]]), n["box"])
    assert np.array_equal(a["axis"], n["axis"])
    assert np.array_equal(np.where(a["axis"] >= 0, a["split"], -1), n["split"])
    assert np.array_equal(a["child"], n["children"])
    assert np.all(a["split"][a["axis"] < 0] == 0)
    # The bytes after the file's header.
    assert a.tobytes() == tree.to_bytes()[160:]
    # The view keeps the tree's memory alive.
    del tree
    assert a["hi"].max() > 0


def test_cli_saved_file_equals_the_python_tree(tmp_path):
    if not CLI.is_file():
        pytest.skip(f"the C++ CLI {CLI} is not built")
    vol = blobs(shape=(33, 28, 40), seed=5)
    raw = write_raw(tmp_path, vol)
    for mode in MODES:
        path = tmp_path / f"{mode}.kdt"
        subprocess.run([str(CLI), "build", str(raw), "--alpha-range", "40:255", "--mode", mode, "--dl", "2",
                        "--save", str(path)], check=True, capture_output=True)
        tree = kdskip.build(vol, alpha_range=(40, 255), mode=mode, dl=2)
        same(kdskip.Tree.load(path), tree)
        assert path.read_bytes() == tree.to_bytes(), "the same build gives the same file, byte for byte"


def test_bad_files_raise_the_right_errors(tmp_path):
    tree = kdskip.build(blobs(), alpha_range=(40, 255))
    good = tree.to_bytes()
    with pytest.raises(FileNotFoundError, match="no such file"):
        kdskip.Tree.load(tmp_path / "missing.kdt")
    with pytest.raises(OSError, match="is a directory"):
        kdskip.Tree.load(tmp_path)
    future = bytearray(good)
    future[8] = 2
    with pytest.raises(kdskip.UnsupportedError, match="version 2 is not supported"):
        kdskip.Tree.from_bytes(bytes(future))
    cases = {
        b"": "empty",
        good[:100]: "truncated",
        good[:-1]: "truncated",
        good + b"\0": "1 trailing bytes",
        b"NOTATREE" + good[8:]: "not a kdskip tree file",
        good[:200] + bytes([good[200] ^ 1]) + good[201:]: "node checksum mismatch",
        good[:104] + bytes([good[104] ^ 1]) + good[105:]: "header checksum mismatch",
    }
    for data, message in cases.items():
        path = tmp_path / "bad.kdt"
        path.write_bytes(data)
        with pytest.raises(ValueError, match=re.escape(f"{path}: ") + ".*" + message):
            kdskip.Tree.load(path)
        with pytest.raises(ValueError, match=message):
            kdskip.Tree.from_bytes(data)
    target = tmp_path / "t.kdt"
    tree.save(target)
    with pytest.raises(OSError, match="already exists"):
        tree.save(target)
    tree.save(target, overwrite=True)
    assert sorted(os.listdir(tmp_path)) == ["bad.kdt", "t.kdt"], "no temporary files left"
    with pytest.raises(ValueError, match="no builder"):
        kdskip.Tree.load(target).rebuild(alpha_range=(50, 255))


def doc_reader() -> dict:
    """The Python example of docs/tree-format.md, run as the doc shows it."""
    text = (REPO / "docs" / "tree-format.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1, "the doc has one Python example"
    namespace: dict = {}
    exec(compile(blocks[0], "docs/tree-format.md", "exec"), namespace)
    return namespace


@pytest.mark.parametrize("mode", MODES)
def test_the_docs_example_reader_reads_saved_files(tmp_path, mode):
    reader = doc_reader()
    tf = kdskip.transfer_function({"Points": [30, 0, 0.5, 0, 90, 0.8, 0.5, 0, 200, 0, 0.5, 0]})
    tree = kdskip.build(blobs(shape=(30, 25, 35), seed=8, dtype=np.int16), tf=tf, mode=mode)
    path = tmp_path / "t.kdt"
    tree.save(path)
    h, nodes = reader["read_kdt"](path)
    assert np.array_equal(nodes, tree.nodes_array)
    assert np.array_equal(reader["leaves"](nodes), tree.leaves)
    assert h["mode"] == MODES.index(mode) and h["volume_type"] == 3  # int16
    assert h["grid_dims"] == tree.grid_dims and h["volume_dims"] == tree.volume_dims
    assert (h["dl"], h["leaf_div"], h["gain_div"]) == (4, 10, 20)
    assert (h["node_count"], h["leaf_count"], h["occupied"], h["depth"]) == \
        (len(tree.nodes), len(tree.leaves), tree.occupied, tree.depth)
    # The doc's hash algorithm gives the library's hash.
    assert h["tf_hash"] == tree.tf_hash == reader["visible_set_hash"](tf.visible) == tf.visible_set_hash()
    for other in (kdskip.TransferFunction.alpha_range(-0.0, 7), kdskip.TransferFunction.from_points([[0, 1]]),
                  kdskip.TransferFunction.from_points([])):
        assert reader["visible_set_hash"](other.visible) == other.visible_set_hash()
    # The reader refuses a corrupt file too.
    data = bytearray(path.read_bytes())
    data[-1] ^= 1
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="node checksum"):
        reader["read_kdt"](path)
