# SPDX-License-Identifier: Apache-2.0
"""Rendering, when the library has the ray caster: :class:`Renderer` (a
volume prepared once) and :func:`render`."""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _kdskip
from ._args import _RENDER, DEFAULT_BUILDER, _int_arg
from ._image import Image
from ._kdskip import LabelTable, TransferFunction
from ._labels import _label_args, _label_array, _label_tf, _shown_table
from ._tf import _placed, transfer_function
from ._volume import _volume_array

#: The default skip mode and the tree parameters for rendering (the CLI's).
DEFAULT_SKIP: Optional[str] = _RENDER.get("skip")  # DEFAULTS["render"]["skip"]
RENDER_TREE_PARAMS: Dict[str, int] = {k: _RENDER[k] for k in ("dl", "leaf_div", "gain_div") if k in _RENDER}


def _tree_params(dl: Optional[int], leaf_div: Optional[int], gain_div: Optional[int]) -> Dict[str, int]:
    """The k-d tree's parameters, None for the render default's."""
    return {k: RENDER_TREE_PARAMS[k] if v is None else _int_arg(k, v)
            for k, v in (("dl", dl), ("leaf_div", leaf_div), ("gain_div", gain_div))}


def _camera(camera: Any) -> Tuple[float, float, Optional[float]]:
    try:
        c = tuple(float(v) for v in camera)
    except (TypeError, ValueError):
        raise ValueError(f"camera must be (azimuth, elevation[, distance]), got {camera!r}") from None
    if len(c) not in (2, 3):
        raise ValueError(f"camera must be (azimuth, elevation[, distance]), got {camera!r}")
    return c[0], c[1], (c[2] if len(c) == 3 else None)


#: The colours of the channels of a multi-channel volume whose TFs have none
#: (green, magenta, cyan, yellow: a fluorescence viewer's, apart when mixed).
CHANNEL_COLORS: Tuple[Tuple[float, float, float], ...] = tuple(
    tuple(_kdskip.channel_color(c)) for c in range(_kdskip.max_channels))  # the library's (channel_color)


def _channel_arrays(volume: Any, channels: Any) -> List[np.ndarray]:
    """The arrays a renderer views: `volume` ``[z, y, x]``, or its channels if
    it is ``(C, z, y, x)``, or those of `channels` (a sequence of volumes)."""
    if channels is not None:
        if volume is not None:
            raise ValueError("give the volume or channels=, not both")
        channels = list(channels)
        if not channels:
            raise ValueError("channels: no channels")
        return [_volume_array(c) for c in channels]
    if volume is None:
        raise ValueError("no volume: give a volume, labels=VOLUME or channels=[...]")
    a = np.asarray(volume)
    if a.ndim == 4:
        return [_volume_array(c) for c in a]
    if a.ndim != 3:
        raise ValueError(f"volume must be [z, y, x] or (C, z, y, x) with C channels, got shape {a.shape}")
    return [_volume_array(a)]


def _colored(t: TransferFunction, rgb: Tuple[float, float, float]) -> TransferFunction:
    """`t` in the colour `rgb` if it has no colours of its own (it would be
    white), else `t`."""
    return t if t.color_points else t.tinted(rgb)


class Renderer:
    """A CPU ray caster (emission-absorption, trilinear, post-classified) with
    lossless empty-space skipping, prepared once for one volume.

    ``skip`` is ``"hybrid"`` (the default, :data:`DEFAULT_SKIP`: per-cell
    occupancy bits rebuilt per TF, rays bounded by the occupied blocks'
    projection onto the image, leaps over empty 4x4x4- and 16x16x16-cell
    blocks; its cell-mode k-d tree is built only when asked for),
    ``"kdtree"`` (the tree alone),
    ``"grid"`` (macrocells) or ``"none"``; all give the same image.
    `spacing` is ``(sx, sy, sz)``. The volume is viewed without copying as in
    :class:`Builder`. `device` ``"gl"`` renders with the OpenGL compute-shader
    ray caster (headless, through EGL: a GPU, or Mesa's llvmpipe), the same
    image up to rounding (docs/rendering.md, GPU).

    Label volumes (docs/labels.md): ``Renderer(seg, labels=TABLE)`` or
    ``Renderer(labels=seg, label_table=TABLE)``, TABLE True or None for the
    default table, a table file (kdskip JSON, ITK-SNAP, FreeSurfer), a
    :class:`LabelTable` or a list of :class:`Label` or dicts. The volume is
    sampled at the nearest voxel (an interpolated id between labels 1 and 3
    would show a label 2 that is not there) and the table, completed with the
    default entry of each id the volume holds that it lacks, is its TF:
    :meth:`set_label_table` changes it (``show=`` / ``hide=`` as in
    :func:`render`), :attr:`label_table` and :attr:`label_ids` say what is
    used and present. Label volumes are integer arrays; bool, uint32 and
    int64 ones are converted to int32 when their ids fit.

    Multi-channel volumes (2 to 4 channels, e.g. fluorescence microscopy): a
    ``(C, z, y, x)`` array or ``channels=[a, b, ...]`` (same shape and dtype).
    One ray samples every channel: their extinctions add and the colour is
    theirs weighted by extinction. Each channel has its own TF
    (:meth:`set_transfer_function`); a TF without colours draws its channel
    in :data:`CHANNEL_COLORS` (green, magenta, cyan, yellow).
    """

    def __init__(self, volume: Any = None, spacing: Sequence[float] = (1.0, 1.0, 1.0),
                 skip: str = _RENDER.get("skip"), builder: Optional[str] = None, threads: Optional[int] = None,
                 device: str = "cpu", *, labels: Any = None, label_table: Any = None, show: Any = None,
                 hide: Any = None, channels: Any = None):
        volume, table = _label_args(volume, labels, label_table)
        if table is None and (show is not None or hide is not None):
            raise ValueError("show= and hide= pick labels: they need labels=")
        if table is not None and channels is not None:
            raise ValueError("labels= and channels= do not go together: a label volume has one channel")
        arrays = [_label_array(volume)] if table is not None else _channel_arrays(volume, channels)
        sp = tuple(float(v) for v in spacing)
        if len(sp) != 3:
            raise ValueError(f"spacing must be (sx, sy, sz), got {spacing!r}")
        threads = _kdskip.default_threads() if threads is None else _int_arg("threads", threads)
        self._native = _kdskip.Renderer(arrays, sp, DEFAULT_SKIP if skip is None else skip, threads,
                                        DEFAULT_BUILDER if builder is None else builder, str(device),
                                        "trilinear" if table is None else "nearest")
        self.stats: Dict[str, Any] = {}
        #: The TF (a list of them, one per channel, for a multi-channel volume).
        self.tf: "TransferFunction | List[Optional[TransferFunction]] | None" = (
            [None] * len(arrays) if len(arrays) > 1 else None)
        #: The label table in use (label volumes; None otherwise).
        self.label_table: Optional[LabelTable] = None
        #: The ids the label volume holds (sorted int64; None for other volumes).
        self.label_ids: Optional[np.ndarray] = None
        if table is not None:
            self.label_ids = _kdskip.label_counts(arrays[0], self.threads)[0]
            self.set_label_table(table, show=show, hide=hide)

    def set_label_table(self, table: Any = True, *, show: Any = None, hide: Any = None,
                        dl: Optional[int] = None, leaf_div: Optional[int] = None,
                        gain_div: Optional[int] = None) -> None:
        """Set the label table of a label volume (`table` as ``labels=``
        takes it; True: the default table), then show only the ids of `show`
        or hide those of `hide`. Only the TF is made again (its k-d tree or
        occupancy bits; the volume is not prepared again): to toggle a label,
        ``r.label_table.set_visible(17, False); r.set_label_table(r.label_table)``,
        or ``r.set_label_table(r.label_table, hide=[17])``. `dl`, `leaf_div`,
        `gain_div`: the k-d tree's, as in :meth:`set_transfer_function`."""
        if self.label_ids is None:
            raise ValueError("set_label_table: not a label volume (make the Renderer with labels=)")
        present = self.label_ids.tolist()
        shown = _shown_table(table, present, show, hide)
        tf = _label_tf(shown, present)
        p = _tree_params(dl, leaf_div, gain_div)
        self._native.set_transfer_function(tf, p["dl"], p["leaf_div"], p["gain_div"])
        self.label_table, self.tf = shown, tf

    def set_transfer_function(self, tf: Any = None, alpha_range: Optional[Sequence[float]] = None,
                              dl: int = _RENDER.get("dl"), leaf_div: int = _RENDER.get("leaf_div"),
                              gain_div: int = _RENDER.get("gain_div"), tf_range: Any = None, *,
                              channel: Optional[int] = None) -> None:
        """Set the TF (exactly one of `tf` and `alpha_range`, as in
        :func:`build`): rebuilds the k-d tree (cell mode; its parameters
        default to ``DEFAULTS["render"]``, as ``kdskip render``'s; hybrid
        builds it on first use of ``boxes`` or ``draw_boxes``), the
        hybrid mode's occupancy bits and block distances, or the
        macrocells' visibility.
        `tf_range` places a preset's points (opacity and colour) on the
        volume's values as in :func:`build`.

        Multi-channel volumes: `channel` sets that channel's TF alone (only
        it is classified again); without it `tf` is one TF for every channel
        or a ``list`` of one per channel (so a list there is never a list of
        presets), each placed on its own channel's values."""
        if self.label_ids is not None:
            raise ValueError("a label volume's TF is its label table: use set_label_table")
        p = _tree_params(dl, leaf_div, gain_div)
        n = self.channels
        if channel is not None:
            channel = _int_arg("channel", channel)
            if not 0 <= channel < n:
                raise ValueError(f"channel must be in 0..{n - 1}, got {channel}")
        if n == 1:
            t = _placed(transfer_function(tf, alpha_range, tf_range=tf_range), self.value_range)
            self._native.set_transfer_function(t, p["dl"], p["leaf_div"], p["gain_div"])
            self.tf = t
            return
        if channel is not None:
            targets, tfs = [channel], [tf]
        else:
            targets = list(range(n))
            tfs = tf if isinstance(tf, list) else [tf] * n
            if len(tfs) != n:
                raise ValueError(f"tf: {len(tfs)} TFs for {n} channels (give one, or one per channel)")
        placed = [_colored(_placed(transfer_function(t, alpha_range, tf_range=tf_range), self._native.value_range(c)),
                           CHANNEL_COLORS[c]) for c, t in zip(targets, tfs)]
        for c, t in zip(targets, placed):
            self._native.set_transfer_function(t, p["dl"], p["leaf_div"], p["gain_div"], c)
            self.tf[c] = t

    def render(self, size: Sequence[int] = _RENDER.get("size"), camera: Sequence[float] = _RENDER.get("camera"),
               fov: float = _RENDER.get("fov"), ortho: bool = _RENDER.get("ortho"), step: float = _RENDER.get("step"),
               shading: bool = _RENDER.get("shading"), transparent: bool = _RENDER.get("transparent"),
               draw_boxes: bool = False, count_occupied: bool = False) -> "Image":
        """One frame as an :class:`Image`: an ``(H, W, 4)`` uint8 RGBA numpy
        array (rows top to bottom) that shows itself in Jupyter.

        `size` is ``(width, height)``; `camera` ``(azimuth, elevation[,
        distance])`` in degrees and bounding-sphere radii (up is +z). The
        frame's ``frame_ms``, ``rays``, ``samples``, ``steps`` and
        ``samples_occupied`` (-1 unless `count_occupied`: an extra counting
        pass) go to :attr:`stats`, as ``kdskip render --json`` names them.
        """
        w, h = (_int_arg("size", v) for v in size)
        az, el, dist = _camera(camera)
        image, self.stats = self._native.render(w, h, az, el, dist, float(fov), bool(ortho), float(step),
                                                bool(shading), bool(transparent), bool(draw_boxes),
                                                bool(count_occupied))
        return image.view(Image)

    @property
    def value_range(self) -> Optional[Tuple[float, float]]:
        """The volume's ``(min, max)``, NaN ignored (None if all NaN); of
        channel 0 for a multi-channel volume (:attr:`value_ranges`: each's)."""
        return self.value_ranges[0]

    @property
    def value_ranges(self) -> List[Optional[Tuple[float, float]]]:
        """Each channel's ``(min, max)``, as :attr:`value_range`."""
        return [None if r is None else (r[0], r[1]) for r in map(self._native.value_range, range(self.channels))]

    @property
    def channels(self) -> int:
        """The volume's channels (1 unless made from several)."""
        return self._native.channels

    @property
    def skip(self) -> str:
        return self._native.skip

    @property
    def threads(self) -> int:
        return self._native.threads

    @property
    def device(self) -> str:
        """``"cpu"`` or ``"gl"``."""
        return self._native.device

    @property
    def prepare_ms(self) -> float:
        return self._native.prepare_ms

    @property
    def build_ms(self) -> float:
        """Milliseconds of the last set_transfer_function."""
        return self._native.build_ms

    @property
    def boxes(self) -> int:
        """Leaves of the tree (kdtree, hybrid), visible macrocells (grid), 0 (none)."""
        return self._native.boxes

    @property
    def data_address(self) -> int:
        return self._native.data_address


def render(volume: Any = None, tf: Any = None, alpha_range: Optional[Sequence[float]] = None,
           size: Sequence[int] = _RENDER.get("size"), camera: Sequence[float] = _RENDER.get("camera"),
           skip: str = _RENDER.get("skip"), spacing: Sequence[float] = (1.0, 1.0, 1.0),
           fov: float = _RENDER.get("fov"), ortho: bool = _RENDER.get("ortho"), step: float = _RENDER.get("step"),
           shading: bool = _RENDER.get("shading"), transparent: bool = _RENDER.get("transparent"),
           draw_boxes: bool = False, builder: Optional[str] = None, threads: Optional[int] = None,
           dl: int = _RENDER.get("dl"), leaf_div: int = _RENDER.get("leaf_div"),
           gain_div: int = _RENDER.get("gain_div"), tf_range: Any = None, device: str = "cpu", *,
           labels: Any = None, label_table: Any = None, show: Any = None, hide: Any = None,
           channels: Any = None) -> "Image":
    """Ray-cast `volume` under a TF: an :class:`Image` (an ``(H, W, 4)``
    uint8 RGBA numpy array), as ``kdskip render`` writes it for the same
    arguments (same defaults: ``DEFAULTS["render"]``; `tf_range` as in
    :func:`build`).

    Label volumes (a segmentation: an integer id per voxel): the label
    table is the TF, so no `tf`, `alpha_range` or `tf_range`::

        kdskip.render(seg, labels=True)            # the default table
        kdskip.render(seg, labels="aseg.txt")      # a table file (or a LabelTable)
        kdskip.render(labels=seg, label_table=t)   # the same, the volume named
        kdskip.render(seg, labels=True, show=[2, 17])   # only these ids
        kdskip.render(seg, labels=True, hide=[0, 5])    # all but these

    Both spellings are accepted because both read naturally: ``labels=``
    is the table when the volume comes first, the label volume otherwise
    (then ``label_table=`` is the table); giving the volume or the table
    twice is a ValueError. See :class:`Renderer` for how labels are drawn.

    Multi-channel volumes: a ``(C, z, y, x)`` array or ``channels=[a, b, ...]``
    (C = 2..4), `tf` one TF for all or a ``list`` of one per channel.

    For several frames or TFs, use a :class:`Renderer` (prepared once).
    Arguments as in :class:`Renderer`, :meth:`Renderer.set_transfer_function`
    and :meth:`Renderer.render`.
    """
    volume, table = _label_args(volume, labels, label_table)
    made = dict(spacing=spacing, skip=skip, builder=builder, threads=threads, device=device)
    params = dict(dl=dl, leaf_div=leaf_div, gain_div=gain_div)
    if table is not None:
        if tf is not None or alpha_range is not None or tf_range is not None:
            raise ValueError("labels=: the label table is the TF; give no tf=, alpha_range= or tf_range=")
        r = Renderer(volume, labels=table, show=show, hide=hide, channels=channels, **made)
        if _tree_params(**params) != RENDER_TREE_PARAMS:
            r.set_label_table(r.label_table, **params)
    else:
        # One TF is checked before the volume is prepared; a list is one per channel.
        t = tf if isinstance(tf, list) else transfer_function(tf, alpha_range, tf_range=tf_range)
        r = Renderer(volume, channels=channels, show=show, hide=hide, **made)
        r.set_transfer_function(t, alpha_range if isinstance(tf, list) else None, **params)
    return r.render(size=size, camera=camera, fov=fov, ortho=ortho, step=step, shading=shading,
                    transparent=transparent, draw_boxes=draw_boxes)
