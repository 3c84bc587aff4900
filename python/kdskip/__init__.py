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

# The package's parts, each a private module; this file only gathers their
# public names:
#   _args    the library's defaults (DEFAULTS, BUILDERS, ...) and the argument
#            checks the other parts share
#   _volume  DTYPES, the arrays the library views, load()
#   _tf      transfer_function(), TransferFunctionWarning, tf_range
#   _tree    Tree, Builder, build(), load_tree(), NODE_DTYPE, NODE_RECORD_DTYPE
#   _image   Image (PNG for Jupyter and files)
#   _labels  label_counts() and what labels=, label_table=, show=, hide= take
#   _render  Renderer, render(), DEFAULT_SKIP, RENDER_TREE_PARAMS, CHANNEL_COLORS
from . import _kdskip
from ._args import BUILDERS, DEFAULT_BUILDER, DEFAULTS
from ._image import Image
from ._kdskip import Label, LabelTable, TransferFunction, UnsupportedError
from ._labels import label_counts
from ._render import CHANNEL_COLORS, DEFAULT_SKIP, RENDER_TREE_PARAMS, Renderer, render
from ._tf import TransferFunctionWarning, transfer_function
from ._tree import NODE_DTYPE, NODE_RECORD_DTYPE, Builder, Tree, build, load_tree
from ._volume import DTYPES, inspect, load, load_channels

__all__ = [
    "BUILDERS",
    "CHANNEL_COLORS",
    "DEFAULTS",
    "DEFAULT_BUILDER",
    "DEFAULT_SKIP",
    "DTYPES",
    "Image",
    "NODE_DTYPE",
    "NODE_RECORD_DTYPE",
    "RENDER_TREE_PARAMS",
    "Builder",
    "Label",
    "LabelTable",
    "Renderer",
    "TransferFunction",
    "TransferFunctionWarning",
    "Tree",
    "UnsupportedError",
    "build",
    "inspect",
    "label_counts",
    "load",
    "load_channels",
    "load_tree",
    "render",
    "transfer_function",
]
#: The version of the native library (CMakeLists.txt's project(VERSION)).
__version__: str = _kdskip.__version__

# What is defined in Python is shown, pickled and documented as kdskip.<name>,
# where users find it, not under the private module that holds it.
for _public in (Builder, Image, Label, LabelTable, Renderer, TransferFunctionWarning, Tree, build, inspect,
                label_counts, load, load_channels, load_tree, render, transfer_function):
    _public.__module__ = __name__
del _public
