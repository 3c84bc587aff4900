# SPDX-License-Identifier: Apache-2.0
"""One source of truth: Python's defaults and version are the native
library's, which are also the CLI's; the same arguments give the same tree
and the same image from both."""
from __future__ import annotations

import inspect
import json
import re
import subprocess
from importlib import metadata

import numpy as np
import pytest
from conftest import CLI, blobs, cli_tree, write_raw
from test_render import read_png

import kdskip


def cli_help(command: str) -> str:
    if not CLI.is_file():
        pytest.skip(f"the C++ CLI {CLI} is not built")
    return subprocess.run([str(CLI), command, "--help"], capture_output=True, text=True, check=True).stdout


def shown_default(help_text: str, option: str) -> str:
    """The [default] --help prints after an option's type: "--dl INT=4"."""
    m = re.search(rf"^\s+{re.escape(option)} \S+?=(\S+)", help_text, re.M)
    assert m, f"{option} shows no default in:\n{help_text}"
    return m.group(1)


def default_of(function, name):
    return inspect.signature(function).parameters[name].default


def test_signatures_take_the_native_defaults():
    build = kdskip.DEFAULTS["build"]
    for name in ("mode", "dl", "leaf_div", "gain_div"):
        assert default_of(kdskip.build, name) == build[name]
    for name in ("dl", "leaf_div", "gain_div"):
        assert default_of(kdskip.Builder.build, name) == build[name]
    assert default_of(kdskip.Builder.__init__, "mode") == build["mode"]
    assert kdskip.DEFAULTS["builder"] == kdskip.DEFAULT_BUILDER
    render = kdskip.DEFAULTS["render"]
    for name in ("size", "camera", "skip", "fov", "step", "ortho", "shading", "transparent",
                 "dl", "leaf_div", "gain_div"):
        assert default_of(kdskip.render, name) == render[name], name
    for name in ("dl", "leaf_div", "gain_div"):
        assert default_of(kdskip.Renderer.set_transfer_function, name) == render[name]


def test_cli_help_shows_the_same_defaults():
    build = kdskip.DEFAULTS["build"]
    text = cli_help("build")
    assert shown_default(text, "--mode") == build["mode"]
    assert shown_default(text, "--builder") == kdskip.DEFAULT_BUILDER
    for name in ("dl", "leaf_div", "gain_div"):
        assert int(shown_default(text, "--" + name.replace("_", "-"))) == build[name]
    render = kdskip.DEFAULTS["render"]
    text = cli_help("render")
    assert shown_default(text, "--skip") == render["skip"]
    assert shown_default(text, "--size") == "{}x{}".format(*render["size"])
    assert [float(v) for v in shown_default(text, "--camera").split(",")] == list(render["camera"])
    assert float(shown_default(text, "--fov")) == render["fov"]
    assert float(shown_default(text, "--step")) == render["step"]
    for name in ("dl", "leaf_div", "gain_div"):
        assert int(shown_default(text, "--" + name.replace("_", "-"))) == render[name]


def test_version_is_the_native_librarys():
    assert kdskip.__version__ == kdskip._kdskip.__version__
    assert re.fullmatch(r"\d+\.\d+\.\d+", kdskip.__version__)
    assert metadata.version("kdskip") == kdskip.__version__  # pyproject reads CMakeLists.txt
    if CLI.is_file():
        out = subprocess.run([str(CLI), "--version"], capture_output=True, text=True, check=True).stdout
        assert out.strip() == f"kdskip {kdskip.__version__}"


def test_same_tree_without_options(tmp_path, cli):
    vol = blobs(shape=(30, 34, 38))
    tree = kdskip.build(vol, alpha_range=(40, 255))
    want = cli(write_raw(tmp_path, vol), "--alpha-range", "40:255")
    assert tree.as_dict() == cli_tree(want)
    assert tree.mode == want["mode"] and tree.builder.name == want["builder"]


def test_same_render_tree_and_image_without_options(tmp_path):
    if not CLI.is_file():
        pytest.skip(f"the C++ CLI {CLI} is not built")
    vol = blobs(shape=(36, 40, 44), count=12)
    png = tmp_path / "out.png"
    out = subprocess.run([str(CLI), "render", str(write_raw(tmp_path, vol)), "--alpha-range", "40:255",
                          "--out", str(png), "--size", "40x30", "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    stats = json.loads(out.stdout)
    r = kdskip.Renderer(vol)
    r.set_transfer_function(alpha_range=(40, 255))
    image = r.render(size=(40, 30))
    assert r.skip == stats["skip"] and r.boxes == stats["boxes"]  # the same tree parameters
    assert np.array_equal(image, read_png(png))
    # One serialiser for a frame's stats: Python's keys are the CLI's.
    assert {"frame_ms", "rays", "samples", "steps", "samples_occupied"} <= set(r.stats) <= set(stats)
    assert (r.stats["rays"], r.stats["samples"]) == (stats["rays"], stats["samples"])
    # kdskip.render, the one-call form, agrees too.
    assert np.array_equal(kdskip.render(vol, alpha_range=(40, 255), size=(40, 30)), image)
