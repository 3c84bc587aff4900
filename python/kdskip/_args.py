# SPDX-License-Identifier: Apache-2.0
"""The library's defaults that the signatures take, and the argument checks
and conversions every part of the package shares."""
from __future__ import annotations

import operator
import os
import sys
from typing import Any, Dict, Tuple

from . import _kdskip

#: Builder names accepted by ``builder=`` (all return the same tree).
BUILDERS: Tuple[str, ...] = tuple(_kdskip.builder_names())
DEFAULT_BUILDER: str = _kdskip.default_builder
#: The library's defaults, which the signatures take (the CLI's too):
#: ``{"builder": ..., "tf_range": ..., "build": {"mode", "dl", "leaf_div", "gain_div"},
#: "render": {"skip", "mode", "dl", "leaf_div", "gain_div", "size", "camera",
#: "fov", "ortho", "step", "shading", "transparent"}}``.
DEFAULTS: Dict[str, Any] = _kdskip.defaults
_BUILD = DEFAULTS["build"]
_RENDER = DEFAULTS["render"]

_INT32_MAX = 2**31 - 1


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


def _caller_level() -> int:
    """The stacklevel of the first frame outside this package, for warnings
    that point at the user's line (build, Builder.build, render, ...)."""
    here = os.path.dirname(os.path.abspath(__file__))
    frame, level = sys._getframe(2), 2  # 1: the function that warns
    while frame is not None and os.path.dirname(os.path.abspath(frame.f_code.co_filename)) == here:
        frame, level = frame.f_back, level + 1
    return level
