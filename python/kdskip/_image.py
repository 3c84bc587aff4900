# SPDX-License-Identifier: Apache-2.0
"""Rendered images: :class:`Image`, a numpy RGBA array that shows itself
in Jupyter and writes itself as PNG."""
from __future__ import annotations

import os
import struct
import zlib
from typing import Optional

import numpy as np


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
