# SPDX-License-Identifier: Apache-2.0
"""The package itself: stubs, docstrings, the GIL, the README example."""
from __future__ import annotations

import inspect
import pickle
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, blobs, need_data

import kdskip

PACKAGE = Path(kdskip.__file__).parent


def test_stubs_and_docstrings():
    assert (PACKAGE / "__init__.pyi").is_file() and (PACKAGE / "py.typed").is_file()
    stub = (PACKAGE / "__init__.pyi").read_text()
    for name in kdskip.__all__:
        assert re.search(rf"\b{name}\b", stub), f"{name} missing from the stub"
        assert getattr(kdskip, name) is not None
    for f in (kdskip.build, kdskip.load, kdskip.transfer_function, kdskip.Builder, kdskip.Tree,
              kdskip.Tree.rebuild, kdskip.Builder.build, kdskip.TransferFunction):
        assert f.__doc__ and len(f.__doc__) > 20, f


def test_public_names_are_kdskip_names():
    """The package's code lives in private modules (python/kdskip/_*.py);
    what they define is still shown, documented and pickled as kdskip.<name>."""
    for name in kdskip.__all__:
        obj = getattr(kdskip, name)
        if (inspect.isclass(obj) or inspect.isfunction(obj)) and obj is not kdskip.TransferFunction:
            assert (obj.__module__, obj.__qualname__) == ("kdskip", name)
    assert repr(kdskip.Tree) == "<class 'kdskip.Tree'>"
    image = np.zeros((2, 3, 4), np.uint8).view(kdskip.Image)
    back = pickle.loads(pickle.dumps(image))
    assert type(back) is kdskip.Image and np.array_equal(back, image)



def test_import_leaves_json_for_later():
    """`import kdskip` stays light: json (a few ms) is imported only for a
    preset given as a dict or list."""
    code = ("import sys, numpy; before = set(sys.modules); import kdskip; "
            "print(sorted(set(sys.modules) - before))")
    added = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert "'json'" not in added, added
    assert "kdskip._tree" in added  # it does list what kdskip imports

def test_constants():
    assert {"ser", "ser-split", "par"} <= set(kdskip.BUILDERS) and kdskip.DEFAULT_BUILDER in kdskip.BUILDERS
    assert [d.name for d in kdskip.DTYPES] == ["uint8", "int8", "uint16", "int16", "int32", "float32", "float64"]


def test_gil_released_during_build():
    """A Python thread keeps running while a build runs in C++."""
    volume = np.tile(blobs(shape=(80, 80, 80)), (3, 3, 3))
    builder = kdskip.Builder(volume, builder="ser", threads=1)
    counter = [0]
    stop = threading.Event()

    def count():
        while not stop.is_set():
            counter[0] += 1

    old = sys.getswitchinterval()
    sys.setswitchinterval(0.001)
    t = threading.Thread(target=count)
    t.start()
    try:
        time.sleep(0.05)
        c0, t0 = counter[0], time.perf_counter()
        builder.build(alpha_range=(1, 255))  # one long C++ call (a serial full SVT)
        c1, t1 = counter[0], time.perf_counter()
        time.sleep(t1 - t0)
        c2, t2 = counter[0], time.perf_counter()
    finally:
        stop.set()
        t.join()
        sys.setswitchinterval(old)
    during, idle = (c1 - c0) / (t1 - t0), (c2 - c1) / (t2 - t1)
    # Held, the GIL would let the counter run for a millisecond or two at most
    # (a ratio near 0.01); released, it runs all along (near 1, less on a busy machine).
    assert during > 0.1 * idle, (during, idle, t1 - t0)


def readme_python_example() -> str:
    text = (REPO / "README.md").read_text()
    m = re.search(r"^## Python\n.*?```python\n(.*?)```", text, re.S | re.M)
    assert m, "README.md has no Python section with a python code block"
    return m.group(1)


def test_readme_example(monkeypatch, capsys):
    code = readme_python_example()
    if "../shared/data" in code:
        need_data(REPO.parent / "shared" / "data")  # the README's path, whatever KDSKIP_DATA_DIR says
    monkeypatch.chdir(REPO)  # the example's paths are relative to the repository
    exec(compile(code, "README.md", "exec"), {"__name__": "__readme__"})
    assert capsys.readouterr().out  # it prints something


def test_threads_default():
    b = kdskip.Builder(np.zeros((2, 2, 2), np.uint8))
    assert b.threads >= 1
    assert "Builder" in repr(b)
