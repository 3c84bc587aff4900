# SPDX-License-Identifier: Apache-2.0
"""Trees and builders: :class:`Builder` (a volume prepared once),
:class:`Tree` (a built or loaded k-d tree, tree files), :func:`build` and
:func:`load_tree`."""
from __future__ import annotations

import os
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np

from . import _kdskip
from ._args import _BUILD, DEFAULT_BUILDER, _int_arg
from ._kdskip import TransferFunction
from ._tf import _placed, transfer_function
from ._volume import _volume_array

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


def _html(value: Any) -> str:
    return str(value).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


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
        """``"voxel"``, ``"cell"`` or ``"label"``."""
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
        mode: ``"voxel"`` (a cell per voxel), ``"cell"`` (cells between
            voxels, conservative for trilinear interpolation) or ``"label"``
            (the same cells, occupied if one of their 8 corners is visible:
            for nearest-voxel sampling of label volumes).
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
