# SPDX-License-Identifier: Apache-2.0
"""Rendering, when the library has the ray caster: :class:`Renderer` (a
volume prepared once) and :func:`render`."""
from __future__ import annotations

from typing import Any, Dict, Optional, Sequence, Tuple

from . import _kdskip
from ._args import _RENDER, DEFAULT_BUILDER, _int_arg
from ._image import Image
from ._kdskip import TransferFunction
from ._tf import _placed, transfer_function
from ._volume import _volume_array

#: The default skip mode and the tree parameters for rendering (the CLI's).
DEFAULT_SKIP: Optional[str] = _RENDER.get("skip")  # DEFAULTS["render"]["skip"]
RENDER_TREE_PARAMS: Dict[str, int] = {k: _RENDER[k] for k in ("dl", "leaf_div", "gain_div") if k in _RENDER}


def _camera(camera: Any) -> Tuple[float, float, Optional[float]]:
    try:
        c = tuple(float(v) for v in camera)
    except (TypeError, ValueError):
        raise ValueError(f"camera must be (azimuth, elevation[, distance]), got {camera!r}") from None
    if len(c) not in (2, 3):
        raise ValueError(f"camera must be (azimuth, elevation[, distance]), got {camera!r}")
    return c[0], c[1], (c[2] if len(c) == 3 else None)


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
    """

    def __init__(self, volume: Any, spacing: Sequence[float] = (1.0, 1.0, 1.0), skip: str = _RENDER.get("skip"),
                 builder: Optional[str] = None, threads: Optional[int] = None, device: str = "cpu"):
        array = _volume_array(volume)
        sp = tuple(float(v) for v in spacing)
        if len(sp) != 3:
            raise ValueError(f"spacing must be (sx, sy, sz), got {spacing!r}")
        threads = _kdskip.default_threads() if threads is None else _int_arg("threads", threads)
        self._native = _kdskip.Renderer(array, sp, DEFAULT_SKIP if skip is None else skip, threads,
                                        DEFAULT_BUILDER if builder is None else builder, str(device))
        self.stats: Dict[str, Any] = {}
        self.tf: Optional[TransferFunction] = None

    def set_transfer_function(self, tf: Any = None, alpha_range: Optional[Sequence[float]] = None,
                              dl: int = _RENDER.get("dl"), leaf_div: int = _RENDER.get("leaf_div"),
                              gain_div: int = _RENDER.get("gain_div"), tf_range: Any = None) -> None:
        """Set the TF (exactly one of `tf` and `alpha_range`, as in
        :func:`build`): rebuilds the k-d tree (cell mode; its parameters
        default to ``DEFAULTS["render"]``, as ``kdskip render``'s; hybrid
        builds it on first use of ``boxes`` or ``draw_boxes``), the
        hybrid mode's occupancy bits and block distances, or the
        macrocells' visibility.
        `tf_range` places a preset's points (opacity and colour) on the
        volume's values as in :func:`build`."""
        t = _placed(transfer_function(tf, alpha_range, tf_range=tf_range), self.value_range)
        p = {k: RENDER_TREE_PARAMS[k] if v is None else _int_arg(k, v)
             for k, v in (("dl", dl), ("leaf_div", leaf_div), ("gain_div", gain_div))}
        self._native.set_transfer_function(t, p["dl"], p["leaf_div"], p["gain_div"])
        self.tf = t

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
        """The volume's ``(min, max)``, NaN ignored (None if all NaN)."""
        r = self._native.value_range
        return None if r is None else (r[0], r[1])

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


def render(volume: Any, tf: Any = None, alpha_range: Optional[Sequence[float]] = None,
           size: Sequence[int] = _RENDER.get("size"), camera: Sequence[float] = _RENDER.get("camera"),
           skip: str = _RENDER.get("skip"), spacing: Sequence[float] = (1.0, 1.0, 1.0),
           fov: float = _RENDER.get("fov"), ortho: bool = _RENDER.get("ortho"), step: float = _RENDER.get("step"),
           shading: bool = _RENDER.get("shading"), transparent: bool = _RENDER.get("transparent"),
           draw_boxes: bool = False, builder: Optional[str] = None, threads: Optional[int] = None,
           dl: int = _RENDER.get("dl"), leaf_div: int = _RENDER.get("leaf_div"),
           gain_div: int = _RENDER.get("gain_div"), tf_range: Any = None, device: str = "cpu") -> "Image":
    """Ray-cast `volume` under a TF: an :class:`Image` (an ``(H, W, 4)``
    uint8 RGBA numpy array), as ``kdskip render`` writes it for the same
    arguments (same defaults: ``DEFAULTS["render"]``; `tf_range` as in
    :func:`build`).

    For several frames or TFs, use a :class:`Renderer` (prepared once).
    Arguments as in :class:`Renderer`, :meth:`Renderer.set_transfer_function`
    and :meth:`Renderer.render`.
    """
    t = transfer_function(tf, alpha_range, tf_range=tf_range)
    r = Renderer(volume, spacing=spacing, skip=skip, builder=builder, threads=threads, device=device)
    r.set_transfer_function(t, dl=dl, leaf_div=leaf_div, gain_div=gain_div)
    return r.render(size=size, camera=camera, fov=fov, ortho=ortho, step=step, shading=shading,
                    transparent=transparent, draw_boxes=draw_boxes)
