# SPDX-License-Identifier: Apache-2.0
"""The Python examples of the user docs (README.md, docs/*.md) run as shown.

Each ```python block runs in a scratch folder laid out as the docs assume:
`../shared/data` holds the real volumes (KDSKIP_DATA_DIR) and `docs/` is the
repository's. (The C++ side of the same check: tests/doc_commands.py.)"""
from __future__ import annotations

import os
import re

import pytest

from conftest import DATA, REPO, need_data

DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
EXAMPLES = [(doc, i, block) for doc in DOCS
            for i, block in enumerate(re.findall(r"^```python\n(.*?)^```", doc.read_text(), flags=re.S | re.M))]


def test_the_docs_have_python_examples():
    assert any(doc.name == "README.md" for doc, _, _ in EXAMPLES)


@pytest.mark.parametrize("doc,index,code", EXAMPLES,
                         ids=[f"{d.relative_to(REPO)}#{i}" for d, i, _ in EXAMPLES])
def test_a_documented_python_example_runs(tmp_path, monkeypatch, doc, index, code):
    work = tmp_path / "work"
    work.mkdir()
    (work / "docs").symlink_to(REPO / "docs")
    if "../shared/data" in code:
        (tmp_path / "shared").mkdir()
        (tmp_path / "shared" / "data").symlink_to(need_data(DATA).resolve())
    monkeypatch.chdir(work)
    exec(compile(code, f"{doc.relative_to(REPO)} (example {index})", "exec"), {"__name__": "__doc_example__"})
