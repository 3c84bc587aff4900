# SPDX-License-Identifier: Apache-2.0
"""Transfer functions: :func:`transfer_function` turns what ``tf=`` and
``alpha_range=`` accept into a :class:`TransferFunction`; ``tf_range``
places it on a volume's values."""
from __future__ import annotations

import math
import os
import warnings
from typing import Any, Optional, Sequence, Tuple

import numpy as np

from ._args import _caller_level
from ._kdskip import TransferFunction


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
        import json  # here: most imports of kdskip never need it (a few ms)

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
