# SPDX-License-Identifier: Apache-2.0
"""Volumes: the voxel dtypes the library reads, the arrays it views, and
reading volume files (:func:`load`)."""
from __future__ import annotations

import operator
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple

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


def _load_options(fn: str, dims: Optional[Sequence[int]], dtype: Any, array: Optional[str],
                  max_memory: "int | str | None", channel: Optional[int], time: Optional[int],
                  spacing: Optional[Sequence[float]], series: "str | int | None",
                  level: Optional[int]) -> Any:
    """The keywords of load() and inspect(), checked, as the library's options."""
    o = _kdskip.LoadOptions()
    if isinstance(max_memory, str):
        text = max_memory
        max_memory = _kdskip.parse_memory_size(text)
        if max_memory is None:
            raise ValueError(f"{fn}: max_memory {text!r} is not a size such as '4G', '512M' or 100000 (bytes)")
    elif max_memory is not None:
        try:
            max_memory = operator.index(max_memory)
        except TypeError:
            raise TypeError(f"{fn}: max_memory must be an int or a str, got {type(max_memory).__name__}") from None
    if max_memory is not None and not 0 < max_memory < 2**64:
        raise ValueError(f"{fn}: max_memory must be a positive number of bytes, got {max_memory}")
    o.max_memory = max_memory
    # That dims and dtype come together (both or neither) is the library's check.
    if dtype is not None:
        d = np.dtype(dtype)
        if d.newbyteorder("=") not in DTYPES:
            raise TypeError(f"{fn}: unsupported dtype {d}")
        o.dtype = d.name
    if dims is not None:
        dims = tuple(_int_arg("dims", v) for v in dims)
        if len(dims) != 3:
            raise ValueError(f"{fn}: dims must be (nx, ny, nz), got {dims}")
        o.dims = dims
    if array is not None and not isinstance(array, str):
        raise TypeError(f"{fn}: array must be a str (a .vti point-data array name), got {type(array).__name__}")
    o.array = array
    for name, value in (("channel", channel), ("time", time), ("level", level)):
        if value is not None:
            value = _int_arg(name, value)
            if value < 0:
                raise ValueError(f"{fn}: {name} must be >= 0, got {value}")
            setattr(o, name, value)
    if spacing is not None:
        spacing = tuple(float(v) for v in spacing)
        if len(spacing) != 3:
            raise ValueError(f"{fn}: spacing must be (sx, sy, sz), got {spacing}")
        o.spacing = spacing
    if series is not None:
        if isinstance(series, bool) or not isinstance(series, (str, int)):
            raise TypeError(f"{fn}: series must be a Series Instance UID (str) or a number (int), "
                            f"got {type(series).__name__}")
        o.series = str(series)
    return o


def load(path: "str | os.PathLike[str]", dims: Optional[Sequence[int]] = None,
         dtype: Any = None, array: Optional[str] = None,
         max_memory: "int | str | None" = None, *, channel: Optional[int] = None,
         time: Optional[int] = None, spacing: Optional[Sequence[float]] = None,
         series: "str | int | None" = None,
         level: Optional[int] = None) -> Tuple[np.ndarray, Tuple[float, float, float]]:
    """Read a volume file: ``name_XxYxZ_type.raw`` (or ``.raw.gz``), NRRD
    (``.nrrd``, ``.nhdr``), NIfTI-1 (``.nii``, ``.nii.gz``), MetaImage
    (``.mha``, ``.mhd``), a TIFF or OME-TIFF stack (a multi-page ``.tif`` /
    ``.tiff``, or a folder or glob pattern of single-slice files, in natural
    order), VTK XML image data (``.vti``: the point-data array named
    `array`, default the first), an HDF5 dataset (``"file.h5:/path"``), a
    Zarr array or OME-Zarr image (a store folder), a DICOM series (a folder
    or a ``.dcm`` file), or any raw file with `dims` ``(nx, ny, nz)`` and
    `dtype` (both or neither). docs/formats.md says what each format may hold.

    A file with several channels or time steps is refused unless `channel`
    and `time` pick one of each (:func:`inspect` tells a file's axes);
    `series` picks the series of a DICOM folder (UID or number), `level` the
    level of an OME-Zarr pyramid (0 the finest; default the finest that fits
    `max_memory`); `spacing` ``(sx, sy, sz)`` replaces the file's.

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
        ValueError: a malformed file or bad dims, or a bad `max_memory`; a
            file with several channels or time steps and none picked.
        kdskip.UnsupportedError: a format or a part of one kdskip does not read.
        MemoryError: the volume is larger than `max_memory`.
    """
    options = _load_options("load", dims, dtype, array, max_memory, channel, time, spacing, series, level)
    return _kdskip.load(os.fspath(path), options)


def inspect(path: "str | os.PathLike[str]", dims: Optional[Sequence[int]] = None,
            dtype: Any = None, array: Optional[str] = None,
            max_memory: "int | str | None" = None, *, channel: Optional[int] = None,
            time: Optional[int] = None, series: "str | int | None" = None,
            level: Optional[int] = None) -> Dict[str, Any]:
    """What a volume file holds, read from its header, the voxels unread
    (``kdskip info``'s first lines): a dict with ``format`` (``"NIfTI-1"``,
    ``"DICOM series"``, ...), ``axes`` (``[("z", 103), ("c", 2), ...]``,
    slowest first, as the file stores them; empty when the file holds
    several volumes and none is picked), ``dtype``, ``spacing`` ``(sx, sy,
    sz)`` and ``details`` (lines: the series of a DICOM folder, the datasets
    of an HDF5 file, the levels of an OME-Zarr pyramid and the one `load`
    would pick under `max_memory`). The keywords are :func:`load`'s."""
    options = _load_options("inspect", dims, dtype, array, max_memory, channel, time, None, series, level)
    return _kdskip.inspect(os.fspath(path), options)


def load_channels(path: "str | os.PathLike[str]", channels: Optional[Sequence[int]] = None,
                  dims: Optional[Sequence[int]] = None, dtype: Any = None, array: Optional[str] = None,
                  max_memory: "int | str | None" = None, *, time: Optional[int] = None,
                  spacing: Optional[Sequence[float]] = None, series: "str | int | None" = None,
                  level: Optional[int] = None) -> Tuple[List[np.ndarray], Tuple[float, float, float]]:
    """Read the channels of a multi-channel file (an OME-TIFF or ImageJ
    hyperstack, a NIfTI or NRRD with a channel axis, an OME-Zarr image, ...),
    each as :func:`load` reads it with ``channel=``: `channels` the indices
    along the file's channel axis in the order wanted, None for all (a file
    without a channel axis then gives its one volume). At most 4 channels;
    an index out of range or repeated is a ValueError. The other keywords
    are :func:`load`'s.

    Returns:
        ``([array, ...], spacing)``: one ``(nz, ny, nx)`` array per channel
        (``np.stack`` makes the ``(C, z, y, x)`` array), which
        :func:`render` and :class:`Renderer` take as ``channels=``.
    """
    options = _load_options("load_channels", dims, dtype, array, max_memory, None, time, spacing, series, level)
    wanted = [] if channels is None else [_int_arg("channels", c) for c in channels]
    return _kdskip.load_channels(os.fspath(path), options, wanted)
