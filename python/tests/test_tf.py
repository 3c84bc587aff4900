# SPDX-License-Identifier: Apache-2.0
"""Transfer functions: presets (files, dicts), RGBA lookup tables, alpha ranges."""
from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import blobs, cli_tree, write_raw

import kdskip

PRESET = {"Name": "ramp", "ColorSpace": "RGB",
          "Points": [30, 0, 0.5, 0, 90, 0.5, 0.5, 0, 200, 1, 0.5, 0, 230, 0, 0.5, 0],
          "RGBPoints": [0, 0, 0, 1, 255, 1, 0, 0]}


def test_preset_dict_file_and_list_agree(tmp_path, cli):
    vol = blobs()
    path = tmp_path / "p.json"
    path.write_text(json.dumps([PRESET]))
    want = cli_tree(cli(write_raw(tmp_path, vol), "--tf", path))
    for tf in (PRESET, [PRESET], str(path), path, kdskip.transfer_function(path)):
        assert kdskip.build(vol, tf=tf).as_dict() == want


def test_preset_by_name(tmp_path):
    other = dict(PRESET, Name="other", Points=[0, 0, 0.5, 0, 255, 1, 0.5, 0])
    path = tmp_path / "two.json"
    path.write_text(json.dumps([PRESET, other]))
    assert kdskip.transfer_function(path).name == "ramp"
    tf = kdskip.transfer_function(path, name="other")
    assert tf.name == "other" and tf.opacity_points == [[0, 0], [255, 1]]
    assert kdskip.transfer_function([PRESET, other], name="other").opacity_points == tf.opacity_points
    with pytest.raises(ValueError, match="no preset named"):
        kdskip.transfer_function(path, name="missing")


def test_transfer_function_object():
    tf = kdskip.transfer_function(PRESET)
    assert tf.name == "ramp"
    assert tf.alpha(30) == 0 and tf.alpha(60) == pytest.approx(0.25) and tf.alpha(240) == 0
    assert tf.visible == [(30.0, 230.0, False, False)]
    assert tf.color(255) == [1.0, 0.0, 0.0]
    assert "ramp" in repr(tf)
    ar = kdskip.transfer_function(alpha_range=(40, 255))
    assert ar.visible == [(40.0, 255.0, True, True)]


def test_rgba_table_maps_entries_to_values():
    table = np.zeros((5, 4), np.float32)
    table[:, 3] = [0, 0, 1, 0.5, 0]
    table[:, 0] = [0, 0.25, 0.5, 0.75, 1]
    tf = kdskip.transfer_function((table, (100, 200)))
    assert tf.opacity_points == [[100, 0], [125, 0], [150, 1], [175, 0.5], [200, 0]]
    assert [p[:2] for p in tf.color_points] == [[100, 0], [125, 0.25], [150, 0.5], [175, 0.75], [200, 1]]
    assert tf.visible == [(125.0, 200.0, False, False)]
    assert tf.alpha(137.5) == pytest.approx(0.5)


def test_rgba_table_tree_equals_preset(tmp_path, cli):
    """A 256-entry table over [0, 255] is the preset with a point per entry."""
    vol = blobs()
    alpha = np.clip((np.arange(256) - 50) / 100.0, 0, 1)
    alpha[220:] = 0
    table = np.column_stack([np.ones((256, 3)), alpha])
    points = [v for i, a in enumerate(alpha) for v in (float(i), float(a), 0.5, 0.0)]
    preset = tmp_path / "table.json"
    preset.write_text(json.dumps([{"Name": "t", "Points": points}]))
    want = cli_tree(cli(write_raw(tmp_path, vol), "--tf", preset))
    assert kdskip.build(vol, tf=(table, (0, 255))).as_dict() == want
    # An 8-bit table: 0..255 means 0..1.
    table8 = np.round(table * 255).astype(np.uint8)
    assert kdskip.transfer_function((table8, (0, 255))).alpha(150) == pytest.approx(1.0)
    assert kdskip.build(vol, tf=(table8, (0, 255))).occupied == want["occupied"]


def test_table_errors():
    good = np.ones((4, 4))
    with pytest.raises(ValueError, match="value range"):
        kdskip.transfer_function(good)
    with pytest.raises(ValueError, match=r"shape \(N, 4\)"):
        kdskip.transfer_function((np.ones((4, 3)), (0, 1)))
    with pytest.raises(ValueError, match=r"shape \(N, 4\)"):
        kdskip.transfer_function((np.ones((1, 4)), (0, 1)))
    with pytest.raises(ValueError, match="lo < hi"):
        kdskip.transfer_function((good, (1, 1)))
    with pytest.raises(ValueError, match="value range"):
        kdskip.transfer_function((good, 5))
    with pytest.raises(ValueError, match="finite"):
        kdskip.transfer_function((np.full((4, 4), np.nan), (0, 1)))
    with pytest.raises(TypeError):
        kdskip.transfer_function((np.array([["a"] * 4] * 2), (0, 1)))
