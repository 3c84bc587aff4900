# SPDX-License-Identifier: Apache-2.0
"""Label volumes from Python: kdskip.LabelTable and kdskip.Label, label_counts
against numpy, and label rendering (kdskip.render / Renderer with labels=):
every skip mode equal to skip="none", hidden labels drawn as background, no
phantom label between two others, tables read and written (docs/labels.md).
The label volumes are scikit-image's and scipy's connected components of
thresholded volumes."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import DATA, blobs, need_data

import kdskip

measure = pytest.importorskip("skimage.measure", reason="scikit-image is not installed")
ndimage = pytest.importorskip("scipy.ndimage", reason="scipy is not installed")

SKIPS = ("none", "kdtree", "grid", "hybrid")
SIZE = (48, 40)


@pytest.fixture(scope="module")
def head_labels():
    """The connected components of head_mr (48x62x42) above 120: 95 labels,
    as int64 (numpy's default integer; kdskip converts it to int32)."""
    volume, _ = kdskip.load(need_data(DATA / "head_mr_48x62x42_uint8.raw"))
    seg = measure.label(volume > 120).astype(np.int64)
    assert 50 <= seg.max() <= 200
    return seg


@pytest.fixture(scope="module")
def blob_labels():
    """scipy's components of a procedural volume: a dozen blobs, uint16."""
    seg, n = ndimage.label(blobs(shape=(30, 34, 38), seed=4, count=12) > 90)
    assert n >= 5
    return seg.astype(np.uint16)


def test_label_counts_equal_numpy_unique(head_labels, blob_labels):
    for seg in (head_labels, head_labels.astype(np.uint32), blob_labels, blob_labels.astype(np.int16),
                head_labels > 3):
        ids, counts = kdskip.label_counts(seg, threads=2)
        want_ids, want_counts = np.unique(seg, return_counts=True)
        assert ids.dtype == counts.dtype == np.int64
        assert np.array_equal(ids, want_ids.astype(np.int64)) and np.array_equal(counts, want_counts)


@pytest.mark.parametrize("skip", SKIPS[1:])
def test_every_skip_mode_equals_none(head_labels, skip):
    hidden = list(range(2, 95, 3))
    for show in ({}, {"hide": hidden}):
        want = kdskip.render(head_labels, labels=True, skip="none", size=SIZE, **show)
        got = kdskip.render(head_labels, labels=True, skip=skip, size=SIZE, **show)
        assert want[..., :3].any() and np.array_equal(got, want), (skip, show)


def test_hidden_labels_are_drawn_as_background(blob_labels):
    """show= and hide= draw exactly what a volume holding only the shown
    labels draws (byte for byte), whatever the skip mode."""
    ids = np.unique(blob_labels)[1:]
    shown = ids[::2]
    kept = np.where(np.isin(blob_labels, shown), blob_labels, 0)
    for skip in SKIPS:
        want = kdskip.render(kept, labels=True, skip=skip, size=SIZE)
        assert want[..., :3].any()
        assert np.array_equal(kdskip.render(blob_labels, labels=True, show=shown, skip=skip, size=SIZE), want)
        hide = [int(i) for i in ids if i not in shown]
        assert np.array_equal(kdskip.render(labels=blob_labels, label_table=True, hide=hide, skip=skip,
                                            size=SIZE), want)


def test_no_phantom_label_between_two_others():
    """Labels 1 and 3 touch; only 2 is shown. Nearest sampling lights no
    pixel, where trilinear interpolation (the same TF as a plain volume)
    finds 2 between them."""
    seg = np.zeros((16, 16, 16), np.uint8)
    seg[4:12, 4:12, 3:8] = 1
    seg[4:12, 4:12, 8:13] = 3
    table = kdskip.LabelTable.for_ids([1, 2, 3])
    table.show_only([2])
    for skip in SKIPS:
        with pytest.warns(kdskip.TransferFunctionWarning, match="no label of the volume is shown"):
            image = kdskip.render(seg, labels=table, skip=skip, size=(32, 32), camera=(0, 0), transparent=True)
        assert not image.any(), skip
    trilinear = kdskip.render(seg, tf=table.transfer_function(), tf_range="preset", size=(32, 32), camera=(0, 0))
    assert trilinear[..., :3].any()


def test_a_label_is_drawn_in_its_colour():
    """An opaque label seen through 20 voxels: the pixels are its colour."""
    seg = np.zeros((24, 24, 24), np.int32)
    seg[2:22, 2:22, 2:22] = 7
    table = kdskip.LabelTable([{"id": 7, "color": (1.0, 0.5, 0.0)}])
    image = kdskip.render(seg, labels=table, size=(16, 16), camera=(0, 0), ortho=True)
    assert np.abs(image[8, 8, :3].astype(int) - [255, 128, 0]).max() <= 3


def test_renderer_toggles_labels(blob_labels):
    r = kdskip.Renderer(blob_labels, labels=True, skip="hybrid")
    assert np.array_equal(r.label_ids, np.unique(blob_labels))
    first = int(r.label_ids[1])
    r.set_label_table(r.label_table, hide=[first])
    assert first not in r.label_table.visible_ids()
    assert np.array_equal(r.render(size=SIZE), kdskip.render(blob_labels, labels=True, hide=[first], size=SIZE))
    table = r.label_table
    table.set_visible(first, True)
    r.set_label_table(table)
    assert np.array_equal(r.render(size=SIZE), kdskip.render(blob_labels, labels=True, size=SIZE))
    assert r.data_address == blob_labels.ctypes.data  # the caller's array, not a copy
    with pytest.raises(ValueError, match="set_label_table"):
        r.set_transfer_function(alpha_range=(1, 2))


def test_bool_and_int64_label_arrays_are_converted():
    mask = np.zeros((10, 12, 14), bool)
    mask[3:7, 3:9, 4:10] = True
    want = kdskip.render(mask.astype(np.uint8), labels=True, size=(24, 24), transparent=True)
    assert want[..., 3].any() and not want[..., 3].all()
    assert np.array_equal(kdskip.render(mask, labels=True, size=(24, 24), transparent=True), want)
    # Id 2**20 (int64 in, int32 inside): another colour, the same coverage.
    big = kdskip.render(mask.astype(np.int64) * 2**20, labels=True, size=(24, 24), transparent=True)
    assert np.array_equal(big[..., 3], want[..., 3])


def test_bad_label_input_is_a_clear_error():
    seg = np.zeros((8, 8, 8), np.uint8)
    seg[2:5, 2:5, 2:5] = 1
    with pytest.raises(ValueError, match="integer"):
        kdskip.render(seg.astype(np.float32), labels=True)
    with pytest.raises(ValueError, match="32-bit integers.*int64 volume holds 0..4294967296"):
        kdskip.render(seg.astype(np.int64) * 2**32, labels=True)
    with pytest.raises(ValueError, match="the label table is the TF"):
        kdskip.render(seg, labels=True, alpha_range=(1, 2))
    with pytest.raises(ValueError, match="give the label volume once"):
        kdskip.render(seg, labels=seg)
    with pytest.raises(ValueError, match="give the label table once"):
        kdskip.render(seg, labels=True, label_table=True)
    with pytest.raises(ValueError, match="label_table= goes with labels="):
        kdskip.render(seg, label_table=True)
    with pytest.raises(ValueError, match="need labels="):
        kdskip.render(seg, alpha_range=(1, 2), show=[1])
    with pytest.raises(ValueError, match="not both"):
        kdskip.render(seg, labels=True, show=[1], hide=[0])
    with pytest.raises(ValueError, match="show: no label 9 in the volume or the table"):
        kdskip.render(seg, labels=True, show=[1, 9])
    with pytest.raises(kdskip.UnsupportedError, match="integer volume"):
        kdskip.label_counts(seg.astype(np.float64))
    with pytest.warns(kdskip.TransferFunctionWarning, match="no label"):
        kdskip.render(seg, labels=True, hide=[1])


def test_table_entries_and_edits():
    table = kdskip.LabelTable([kdskip.Label(17, "Left-Hippocampus", (0.8, 0.8, 0.1), 0.5),
                               {"id": 0}, {"id": 3, "visible": False}])
    assert [label.id for label in table] == [0, 3, 17] and len(table) == 3
    assert table[17].name == "Left-Hippocampus" and table[17].opacity == 0.5
    assert table[0] == kdskip.LabelTable.default_label(0) and not table[0].visible
    assert table[3].name == "label 3" and table[3].color == kdskip.LabelTable.default_label(3).color
    assert 17 in table and np.int64(3) in table and 4 not in table and "17" not in table
    assert table.visible_ids() == [17]
    table.set_visible(3, True)
    table.set_color(3, (0, 0, 1))
    table.set_opacity(17, 0)
    assert table.visible_ids() == [3] and table[3].color == [0, 0, 1]
    table.show_only([0, 17])
    assert table.visible_ids() == [0]  # 17 has opacity 0
    assert [label.id for label in table.completed([3, 40])] == [0, 3, 17, 40]
    with pytest.raises(KeyError, match="no label 5"):
        table[5]
    with pytest.raises(ValueError, match="5"):
        table.set_visible(5, True)
    with pytest.raises(ValueError, match='unknown key "colour"'):
        kdskip.LabelTable([{"id": 1, "colour": (1, 0, 0)}])
    with pytest.raises(ValueError, match='no "id"'):
        kdskip.LabelTable([{"name": "x"}])
    with pytest.raises(ValueError):
        kdskip.LabelTable([{"id": 1}, {"id": 1}])


def test_table_round_trip(tmp_path):
    table = kdskip.LabelTable.for_ids([0, 1, 2, 1000, -5])
    table.set_color(2, (0.1, 0.2, 0.3))
    table.set_opacity(1000, 0.25)
    table.set_visible(1, False)
    assert kdskip.LabelTable.parse(table.to_json()) == table
    path = tmp_path / "labels.json"
    table.save_json(path)
    back = kdskip.LabelTable.load(path)
    assert back == table and back.labels == table.labels
    with pytest.raises(OSError):
        table.save_json(path)
    table.set_visible(1, True)
    table.save_json(path, overwrite=True)
    assert kdskip.LabelTable.load(path)[1].visible


ITKSNAP = """\
################################################
# ITK-SnAP Label Description File
# IDX   -R-  -G-  -B-  -A--  VIS MSH  LABEL
################################################
    0     0    0    0        0  0  0    "background"
    1   255    0    0        1  1  1    "label one"
    2   204    0    0     0.35  1  1    "label two"
    3    51   51  255        1  0  1    "label three"
"""

FREESURFER = """\
#$Id: FreeSurferColorLUT.txt,v 1.105 2015/07/29 18:23:03 greve Exp $

#No. Label Name:                            R   G   B   A

0   Unknown                                 0   0   0   0
2   Left-Cerebral-White-Matter              245 245 245 0
17  Left-Hippocampus                        220 216 20  0
18  Left-Amygdala                           103 255 255 0
"""


def rows(text):
    """The entry lines of a table file, split, comments and blanks left out."""
    return [line.split() for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]


def test_itksnap_table(tmp_path, blob_labels):
    path = tmp_path / "labels.txt"
    path.write_text(ITKSNAP)
    table = kdskip.LabelTable.load(path)
    assert len(table) == len(rows(ITKSNAP))
    for row, label in zip(rows(ITKSNAP), table):
        assert label.id == int(row[0]) and label.color == [int(c) / 255 for c in row[1:4]]
        assert label.opacity == float(row[4]) and label.visible == (row[5] == "1")
        assert label.name == " ".join(row[7:]).strip('"')
    assert table.visible_ids() == [1, 2]
    seg = np.clip(blob_labels, 0, 3)
    from_file = kdskip.render(seg, labels=path, size=SIZE)
    assert from_file[..., :3].any()
    assert np.array_equal(from_file, kdskip.render(labels=seg, label_table=table, size=SIZE))
    with pytest.raises(FileNotFoundError):
        kdskip.render(seg, labels=tmp_path / "absent.txt")


def test_freesurfer_table_renders_a_segmentation(blob_labels):
    table = kdskip.LabelTable.parse(FREESURFER, "lut.txt")
    assert len(table) == len(rows(FREESURFER))
    for row, label in zip(rows(FREESURFER), table):
        assert (label.id, label.name) == (int(row[0]), row[1])
        assert label.color == [int(c) / 255 for c in row[2:5]]
    # A segmentation with ids 0, 2, 17 (in the table) and 5 (not: drawn in its default colour).
    seg = np.choose(np.clip(blob_labels, 0, 3), [0, 2, 17, 5]).astype(np.uint8)
    r = kdskip.Renderer(seg, labels=table)
    assert [label.id for label in r.label_table] == [0, 2, 5, 17, 18]
    assert r.label_table[5] == kdskip.LabelTable.default_label(5)
    assert np.array_equal(r.render(size=SIZE), kdskip.render(seg, labels=r.label_table, size=SIZE))
    with pytest.raises(ValueError, match="lut.txt: line 2"):
        kdskip.LabelTable.parse("0 Unknown 0 0 0 0\n1 Bad 300 0 0 0\n", "lut.txt")
