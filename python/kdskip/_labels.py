# SPDX-License-Identifier: Apache-2.0
"""Label volumes (segmentations, atlases: an integer id per voxel):
:func:`label_counts`, and what ``labels=``, ``label_table=``, ``show=`` and
``hide=`` of :func:`render` and :class:`Renderer` accept (docs/labels.md)."""
from __future__ import annotations

import operator
import os
import warnings
from typing import Any, List, Optional, Sequence, Tuple

import numpy as np

from . import _kdskip
from ._args import _caller_level, _int_arg
from ._kdskip import Label, LabelTable, TransferFunction
from ._tf import TransferFunctionWarning
from ._volume import _volume_array

_INT32 = np.iinfo(np.int32)


def _label_array(volume: Any) -> np.ndarray:
    """A label volume as the library views it: integer dtypes it does not read
    (bool, uint32, int64, uint64) converted to int32 when every id fits, a
    ValueError otherwise. Float volumes are the library's to refuse."""
    a = np.asarray(volume)
    if a.dtype == np.bool_:
        a = a.view(np.uint8)
    elif a.dtype.kind in "iu" and a.dtype.newbyteorder("=") not in (np.uint8, np.int8, np.uint16, np.int16, np.int32):
        lo, hi = (int(a.min()), int(a.max())) if a.size else (0, 0)
        if lo < _INT32.min or hi > _INT32.max:
            raise ValueError(f"labels: label ids are 32-bit integers, this {a.dtype} volume holds {lo}..{hi}")
        a = a.astype(np.int32)
    return _volume_array(a)


def label_counts(volume: Any, threads: Optional[int] = None) -> Tuple[np.ndarray, np.ndarray]:
    """The distinct values of a label volume (an integer array ``[z, y, x]``;
    bool, uint32 and int64 ones are converted when the ids fit in int32) and
    how many voxels hold each: ``(ids, counts)``, int64 arrays sorted by id,
    as ``np.unique(volume, return_counts=True)`` gives them, in one parallel
    pass. A float volume is a :class:`UnsupportedError`."""
    threads = _kdskip.default_threads() if threads is None else _int_arg("threads", threads)
    return _kdskip.label_counts(_label_array(volume), threads)


def _is_table(spec: Any) -> bool:
    """Whether ``labels=`` names a table (True, a path, a LabelTable, a list of
    entries) rather than being the label volume itself."""
    if spec is True or isinstance(spec, (str, bytes, os.PathLike, LabelTable)):
        return True
    return isinstance(spec, (list, tuple)) and len(spec) > 0 and all(isinstance(e, (Label, dict)) for e in spec)


def _label_args(volume: Any, labels: Any, label_table: Any) -> Tuple[Any, Any]:
    """``(volume, table)`` from the two spellings: ``volume, labels=TABLE``
    and ``labels=VOLUME, label_table=TABLE`` (TABLE None: the default one).
    table is None for a volume that is not a label volume."""
    if labels is None or labels is False:
        if label_table is not None:
            raise ValueError("label_table= goes with labels=: labels=VOLUME, label_table=TABLE, "
                             "or the volume first with labels=TABLE")
        return volume, None
    if _is_table(labels):
        if label_table is not None:
            raise ValueError("give the label table once: labels=TABLE or label_table=TABLE")
        return volume, labels
    if volume is not None:
        raise ValueError("give the label volume once: as the first argument with labels=True (or a table), "
                         "or as labels=VOLUME")
    return labels, True if label_table is None else label_table


def _ids(name: str, ids: Any) -> List[int]:
    try:
        return [operator.index(i) for i in np.ravel(ids)]
    except TypeError:
        raise TypeError(f"{name} must be label ids (integers), got {ids!r}") from None


def _table(spec: Any) -> LabelTable:
    """The LabelTable ``labels=`` names; True: an empty one (every id then
    gets its default entry)."""
    if spec is True:
        return LabelTable([])
    if isinstance(spec, LabelTable):
        return spec
    if isinstance(spec, (str, bytes, os.PathLike)):
        return LabelTable.load(spec)
    if isinstance(spec, (list, tuple)):
        return LabelTable(spec)
    raise TypeError("labels must be True, a label table file, a kdskip.LabelTable, a list of labels or the label "
                    f"volume, got {type(spec).__name__}")


def _shown_table(spec: Any, present: Sequence[int], show: Any, hide: Any) -> LabelTable:
    """The table of `spec` completed with the default entry of each id of the
    volume it lacks, then `show` (only these) or `hide` (these not) applied."""
    if show is not None and hide is not None:
        raise ValueError("give show= or hide=, not both")
    table = _table(spec).completed(list(present))
    for name, ids in (("show", show), ("hide", hide)):
        if ids is None:
            continue
        ids = _ids(name, ids)
        absent = [i for i in ids if i not in table]
        if absent:
            raise ValueError(f"{name}: no label {absent[0]} in the volume or the table")
        if name == "show":
            table.show_only(ids)
        else:
            for i in ids:
                table.set_visible(i, False)
    return table


def _label_tf(table: LabelTable, present: Sequence[int]) -> TransferFunction:
    """The table's TF over the volume's ids, warning when it shows none."""
    tf = table.transfer_function(list(present))
    if not tf.visible:
        warnings.warn("no label of the volume is shown: nothing is visible", TransferFunctionWarning,
                      stacklevel=_caller_level())
    return tf
