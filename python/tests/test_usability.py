# SPDX-License-Identifier: Apache-2.0
"""What a new user meets first: presets as ParaView applies them (tf_range),
warnings for TFs that show nothing, images and trees in Jupyter, and the
`kdskip` command that `pip install .` puts beside python."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import CLI, blobs, write_raw
from test_render import read_png

import kdskip

# Modelled on ParaView's presets (Remoting/Views/ColorMaps.json and "Save as
# preset" output): a list of objects with Name, ColorSpace, NanColor,
# RGBPoints (x, r, g, b) and, for opacity, Points (x, alpha, midpoint,
# sharpness). Built-in maps have their points in [0, 1].
PRESETS = [
    {"ColorSpace": "Diverging", "Name": "Cool to Warm", "NanColor": [1, 1, 0], "DefaultMap": True,
     "RGBPoints": [0, 0.231, 0.298, 0.753, 0.5, 0.865, 0.865, 0.865, 1, 0.706, 0.016, 0.149]},
    {"ColorSpace": "RGB", "Name": "Bone", "NanColor": [1, 0, 0],
     "Points": [0, 0, 0.5, 0, 0.4, 0, 0.5, 0, 1, 0.8, 0.5, 0],
     "RGBPoints": [0, 0, 0, 0, 0.5, 0.5, 0.5, 0.6, 1, 1, 1, 1]},
]


@pytest.fixture
def preset_file(tmp_path):
    path = tmp_path / "presets.json"
    path.write_text(json.dumps(PRESETS))
    return path


def spread(points, lo, hi, group=4):
    """ParaView's rescale of a flat point list: x from its own first..last onto [lo, hi]."""
    p = np.asarray(points, float).reshape(-1, group)
    p[:, 0] = lo + (p[:, 0] - p[0, 0]) * (hi - lo) / (p[-1, 0] - p[0, 0])
    return p.reshape(-1).tolist()


def test_tf_range_follows_paraview():
    vol = blobs()
    lo, hi = float(vol.min()), float(vol.max())
    bone = PRESETS[1]
    on_data = {"Name": "abs", "Points": spread(bone["Points"], lo, hi), "RGBPoints": spread(bone["RGBPoints"], lo, hi)}
    expected = kdskip.build(vol, tf=on_data, tf_range="preset")
    assert len(expected.leaves) > 0
    auto = kdskip.build(vol, tf=bone)  # default "auto": points in [0, 1] -> the data's range
    assert auto == expected
    assert kdskip.build(vol, tf=bone, tf_range="data") == expected
    assert kdskip.build(vol, tf=bone, tf_range=(lo, hi)) == expected
    assert kdskip.build(vol, tf=bone, tf_range=f"{lo}:{hi}") == expected
    assert kdskip.build(vol, tf=bone, tf_range="preset") != expected
    assert kdskip.DEFAULTS["tf_range"] == "auto"
    # The colours move with the points: the tree's TF is the placed one.
    assert auto.tf.color_points[-1][0] == hi
    # A TransferFunction placed once is not placed again.
    kept = kdskip.transfer_function(bone, tf_range="preset")
    assert not kept.maps_to_data
    assert kdskip.build(vol, tf=kept) == kdskip.build(vol, tf=bone, tf_range="preset")
    pending = kdskip.transfer_function(on_data, tf_range="data")
    assert pending.maps_to_data
    # The renderer places it too, and Builder/rebuild take the keyword.
    builder = kdskip.Builder(vol)
    assert builder.value_range == (lo, hi)
    assert builder.build(tf=bone) == expected
    assert expected.rebuild(tf=bone, tf_range="data") == expected
    a = kdskip.render(vol, tf=bone, size=(24, 16))
    b = kdskip.render(vol, tf=on_data, tf_range="preset", size=(24, 16))
    assert np.array_equal(a, b)


def test_tf_range_errors():
    vol = blobs()
    for bad in ("nope", "5:1", (3, 3), "x", 7):
        with pytest.raises(ValueError, match="tf_range"):
            kdskip.build(vol, tf=PRESETS[1], tf_range=bad)
    with pytest.raises(ValueError, match="alpha range"):
        kdskip.build(vol, alpha_range=(1, 2), tf_range="data")


def test_preset_names_ignore_case_and_errors_list_presets(preset_file):
    assert kdskip.transfer_function(preset_file, name="bone").name == "Bone"
    listing = '"Cool to Warm" (colour only), "Bone" (opacity)'
    with pytest.raises(ValueError) as e:
        kdskip.transfer_function(preset_file)  # the first has no opacity
    assert 'preset "Cool to Warm" has no opacity "Points"' in str(e.value) and listing in str(e.value)
    with pytest.raises(ValueError) as e:
        kdskip.transfer_function(preset_file, name="skin")
    assert 'no preset named "skin"' in str(e.value) and listing in str(e.value)


def test_warns_when_nothing_or_everything_is_visible():
    vol = blobs()
    low, top = int(vol.min()), int(vol.max())
    with pytest.warns(kdskip.TransferFunctionWarning, match=rf"nothing visible.*300\.\.400.*values {low}\.\.{top}$"):
        tree = kdskip.build(vol, alpha_range=(300, 400))
    assert len(tree.leaves) == 0
    with pytest.warns(kdskip.TransferFunctionWarning, match="every voxel"):
        kdskip.build(vol, alpha_range=(-1, 1000))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        kdskip.build(vol, alpha_range=(40, 255))


def test_rendered_images_are_numpy_and_show_in_jupyter(tmp_path):
    vol = blobs()
    image = kdskip.render(vol, alpha_range=(40, 255), size=(20, 12))
    assert isinstance(image, np.ndarray) and isinstance(image, kdskip.Image)
    assert image.shape == (12, 20, 4) and image.dtype == np.uint8
    png = image._repr_png_()
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    path = tmp_path / "frame.png"
    image.save(path)
    assert np.array_equal(read_png(path), image)
    with pytest.raises(FileExistsError):
        image.save(path)
    image.save(path, overwrite=True)
    assert image[..., 0]._repr_png_() is None  # no longer a picture: shown as an array
    assert type(np.asarray(image)) is np.ndarray
    r = kdskip.Renderer(vol)
    r.set_transfer_function(alpha_range=(40, 255))
    assert isinstance(r.render(size=(8, 8)), kdskip.Image)


def test_tree_shows_a_table_in_jupyter():
    tree = kdskip.build(blobs(), alpha_range=(40, 255))
    html = tree._repr_html_()
    assert html.startswith("<table>") and "kdskip.Tree" in html
    assert f"{len(tree.leaves)}" in html and tree.mode in html


def installed_cli() -> Path:
    """The `kdskip` command pip installed into this environment's scripts folder."""
    import sysconfig
    return Path(sysconfig.get_path("scripts")) / "kdskip"


def test_pip_installs_the_kdskip_command(tmp_path):
    exe = installed_cli()
    if not exe.is_file():
        if not (Path(sys.prefix) / "pyvenv.cfg").is_file():
            pytest.skip("not a virtual environment made by `pip install .`")
        pytest.fail(f"{exe}: `pip install .` did not install the kdskip command")
    assert os.access(exe, os.X_OK)
    version = subprocess.run([str(exe), "--version"], capture_output=True, text=True)
    assert version.returncode == 0 and kdskip.__version__ in version.stdout
    vol = blobs()
    src = write_raw(tmp_path, vol)
    out = subprocess.run([str(exe), "build", str(src), "--alpha-range", "40:255", "--json"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["leaves"] == kdskip.build(vol, alpha_range=(40, 255)).leaves.tolist()
    if CLI.is_file():  # the same program as `make build`'s
        assert subprocess.run([str(CLI), "--version"], capture_output=True, text=True).stdout == version.stdout
