# SPDX-License-Identifier: Apache-2.0
"""kdskip: rapid k-d trees for empty-space skipping in direct volume rendering.

A volume is a 3-D numpy array indexed ``[z, y, x]`` (x varying fastest, as
``np.fromfile(path, dtype).reshape(nz, ny, nx)`` gives it). Boxes are
``[x0, y0, z0, x1, y1, z1]``, half-open, in grid index space: the same boxes
the ``kdskip build --json`` CLI prints (see docs/kdtree-spec.md).

    import kdskip
    volume, spacing = kdskip.load("aneurism_256x256x256_uint8.raw")
    tree = kdskip.build(volume, alpha_range=(40, 255))
    tree.leaves                            # (n, 6) int64
    tree = tree.rebuild(tf="preset.json")  # new TF, volume not prepared again

Transfer functions (``tf=``), all turned into a :class:`TransferFunction`:

- a path to a ParaView JSON preset file (the first preset);
- a preset as a dict (``{"Points": [...], "RGBPoints": [...]}``) or a list of
  them (the first);
- ``(table, (lo, hi))``: an ``(N, 4)`` RGBA lookup table (floats in [0, 1],
  or integers in [0, 255]) over the value range [lo, hi]: entry i is the
  value ``lo + i * (hi - lo) / (N - 1)``, opacity and colour are linear
  between entries and clamped outside the range;
- a :class:`TransferFunction` (e.g. from :func:`transfer_function`);

or instead ``alpha_range=(lo, hi)``: opacity 1 on [lo, hi], else 0.

File paths may be str, bytes or os.PathLike, encoded as os.fsencode does
(so that names which are not UTF-8 open too); a path with a NUL byte is a
ValueError.

``tf_range=`` places a preset's points on the volume's values, as
``kdskip --tf-range`` does: ``"data"`` spreads the opacity and the colour
points, each from its own first..last position, over the volume's min..max
(what ParaView's "Apply preset" does), ``"preset"`` keeps the file's values,
``(lo, hi)`` or ``"LO:HI"`` spreads them over [lo, hi], and the default
``"auto"`` (``DEFAULTS["tf_range"]``) is ``"data"`` for presets whose points
all lie in [0, 1] (ParaView's colour maps) and ``"preset"`` otherwise. A TF
that makes nothing or every voxel visible gives a
:class:`TransferFunctionWarning`.

Rendered images are :class:`Image` arrays (numpy ``(H, W, 4)`` uint8 that
show themselves in Jupyter); trees show a summary table there.

Builds release the GIL. Bad input raises an exception carrying the library's
message, its type chosen by the library's error code (also in the exception's
``code`` attribute): ValueError for a bad argument ("argument") or a
malformed file ("format"), FileNotFoundError ("not_found"), OSError for
other file-system problems ("io"), :class:`UnsupportedError` (a ValueError
and a NotImplementedError) for valid input kdskip does not handle
("unsupported"), MemoryError ("out_of_memory"); TypeError for a wrong
argument type.
"""
from __future__ import annotations

import json
import math
import operator
import os
import struct
import sys
import warnings
import zlib
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np

from . import _kdskip
from ._kdskip import TransferFunction, UnsupportedError

__all__ = [
    "BUILDERS",
    "DEFAULTS",
    "DEFAULT_BUILDER",
    "DEFAULT_SKIP",
    "DTYPES",
    "Image",
    "NODE_DTYPE",
    "NODE_RECORD_DTYPE",
    "RENDER_TREE_PARAMS",
    "Builder",
    "Renderer",
    "TransferFunction",
    "TransferFunctionWarning",
    "Tree",
    "UnsupportedError",
    "build",
    "load",
    "load_tree",
    "render",
    "transfer_function",
]
#: The version of the native library (CMakeLists.txt's project(VERSION)).
__version__: str = _kdskip.__version__

#: Builder names accepted by ``builder=`` (all return the same tree).
BUILDERS: Tuple[str, ...] = tuple(_kdskip.builder_names())
DEFAULT_BUILDER: str = _kdskip.default_builder
#: The library's defaults, which the signatures below take (the CLI's too):
#: ``{"builder": ..., "tf_range": ..., "build": {"mode", "dl", "leaf_div", "gain_div"},
#: "render": {"skip", "mode", "dl", "leaf_div", "gain_div", "size", "camera",
#: "fov", "ortho", "step", "shading", "transparent"}}``.
DEFAULTS: Dict[str, Any] = _kdskip.defaults
_BUILD = DEFAULTS["build"]
_RENDER = DEFAULTS["render"]
#: The voxel dtypes the library reads (native byte order; others are converted).
DTYPES: Tuple[np.dtype, ...] = tuple(
    np.dtype(t) for t in ("uint8", "int8", "uint16", "int16", "int32", "float32", "float64")
)
#: One node of :attr:`Tree.nodes`. ``axis`` is -1 for a leaf (then ``split``
#: is -1 too); ``children`` are indices into the nodes, -1 where absent.
NODE_DTYPE = np.dtype(
    [("box", np.int64, (6,)), ("axis", np.int64), ("split", np.int64), ("children", np.int64, (2,))]
)

#: One node as the C++ library, a GPU buffer and a tree file hold it
#: (docs/tree-format.md): 40 bytes of little-endian int32, ``lo`` and ``hi``
#: the half-open box, ``axis`` -1 for a leaf (then ``split`` is 0 and
#: ``child`` is ``[-1, -1]``), ``child`` indices into the nodes, -1 where
#: absent. :attr:`Tree.nodes_array` views the node buffer with it.
NODE_RECORD_DTYPE = np.dtype(
    [("lo", "<i4", (3,)), ("hi", "<i4", (3,)), ("axis", "<i4"), ("split", "<i4"), ("child", "<i4", (2,))]
)
assert NODE_RECORD_DTYPE.itemsize == 40

_INT32_MAX = 2**31 - 1


# --- argument checking and conversion -------------------------------------

def _int_arg(name: str, value: Any) -> int:
    """An int argument; the library checks its own bounds (e.g. dl >= 1), we
    only keep it in the int32 range the C++ side takes."""
    try:
        v = operator.index(value)
    except TypeError:
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}") from None
    if not -_INT32_MAX - 1 <= v <= _INT32_MAX:
        raise ValueError(f"{name} must fit in 32 bits, got {v}")
    return v


def _volume_array(volume: Any) -> np.ndarray:
    """The array the library will view: `volume` itself when it is a
    C-contiguous array of a supported dtype in native byte order (no copy),
    else a converted copy."""
    a = np.asarray(volume)
    if a.ndim != 3:
        raise ValueError(f"volume must be a 3-D array indexed [z, y, x], got shape {a.shape}")
    native = a.dtype.newbyteorder("=")
    if native not in DTYPES:
        names = ", ".join(d.name for d in DTYPES)
        raise TypeError(f"unsupported volume dtype {a.dtype} (kdskip reads {names})")
    if a.dtype != native:  # byte-swapped: the library reads native order only
        a = a.astype(native)
    return np.ascontiguousarray(a)


def _range_end(value: Any) -> float:
    """An end of a value range as a float; an int beyond the doubles (such as
    10**400, which float() refuses) is infinite, as the literal 1e400 is."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def _table_tf(table: Any, value_range: Any) -> TransferFunction:
    """An (N, 4) RGBA lookup table over [lo, hi] as control points."""
    t = np.asarray(table)
    if t.ndim != 2 or t.shape[1] != 4 or t.shape[0] < 2:
        raise ValueError(f"an RGBA lookup table must have shape (N, 4) with N >= 2, got {t.shape}")
    if np.issubdtype(t.dtype, np.integer):
        t = t / 255.0  # 8-bit tables, as image libraries store them
    elif np.issubdtype(t.dtype, np.floating):
        t = t.astype(np.float64)
    else:
        raise TypeError(f"an RGBA lookup table must hold numbers, got dtype {t.dtype}")
    try:
        lo, hi = (float(v) for v in value_range)
    except OverflowError:  # an int beyond the doubles: not finite either
        raise ValueError(f"lookup table value range: need finite lo < hi, got {value_range!r}") from None
    except (TypeError, ValueError):
        raise ValueError(f"a lookup table needs a value range (lo, hi), got {value_range!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ValueError(f"lookup table value range: need finite lo < hi, got ({lo}, {hi})")
    if not np.all(np.isfinite(t)):
        raise ValueError("an RGBA lookup table must hold finite numbers")
    x = lo + np.arange(t.shape[0]) * ((hi - lo) / (t.shape[0] - 1))
    x[-1] = hi  # exactly, whatever the rounding
    opacity = np.column_stack([x, t[:, 3]]).tolist()
    colors = np.column_stack([x, t[:, :3]]).tolist()
    return TransferFunction.from_points(opacity, colors)


class TransferFunctionWarning(UserWarning):
    """The transfer function makes nothing or every voxel of the volume
    visible (the CLI's ``kdskip: warning:`` line): e.g. an alpha range above
    the volume's values, or a preset in the wrong value range (see
    ``tf_range``)."""


def _tf_range_arg(tf_range: Any) -> str:
    """``tf_range`` as the library parses it: "auto", "data", "preset" or "LO:HI"."""
    if isinstance(tf_range, str):
        return tf_range
    try:
        lo, hi = (float(v) for v in tf_range)
    except (TypeError, ValueError):
        raise ValueError(f'tf_range must be "auto", "data", "preset" or (lo, hi), got {tf_range!r}') from None
    return f"{lo!r}:{hi!r}"


def _placed(t: TransferFunction, values: Optional[Tuple[float, float]]) -> TransferFunction:
    """`t` on a volume's values (what tf_range asked for), warning when it
    makes nothing or everything visible."""
    placed = t.mapped("auto", values)
    message = "every voxel is NaN: nothing is visible" if values is None else placed.visibility_warning(values)
    if message and placed.opacity_points:
        message += "; tf_range= says where a preset's points lie"
    if message:
        warnings.warn(message, TransferFunctionWarning, stacklevel=_caller_level())
    return placed


def _caller_level() -> int:
    """The stacklevel of the first frame outside this package, for warnings
    that point at the user's line (build, Builder.build, render, ...)."""
    here = os.path.dirname(os.path.abspath(__file__))
    frame, level = sys._getframe(2), 2  # 1: the function that warns
    while frame is not None and os.path.dirname(os.path.abspath(frame.f_code.co_filename)) == here:
        frame, level = frame.f_back, level + 1
    return level


def transfer_function(tf: Any = None, alpha_range: Optional[Sequence[float]] = None,
                      *, name: Optional[str] = None, tf_range: Any = None) -> TransferFunction:
    """A :class:`TransferFunction` from exactly one of `tf` (a preset path, a
    preset dict or list of presets, ``(table, (lo, hi))``, or a
    TransferFunction) and `alpha_range` ``(lo, hi)``. `name` picks a preset by
    its "Name" (exact, else ignoring case) from a file or list of presets.

    `tf_range` (see the module's help): ``"preset"`` or ``(lo, hi)`` place
    the points now; ``"data"`` (and ``"auto"`` for presets with points in
    [0, 1]) place them on the volume's values when the TF is used by
    :func:`build`, :func:`render`, :class:`Builder` or :class:`Renderer`.
    None keeps `tf` as it is (a preset: ``"auto"``)."""
    if (tf is None) == (alpha_range is None):
        raise ValueError("give exactly one of tf and alpha_range")
    t = _transfer_function(tf, alpha_range, name)
    return t if tf_range is None else t.mapped(_tf_range_arg(tf_range), None)


def _transfer_function(tf: Any, alpha_range: Optional[Sequence[float]], name: Optional[str]) -> TransferFunction:
    if alpha_range is not None:
        try:
            lo, hi = alpha_range
            lo, hi = _range_end(lo), _range_end(hi)
        except (TypeError, ValueError):
            raise ValueError(f"alpha_range must be (lo, hi), got {alpha_range!r}") from None
        return TransferFunction.alpha_range(lo, hi)
    if isinstance(tf, TransferFunction):
        return tf
    if isinstance(tf, (str, bytes, os.PathLike)):
        return TransferFunction.load_paraview(os.fspath(tf), name)
    if isinstance(tf, (dict, list)):
        try:
            text = json.dumps(tf)
        except (TypeError, ValueError) as e:
            raise ValueError(f"preset: not JSON-serializable ({e})") from None
        except RecursionError:  # json.dumps of a list nested thousands deep
            raise ValueError("preset: malformed (nested too deeply; a preset is 3 levels deep)") from None
        return TransferFunction.parse_paraview(text, name, "preset")
    if isinstance(tf, tuple) and len(tf) == 2:
        return _table_tf(*tf)
    if isinstance(tf, np.ndarray):
        raise ValueError("an RGBA lookup table needs its value range: pass tf=(table, (lo, hi))")
    raise TypeError(
        "tf must be a preset path, a preset dict, (table, (lo, hi)) or a TransferFunction, "
        f"got {type(tf).__name__}"
    )


# --- trees and builders ----------------------------------------------------

class Tree:
    """A k-d tree of tight boxes around the visible cells (spec: kdtree.md).

    Attributes:
        leaves: ``(n, 6)`` int64 array of leaf boxes ``[x0, y0, z0, x1, y1, z1]``
            (half-open), in pre-order: the CLI's ``leaves``.
        nodes: structured array of :data:`NODE_DTYPE` in pre-order (``nodes[0]``
            is the root): ``box``, ``axis`` (-1 for leaves), ``split``, ``children``.
        root: the root box as a tuple, or None if nothing is visible.
        occupied: number of occupied cells.
        grid_dims: ``(gx, gy, gz)``: the volume's dims (voxel mode) or one less
            (cell mode).
        timings_ms: phase times of this build: prepare (once per volume),
            classify, index, split, total (None for a tree loaded from a file).
        aux_bytes: auxiliary memory the builder holds (None if loaded).
        params: ``dict(dl=..., leaf_div=..., gain_div=...)``.
        tf: the :class:`TransferFunction` it was built for (None if loaded:
            see :attr:`tf_hash`).
        builder: the :class:`Builder` that built it (see :meth:`rebuild`;
            None if loaded).

    A tree is saved with :meth:`save` and read back with :meth:`Tree.load`
    (or :func:`load_tree`) as a kdskip tree file, the format of
    docs/tree-format.md that ``kdskip build --save`` writes too.
    """

    def __init__(self, raw: Dict[str, Any], builder: Optional["Builder"], tf: Optional[TransferFunction],
                 params: Dict[str, int]):
        self._native = raw["native"]
        self.leaves: np.ndarray = raw["leaves"]
        self.nodes: np.ndarray = raw["nodes"].view(NODE_DTYPE).reshape(-1)  # no copy
        self.root: Optional[Tuple[int, ...]] = (
            tuple(int(v) for v in self.nodes[0]["box"]) if len(self.nodes) else None
        )
        self.occupied: int = raw["occupied"]
        self.grid_dims: Tuple[int, int, int] = raw["grid_dims"]
        self.timings_ms: Optional[Dict[str, float]] = raw.get("timings_ms")
        self.aux_bytes: Optional[int] = raw.get("aux_bytes")
        self.params = dict(params)
        self.tf = tf
        self.builder = builder

    # --- tree files

    @classmethod
    def load(cls, path: "str | os.PathLike[str]") -> "Tree":
        """Read a tree file (``kdskip build --save``, :meth:`save`). Every
        rule of the format is checked.

        Raises:
            FileNotFoundError, OSError: the file is missing or cannot be read.
            ValueError: not a tree file, or a truncated or corrupt one (the
                message names the file and the problem); UnsupportedError
                (a ValueError) for another format version.
        """
        return cls._from_native(_kdskip.Tree.load(os.fspath(path)))

    @classmethod
    def from_bytes(cls, data: bytes) -> "Tree":
        """A tree from the bytes of a tree file (as :meth:`to_bytes` gives)."""
        return cls._from_native(_kdskip.Tree.from_bytes(bytes(data)))

    @classmethod
    def _from_native(cls, native: Any) -> "Tree":
        raw = dict(_kdskip.tree_arrays(native), native=native)
        return cls(raw, None, None, native.params)

    def save(self, path: "str | os.PathLike[str]", overwrite: bool = False) -> None:
        """Write the tree file: to a temporary file beside `path`, then
        renamed (readers never see half a file). An existing file is
        replaced only if `overwrite` (else OSError)."""
        self._native.save(os.fspath(path), bool(overwrite))

    def to_bytes(self) -> bytes:
        """The bytes of the tree file: the 160-byte header, then the nodes."""
        return self._native.to_bytes()

    @property
    def nodes_array(self) -> np.ndarray:
        """The node buffer itself, without a copy, as a read-only array of
        :data:`NODE_RECORD_DTYPE`: the bytes a GPU buffer takes (e.g.
        ``tree.nodes_array.tobytes()``) and a tree file holds after its
        header. It keeps the tree's memory alive."""
        if not len(self.nodes):
            return np.zeros(0, dtype=NODE_RECORD_DTYPE)
        return self._native.node_words.view(NODE_RECORD_DTYPE).reshape(-1)

    @property
    def mode(self) -> str:
        """``"voxel"`` or ``"cell"``."""
        return self._native.mode

    @property
    def tf_hash(self) -> int:
        """64-bit hash of the visible set of the TF the tree was built for
        (``TransferFunction.visible_set_hash``); 0 if unknown."""
        return self._native.tf_hash

    @property
    def volume_dims(self) -> Optional[Tuple[int, int, int]]:
        """``(nx, ny, nz)`` of the volume it was built from, None if unknown."""
        d = tuple(self._native.volume_dims)
        return d if any(d) else None

    @property
    def volume_dtype(self) -> Optional[np.dtype]:
        """The volume's dtype, None if unknown."""
        t = self._native.volume_type
        return None if t is None else np.dtype(t)

    @property
    def depth(self) -> int:
        """Nodes on the longest root-to-leaf path (0 if empty): the stack a
        traversal needs."""
        return self._native.depth

    @property
    def leaf_volume(self) -> int:
        """Cells inside the leaves."""
        ext = self.leaves[:, 3:] - self.leaves[:, :3]
        return int(np.prod(ext, axis=1).sum())

    @property
    def empty_space_removed(self) -> float:
        """Share of the grid's cells outside every leaf, in [0, 1]."""
        cells = int(np.prod(self.grid_dims))
        return 1.0 - self.leaf_volume / cells if cells else 1.0

    def rebuild(self, tf: Any = None, alpha_range: Optional[Sequence[float]] = None,
                dl: Optional[int] = None, leaf_div: Optional[int] = None,
                gain_div: Optional[int] = None, tf_range: Any = None) -> "Tree":
        """The tree for a new transfer function over the same volume, without
        preparing the volume again (the interactive use: one call per TF edit).
        Parameters not given keep this tree's values."""
        if self.builder is None:
            raise ValueError("this tree was loaded from a file: it has no builder to rebuild with "
                             "(use kdskip.Builder(volume).build(...))")
        p = {k: (v if v is not None else self.params[k])
             for k, v in (("dl", dl), ("leaf_div", leaf_div), ("gain_div", gain_div))}
        return self.builder.build(tf, alpha_range, tf_range=tf_range, **p)

    def as_dict(self) -> Dict[str, Any]:
        """The tree as the CLI's ``--json`` prints it (the same field names):
        grid_dims, occupied, root, nodes (box, axis, split or None,
        children), leaves, node_count, leaf_count and empty_removed."""
        nodes = [
            {
                "box": [int(v) for v in n["box"]],
                "axis": int(n["axis"]),
                "split": int(n["split"]) if n["axis"] >= 0 else None,
                "children": [int(c) for c in n["children"] if c >= 0],
            }
            for n in self.nodes
        ]
        return {
            "grid_dims": list(self.grid_dims),
            "occupied": self.occupied,
            "root": list(self.root) if self.root is not None else None,
            "nodes": nodes,
            "leaves": self.leaves.tolist(),
            "node_count": len(self.nodes),
            "leaf_count": len(self.leaves),
            "empty_removed": self.empty_space_removed,
        }

    def __eq__(self, other: object) -> bool:
        """Same tree, node for node (timings, builders and how it was built
        aside: compare :attr:`mode`, :attr:`params`, :attr:`tf_hash` apart)."""
        if not isinstance(other, Tree):
            return NotImplemented
        return (self.grid_dims == other.grid_dims and self.occupied == other.occupied
                and np.array_equal(self.nodes, other.nodes) and np.array_equal(self.leaves, other.leaves))

    __hash__ = None  # mutable arrays inside

    def _repr_html_(self) -> str:
        """A summary table for Jupyter."""
        rows = [
            ("grid", " x ".join(str(v) for v in self.grid_dims) + f" cells ({self.mode} mode)"),
            ("nodes / leaves / depth", f"{len(self.nodes)} / {len(self.leaves)} / {self.depth}"),
            ("occupied cells", f"{self.occupied}"),
            ("empty space removed", f"{100 * self.empty_space_removed:.2f} %"),
            ("parameters", ", ".join(f"{k} {v}" for k, v in self.params.items())),
        ]
        if self.tf is not None:
            rows.append(("transfer function", self.tf.name or "unnamed"))
        if self.timings_ms:
            rows.append(("build", ", ".join(f"{k} {v:.3f} ms" for k, v in self.timings_ms.items())))
        if self.builder is not None:
            rows.append(("builder", f"{self.builder.name}, {self.builder.threads} threads"))
        cells = "".join(f"<tr><th style='text-align:left'>{_html(k)}</th><td style='text-align:left'>{_html(v)}</td></tr>"
                        for k, v in rows)
        return f"<table><caption>kdskip.Tree</caption>{cells}</table>"

    def __repr__(self) -> str:
        how = f"total={self.timings_ms['total']:.3f} ms" if self.timings_ms else "loaded"
        return (f"kdskip.Tree(grid_dims={self.grid_dims}, {self.mode} mode, {len(self.nodes)} nodes, "
                f"{len(self.leaves)} leaves, occupied={self.occupied}, {how})")


class Builder:
    """A builder prepared once for one volume, then rebuilt for each TF.

    ``Builder(volume, mode=..., builder=None, threads=None)`` prepares the
    volume (the GIL is released); :meth:`build` then takes milliseconds.

    The volume is viewed, not copied, when it is a C-contiguous array of a
    supported dtype in native byte order (check with :meth:`shares_memory`);
    otherwise a contiguous copy is made once. The builder keeps a reference to
    the array it views: do not change its values while the builder is in use
    (prepared data would go stale); make a new Builder instead.

    Args:
        volume: 3-D array indexed ``[z, y, x]``, dtype one of :data:`DTYPES`.
        mode: ``"voxel"`` (a cell per voxel) or ``"cell"`` (cells between
            voxels, conservative for trilinear interpolation).
        builder: one of :data:`BUILDERS` (default :data:`DEFAULT_BUILDER`).
        threads: threads, 1 to ``DEFAULTS["max_threads"]`` (default: all processors).
    """

    def __init__(self, volume: Any, mode: str = _BUILD["mode"], builder: Optional[str] = None,
                 threads: Optional[int] = None):
        array = _volume_array(volume)
        threads = _kdskip.default_threads() if threads is None else _int_arg("threads", threads)
        if not isinstance(mode, str):
            raise TypeError(f"mode must be a string, got {type(mode).__name__}")
        name = DEFAULT_BUILDER if builder is None else builder
        if not isinstance(name, str):
            raise TypeError(f"builder must be a string, got {type(name).__name__}")
        self._native = _kdskip.Builder(array, mode, name, threads)

    def build(self, tf: Any = None, alpha_range: Optional[Sequence[float]] = None,
              dl: int = _BUILD["dl"], leaf_div: int = _BUILD["leaf_div"],
              gain_div: int = _BUILD["gain_div"], tf_range: Any = None) -> Tree:
        """The tree for a transfer function (exactly one of `tf` and
        `alpha_range`, placed by `tf_range`, as in :func:`build`) with the
        spec's parameters."""
        t = _placed(transfer_function(tf, alpha_range, tf_range=tf_range), self.value_range)
        params = {"dl": _int_arg("dl", dl), "leaf_div": _int_arg("leaf_div", leaf_div),
                  "gain_div": _int_arg("gain_div", gain_div)}
        raw = self._native.build(t, params["dl"], params["leaf_div"], params["gain_div"])
        return Tree(raw, self, t, params)

    @property
    def array(self) -> np.ndarray:
        """The array the builder reads: the caller's, or the copy made of it."""
        return self._native.array

    @property
    def value_range(self) -> Optional[Tuple[float, float]]:
        """The volume's ``(min, max)``, NaN ignored (None if all NaN): what
        ``tf_range="data"`` spreads a preset over."""
        r = self._native.value_range
        return None if r is None else (r[0], r[1])

    @property
    def name(self) -> str:
        """The builder's name (one of :data:`BUILDERS`)."""
        return self._native.name

    @property
    def mode(self) -> str:
        return self._native.mode

    @property
    def threads(self) -> int:
        return self._native.threads

    @property
    def prepare_ms(self) -> float:
        """Milliseconds spent preparing the volume."""
        return self._native.prepare_ms

    @property
    def aux_bytes(self) -> int:
        """Auxiliary memory the builder holds now (beyond the volume)."""
        return self._native.aux_bytes

    @property
    def data_address(self) -> int:
        """Address of the voxels the C++ side reads."""
        return self._native.data_address

    def shares_memory(self, array: np.ndarray) -> bool:
        """True if the builder reads `array`'s own memory (no copy was made)."""
        return self.data_address == np.asarray(array).__array_interface__["data"][0]

    def __repr__(self) -> str:
        shape = self.array.shape
        return (f"kdskip.Builder({self.name}, {self.mode} mode, {self.threads} threads, "
                f"volume {shape[2]}x{shape[1]}x{shape[0]} {self.array.dtype})")


def build(volume: Any, tf: Any = None, alpha_range: Optional[Sequence[float]] = None,
          mode: str = _BUILD["mode"], builder: Optional[str] = None, threads: Optional[int] = None,
          dl: int = _BUILD["dl"], leaf_div: int = _BUILD["leaf_div"], gain_div: int = _BUILD["gain_div"],
          tf_range: Any = None) -> Tree:
    """Build the k-d tree of `volume` under a transfer function.

    Args:
        volume: 3-D numpy array indexed ``[z, y, x]``, of a dtype in
            :data:`DTYPES`; used without copying when C-contiguous.
        tf: a ParaView preset path, a preset dict, ``(table, (lo, hi))`` for an
            ``(N, 4)`` RGBA table over [lo, hi], or a TransferFunction.
        alpha_range: ``(lo, hi)``: opacity 1 on [lo, hi] (instead of `tf`).
        mode: ``"voxel"`` (the default, ``DEFAULTS["build"]["mode"]``, as
            ``kdskip build``'s) or ``"cell"``.
        builder: one of :data:`BUILDERS` (default :data:`DEFAULT_BUILDER`).
        threads: threads, 1 to ``DEFAULTS["max_threads"]`` (default: all processors).
        dl, leaf_div, gain_div: plane spacing, leaf and gain divisors (>= 1;
            defaults: ``DEFAULTS["build"]``).
        tf_range: where a preset's points lie: ``"auto"`` (default),
            ``"data"``, ``"preset"`` or ``(lo, hi)`` (see the module's help).

    Returns:
        The :class:`Tree`; ``tree.rebuild(tf=...)`` rebuilds it for a new TF
        without preparing the volume again.

    Raises:
        ValueError: bad shape, parameters, mode, builder or transfer function.
        TypeError: unsupported dtype or argument type.
        OSError: a preset file that cannot be read (FileNotFoundError if missing).
        UnsupportedError: a file kdskip cannot read (a ValueError).
    """
    t = transfer_function(tf, alpha_range, tf_range=tf_range)  # cheap checks before preparing
    return Builder(volume, mode, builder, threads).build(t, dl=dl, leaf_div=leaf_div, gain_div=gain_div)


def load_tree(path: "str | os.PathLike[str]") -> Tree:
    """Read a tree file: the same as :meth:`Tree.load`."""
    return Tree.load(path)


def load(path: "str | os.PathLike[str]", dims: Optional[Sequence[int]] = None,
         dtype: Any = None, array: Optional[str] = None,
         max_memory: "int | str | None" = None) -> Tuple[np.ndarray, Tuple[float, float, float]]:
    """Read a volume file: ``name_XxYxZ_type.raw`` (or ``.raw.gz``), NRRD
    (``.nrrd``, ``.nhdr``), NIfTI-1 (``.nii``, ``.nii.gz``), a TIFF stack
    (a multi-page ``.tif`` / ``.tiff``, or a folder or glob pattern of
    single-slice files, in natural order), VTK XML image data (``.vti``:
    the point-data array named `array`, default the first), or any raw file
    with `dims` ``(nx, ny, nz)`` and `dtype` (both or neither).
    docs/formats.md says what each format may hold.

    `max_memory` (bytes, or a size such as ``"4G"``, ``"512M"``; the CLI's
    ``--max-memory``) is the largest volume the file may ask for; default:
    the memory available now. Larger is a MemoryError before anything is
    allocated. Uncompressed data is memory-mapped copy-on-write, not copied.

    Returns:
        ``(array, spacing)``: the voxels as a new array of shape
        ``(nz, ny, nx)`` and the spacing ``(sx, sy, sz)`` in x, y, z order
        (reverse it for the array's axes).

    Raises:
        FileNotFoundError, IsADirectoryError, OSError: the file cannot be read.
        ValueError: a malformed file or bad dims, or a bad `max_memory`.
        MemoryError: the volume is larger than `max_memory`.
    """
    if isinstance(max_memory, str):
        text = max_memory
        max_memory = _kdskip.parse_memory_size(text)
        if max_memory is None:
            raise ValueError(f"load: max_memory {text!r} is not a size such as '4G', '512M' or 100000 (bytes)")
    elif max_memory is not None:
        try:
            max_memory = operator.index(max_memory)
        except TypeError:
            raise TypeError(f"load: max_memory must be an int or a str, got {type(max_memory).__name__}") from None
    if max_memory is not None and not 0 < max_memory < 2**64:
        raise ValueError(f"load: max_memory must be a positive number of bytes, got {max_memory}")
    if (dims is None) != (dtype is None):
        raise ValueError("load: dims and dtype go together: give both or neither")
    type_name = None
    if dtype is not None:
        d = np.dtype(dtype)
        if d.newbyteorder("=") not in DTYPES:
            raise TypeError(f"load: unsupported dtype {d}")
        type_name = d.name
        dims = tuple(_int_arg("dims", v) for v in dims)
        if len(dims) != 3:
            raise ValueError(f"load: dims must be (nx, ny, nz), got {dims}")
    if array is not None and not isinstance(array, str):
        raise TypeError(f"load: array must be a str (a .vti point-data array name), got {type(array).__name__}")
    return _kdskip.load(os.fspath(path), dims, type_name, array, max_memory)


# --- images ------------------------------------------------------------------

def _html(value: Any) -> str:
    return str(value).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _png_bytes(pixels: np.ndarray) -> bytes:
    """An ``(H, W, 4)`` RGBA or ``(H, W, 3)`` RGB uint8 array as PNG bytes
    (8 bits per channel, no filter: zlib does the work)."""
    a = np.ascontiguousarray(pixels, dtype=np.uint8)
    h, w, channels = a.shape
    rows = np.concatenate([np.zeros((h, 1), np.uint8), a.reshape(h, w * channels)], axis=1)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    colour_type = 6 if channels == 4 else 2
    header = struct.pack(">IIBBBBB", w, h, 8, colour_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows.tobytes(), 6))
            + chunk(b"IEND", b""))


class Image(np.ndarray):
    """A rendered frame: an ``(H, W, 4)`` uint8 RGBA numpy array (rows top to
    bottom) that Jupyter shows as a picture (``_repr_png_``). Everything numpy
    does with arrays works on it; ``np.asarray(image)`` is the plain array."""

    def _repr_png_(self) -> Optional[bytes]:
        if self.ndim != 3 or self.shape[2] not in (3, 4) or self.dtype != np.uint8 or 0 in self.shape:
            return None  # a slice that is no longer a picture: shown as an array
        return _png_bytes(np.asarray(self))

    def to_png(self) -> bytes:
        """The image as PNG bytes (RGBA, as ``kdskip render`` writes it)."""
        data = self._repr_png_()
        if data is None:
            raise ValueError(f"not an (H, W, 3|4) uint8 image: shape {self.shape}, dtype {self.dtype}")
        return data

    def save(self, path: "str | os.PathLike[str]", overwrite: bool = False) -> None:
        """Write the PNG; an existing file is replaced only if `overwrite`."""
        data = self.to_png()
        with open(os.fspath(path), "wb" if overwrite else "xb") as f:
            f.write(data)


# --- rendering --------------------------------------------------------------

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
