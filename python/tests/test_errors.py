# SPDX-License-Identifier: Apache-2.0
"""Bad input raises a clear Python exception carrying the library's message."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import blobs

import kdskip

VOL = blobs(shape=(8, 9, 10))


@pytest.mark.parametrize("shape", [(10,), (9, 10), (2, 8, 9, 10)])
def test_wrong_ndim(shape):
    with pytest.raises(ValueError, match="3-D array"):
        kdskip.build(np.zeros(shape, np.uint8), alpha_range=(1, 2))


@pytest.mark.parametrize("dtype", [np.complex64, np.uint32, np.int64, np.uint64, np.float16, np.bool_, object])
def test_unsupported_dtype(dtype):
    with pytest.raises(TypeError, match="unsupported volume dtype"):
        kdskip.build(np.zeros((4, 4, 4), dtype), alpha_range=(1, 2))
    with pytest.raises(TypeError, match="unsupported volume dtype"):
        kdskip.Builder(np.zeros((4, 4, 4), dtype))


def test_empty_volume():
    with pytest.raises(ValueError, match="extent 0"):
        kdskip.build(np.zeros((0, 4, 4), np.uint8), alpha_range=(1, 2))


def test_tf_both_or_neither():
    with pytest.raises(ValueError, match="exactly one of tf and alpha_range"):
        kdskip.build(VOL, tf={"Points": [0, 1, 0.5, 0]}, alpha_range=(1, 2))
    with pytest.raises(ValueError, match="exactly one of tf and alpha_range"):
        kdskip.build(VOL)
    tree = kdskip.build(VOL, alpha_range=(1, 2))
    with pytest.raises(ValueError, match="exactly one"):
        tree.rebuild()


def test_bad_alpha_range():
    with pytest.raises(ValueError, match="LO must not exceed HI"):
        kdskip.build(VOL, alpha_range=(5, 1))
    with pytest.raises(ValueError, match=r"\(lo, hi\)"):
        kdskip.build(VOL, alpha_range=(1, 2, 3))
    with pytest.raises(ValueError, match=r"\(lo, hi\)"):
        kdskip.build(VOL, alpha_range="1:2")


@pytest.mark.parametrize("param", ["dl", "leaf_div", "gain_div"])
def test_bad_params(param):
    with pytest.raises(ValueError, match=param.replace("_", "[-_]") + " must be at least 1"):
        kdskip.build(VOL, alpha_range=(1, 2), **{param: 0})
    with pytest.raises(ValueError, match="32 bits"):
        kdskip.build(VOL, alpha_range=(1, 2), **{param: 2**40})
    with pytest.raises(TypeError, match="integer"):
        kdskip.build(VOL, alpha_range=(1, 2), **{param: 2.5})


def test_bad_builder_mode_threads():
    with pytest.raises(ValueError, match='unknown builder "fastest"'):
        kdskip.build(VOL, alpha_range=(1, 2), builder="fastest")
    with pytest.raises(ValueError, match='unknown mode "cells"'):
        kdskip.build(VOL, alpha_range=(1, 2), mode="cells")
    with pytest.raises(ValueError, match="threads"):
        kdskip.build(VOL, alpha_range=(1, 2), threads=0)
    with pytest.raises(TypeError):
        kdskip.build(VOL, alpha_range=(1, 2), mode=1)


@pytest.mark.parametrize("threads", [kdskip.DEFAULTS["max_threads"] + 1, 50000, 100000])
def test_too_many_threads(threads):
    # Once a crash inside the OpenMP runtime; now the library's ValueError.
    most = kdskip.DEFAULTS["max_threads"]
    with pytest.raises(ValueError, match=f"threads must be at most {most}, got {threads}"):
        kdskip.build(VOL, alpha_range=(1, 2), threads=threads)
    with pytest.raises(ValueError, match=f"threads must be at most {most}"):
        kdskip.Builder(VOL, threads=threads)
    with pytest.raises(ValueError, match=f"threads must be at most {most}"):
        kdskip.Renderer(VOL, threads=threads)


def test_most_threads_builds_the_one_thread_tree():
    most = kdskip.DEFAULTS["max_threads"]
    assert most >= kdskip.Builder(VOL).threads
    assert kdskip.build(VOL, alpha_range=(1, 2), threads=most) == kdskip.build(VOL, alpha_range=(1, 2), threads=1)


def test_preset_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such file"):
        kdskip.build(VOL, tf=str(tmp_path / "missing.json"))
    with pytest.raises(OSError, match="is a directory"):
        kdskip.build(VOL, tf=tmp_path)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="malformed JSON"):
        kdskip.build(VOL, tf=bad)
    with pytest.raises(ValueError, match="has no opacity"):
        kdskip.build(VOL, tf={"Name": "x"})
    with pytest.raises(ValueError, match="not a multiple of 4"):
        kdskip.build(VOL, tf={"Points": [0, 1]})
    with pytest.raises(ValueError, match="non-number"):
        kdskip.build(VOL, tf={"Points": [0, "a", 0.5, 0]})
    with pytest.raises(ValueError, match="no presets"):
        kdskip.build(VOL, tf=[])
    with pytest.raises(ValueError, match="JSON-serializable"):
        kdskip.build(VOL, tf={"Points": [object()]})
    with pytest.raises(TypeError, match="tf must be"):
        kdskip.build(VOL, tf=42)


def test_error_messages_are_single_exceptions():
    """A library error is a plain ValueError, not a RuntimeError or crash."""
    try:
        kdskip.build(VOL, alpha_range=(1, 2), builder="fastest")
    except ValueError as e:
        assert type(e) is ValueError and "known: ser, ser-split, par" in str(e)
    else:
        pytest.fail("no exception")


# The library's error codes and the Python exceptions they become
# (python/src/bindings.cpp, exception_type): chosen by code, not by message.
CODE_TYPES = {
    "argument": ValueError,
    "format": ValueError,
    "not_found": FileNotFoundError,
    "io": OSError,
    "unsupported": kdskip.UnsupportedError,
    "out_of_memory": MemoryError,
    "internal": RuntimeError,
}


@pytest.mark.parametrize("code", sorted(CODE_TYPES))
def test_error_code_mapping(code):
    # A message that would have fooled the old text matching ("no such file").
    message = "x.raw: no such file, says a message of code " + code
    with pytest.raises(CODE_TYPES[code]) as e:
        kdskip._kdskip._raise_error(code, message)
    assert type(e.value) is CODE_TYPES[code]
    assert str(e.value) == message and e.value.code == code


def test_unsupported_is_value_and_not_implemented_error(tmp_path):
    assert issubclass(kdskip.UnsupportedError, ValueError)
    assert issubclass(kdskip.UnsupportedError, NotImplementedError)
    nifti2 = tmp_path / "v.nii"
    nifti2.write_bytes(b"\x1c\x02" + b"\0" * 346)  # sizeof_hdr 540: NIfTI-2
    with pytest.raises(kdskip.UnsupportedError, match="NIfTI-2") as e:
        kdskip.load(nifti2)
    assert e.value.code == "unsupported"


def test_codes_at_real_throw_sites(tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        kdskip.load(tmp_path / "missing_4x4x4_uint8.raw")
    assert e.value.code == "not_found"
    short = tmp_path / "short_4x4x4_uint8.raw"
    short.write_bytes(b"\0" * 10)
    with pytest.raises(ValueError) as e:
        kdskip.load(short)
    assert e.value.code == "format"
    with pytest.raises(ValueError) as e:
        kdskip.build(VOL, alpha_range=(1, 2), dl=0)
    assert e.value.code == "argument"
