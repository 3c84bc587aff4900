# SPDX-License-Identifier: Apache-2.0
"""Multi-channel volumes from Python: a (C, z, y, x) array and channels=[...]
give the same image; a channel shown alone equals that channel rendered as a
volume of its own; per-channel TFs, default channel colours, every skip mode
equal to skip="none"; load_channels against the array written; bad input
refused with one clear message."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import blobs

import kdskip

SKIPS = ("none", "kdtree", "grid", "hybrid")
SIZE = (40, 36)
SHAPE = (20, 22, 24)


@pytest.fixture(scope="module")
def stack():
    """Three channels of soft blobs, (3, z, y, x) uint8."""
    return np.stack([blobs(shape=SHAPE, seed=s) for s in (1, 2, 3)])


def preset(rgb):
    """Opacity ramping over 40..255, in one colour."""
    return {"Points": [40, 0, 0.5, 0, 255, 0.8, 0.5, 0], "RGBPoints": [0, *rgb]}


NOTHING = {"Points": [0, 0, 0.5, 0, 255, 0, 0.5, 0]}  # every opacity 0


def test_array_and_channels_list_give_the_same_image(stack):
    tfs = [preset((1, 0, 0)), preset((0, 1, 0)), preset((0, 0, 1))]
    want = kdskip.render(stack, tf=tfs, size=SIZE)
    assert want[..., :3].any()
    assert np.array_equal(kdskip.render(channels=[stack[0], stack[1], stack[2]], tf=tfs, size=SIZE), want)
    r = kdskip.Renderer(channels=list(stack))
    assert r.channels == 3
    for c, tf in enumerate(tfs):
        r.set_transfer_function(tf, channel=c)
    assert np.array_equal(r.render(size=SIZE), want)


@pytest.mark.filterwarnings("ignore::kdskip.TransferFunctionWarning")  # the channels that show nothing
def test_one_channel_shown_equals_that_channel_alone(stack):
    for c in range(3):
        tfs = [NOTHING] * 3
        tfs[c] = preset((0.2, 0.9, 0.5))
        together = kdskip.render(stack, tf=tfs, size=SIZE).astype(int)
        alone = kdskip.render(stack[c], tf=tfs[c], size=SIZE).astype(int)
        assert alone[..., :3].any() and np.abs(together - alone).max() <= 1, c


@pytest.mark.parametrize("skip", SKIPS[1:])
def test_every_skip_mode_equals_none(stack, skip):
    tfs = [kdskip.transfer_function(alpha_range=(lo, 255)) for lo in (150, 120, 180)]
    want = kdskip.render(stack, tf=tfs, skip="none", size=SIZE)
    assert want[..., :3].any() and np.array_equal(kdskip.render(stack, tf=tfs, skip=skip, size=SIZE), want)


@pytest.mark.filterwarnings("ignore::kdskip.TransferFunctionWarning")
def test_channels_without_colours_get_the_default_ones(stack):
    """A TF without colours draws its channel in kdskip.CHANNEL_COLORS
    (green, magenta, cyan): alone, each pixel is a shade of that colour."""
    assert kdskip.CHANNEL_COLORS[:3] == ((0, 1, 0), (1, 0, 1), (0, 1, 1))
    r = kdskip.Renderer(stack)
    for c in range(3):
        for other in range(3):
            r.set_transfer_function(alpha_range=(120, 255) if other == c else (1000, 2000), channel=other)
        rgb = r.render(size=SIZE)[..., :3].astype(int)
        lit = rgb.max(axis=2) > 0
        assert lit.any()
        want = np.array(kdskip.CHANNEL_COLORS[c])
        # The lit channels equal each other; the others are dark.
        on = rgb[lit][:, want == 1]
        assert (rgb[lit][:, want == 0] == 0).all() and (on == on[:, :1]).all(), c
    assert r.tf[0].name == "alpha-range 1000:2000"  # the TF's own name kept


def test_one_tf_for_every_channel(stack):
    one = kdskip.render(stack, alpha_range=(120, 255), size=SIZE)
    each = kdskip.render(stack, tf=[kdskip.transfer_function(alpha_range=(120, 255))] * 3, size=SIZE)
    assert one[..., :3].any() and np.array_equal(one, each)


def test_value_ranges_are_per_channel(stack):
    r = kdskip.Renderer(stack)
    assert r.value_ranges == [(float(s.min()), float(s.max())) for s in stack]
    assert r.value_range == r.value_ranges[0]


def test_load_channels(tmp_path, stack):
    tifffile = pytest.importorskip("tifffile", reason="tifffile is not installed")
    path = tmp_path / "cells.ome.tif"
    tifffile.imwrite(path, np.ascontiguousarray(stack.transpose(1, 0, 2, 3)), ome=True,
                     metadata={"axes": "ZCYX", "PhysicalSizeX": 0.5, "PhysicalSizeY": 0.5, "PhysicalSizeZ": 2.0})
    arrays, spacing = kdskip.load_channels(path)
    assert spacing == (0.5, 0.5, 2.0) and len(arrays) == 3
    assert all(np.array_equal(a, s) for a, s in zip(arrays, stack))
    arrays, _ = kdskip.load_channels(path, channels=[2, 0])
    assert np.array_equal(arrays[0], stack[2]) and np.array_equal(arrays[1], stack[0])
    with pytest.raises(ValueError, match="3"):
        kdskip.load_channels(path, channels=[3])


def test_bad_channel_input_is_a_clear_error(stack):
    one = stack[0]
    with pytest.raises(ValueError, match="5 channels, more than kdskip's 4"):
        kdskip.Renderer(np.stack([one] * 5))
    with pytest.raises(ValueError, match="channel 1 is 24x22x19 uint8, channel 0 24x22x20 uint8"):
        kdskip.Renderer(channels=[one, one[1:]])
    with pytest.raises(ValueError, match="channel 1 is .* uint16"):
        kdskip.Renderer(channels=[one, one.astype(np.uint16)])
    with pytest.raises(ValueError, match=r"\(C, z, y, x\)"):
        kdskip.Renderer(stack[None])
    with pytest.raises(ValueError, match="not both"):
        kdskip.Renderer(stack, channels=list(stack))
    with pytest.raises(ValueError, match="2 TFs for 3 channels"):
        kdskip.render(stack, tf=[NOTHING, NOTHING])
    r = kdskip.Renderer(stack)
    with pytest.raises(ValueError, match=r"channel must be in 0..2, got 3"):
        r.set_transfer_function(alpha_range=(1, 2), channel=3)
    single = kdskip.Renderer(one)
    single.set_transfer_function(alpha_range=(120, 255), channel=0)  # white: its own colour, not channel 0's
    assert np.array_equal(single.render(size=SIZE), kdskip.render(one, alpha_range=(120, 255), size=SIZE))
    with pytest.raises(ValueError, match=r"channel must be in 0..0, got 1"):
        single.set_transfer_function(alpha_range=(1, 2), channel=1)
    with pytest.raises(ValueError, match="a label volume has one channel"):
        kdskip.Renderer(channels=list(stack), labels=True)
