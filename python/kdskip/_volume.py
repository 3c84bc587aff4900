# SPDX-License-Identifier: Apache-2.0
"""Volumes: the voxel dtypes the library reads, the arrays it views, and
reading volume files (:func:`load`)."""
from __future__ import annotations

import operator
import os
from typing import Any, Optional, Sequence, Tuple

import numpy as np

from . import _kdskip
from ._args import _int_arg

#: The voxel dtypes the library reads (native byte order; others are converted).
DTYPES: Tuple[np.dtype, ...] = tuple(
    np.dtype(t) for t in ("uint8", "int8", "uint16", "int16", "int32", "float32", "float64")
)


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
    # That dims and dtype come together (both or neither) is _kdskip.load's check.
    type_name = None
    if dtype is not None:
        d = np.dtype(dtype)
        if d.newbyteorder("=") not in DTYPES:
            raise TypeError(f"load: unsupported dtype {d}")
        type_name = d.name
    if dims is not None:
        dims = tuple(_int_arg("dims", v) for v in dims)
        if len(dims) != 3:
            raise ValueError(f"load: dims must be (nx, ny, nz), got {dims}")
    if array is not None and not isinstance(array, str):
        raise TypeError(f"load: array must be a str (a .vti point-data array name), got {type(array).__name__}")
    return _kdskip.load(os.fspath(path), dims, type_name, array, max_memory)
