#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Runs every kdskip command the user docs show, as a user would copy it.

A documented command that no longer runs is a bug, so this test (ctest
`doc_commands`) reads README.md and docs/*.md (not docs/design/, the history)
and checks two things:

1. Every command line of a ```sh block that starts with `build/kdskip` runs
   and exits 0. The lines of one file run in order in one scratch folder laid
   out as the docs assume: `build/` is the build under test, `docs/` the
   repository's, and `../shared/data` the real volumes (KDSKIP_DATA_DIR). A
   command that reads the real volumes is skipped without them (said in the
   output, and a failure with KDSKIP_REQUIRE_DATA=1).
2. Every option named in a synopsis (an inline `kdskip SUBCOMMAND ...` span)
   exists: it appears in `kdskip SUBCOMMAND --help`.

Usage: doc_commands.py SOURCE_DIR KDSKIP_BINARY [DATA_DIR]  (KDSKIP_DATA_DIR overrides DATA_DIR)
"""
from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

# Long documented runs get this long; anything beyond is a failure.
COMMAND_TIMEOUT_S = 600


def user_docs(source: Path) -> list[Path]:
    return [source / "README.md", *sorted((source / "docs").glob("*.md"))]


def shell_commands(text: str) -> list[str]:
    """The `build/kdskip ...` command lines of the ```sh blocks, with
    backslash continuations joined."""
    commands = []
    for block in re.findall(r"^```sh\n(.*?)^```", text, flags=re.S | re.M):
        joined = re.sub(r"\\\n\s*", " ", block)
        for line in joined.splitlines():
            line = line.split(" #", 1)[0].strip()  # a trailing comment is the doc's, not the shell's
            if line.startswith("build/kdskip"):
                commands.append(line)
    return commands


def synopses(text: str) -> list[tuple[str, list[str]]]:
    """(subcommand, options) of every inline `kdskip SUBCOMMAND ...` span."""
    found = []
    for span in re.findall(r"`((?:build/)?kdskip [a-z]+[^`]*)`", text):
        words = span.split()
        sub = words[1]
        options = sorted(set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", span)))
        if options:
            found.append((sub, options))
    return found


def sandbox(root: Path, source: Path, binary: Path, data: Path) -> Path:
    """A folder laid out as the docs assume; returns the working directory."""
    work = root / "work"
    (work / "build").mkdir(parents=True)
    (work / "build" / "kdskip").symlink_to(binary)
    (work / "docs").symlink_to(source / "docs")
    (root / "shared").mkdir()
    if data.is_dir():
        (root / "shared" / "data").symlink_to(data)
    return work


def main() -> int:
    source, binary = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
    default_data = sys.argv[3] if len(sys.argv) > 3 else source.parent / "shared" / "data"
    data = Path(os.environ.get("KDSKIP_DATA_DIR") or default_data).resolve()
    require_data = os.environ.get("KDSKIP_REQUIRE_DATA", "") not in ("", "0")
    failures, ran, skipped, options_checked = [], 0, 0, 0
    helps: dict[str, str] = {}

    for doc in user_docs(source):
        text = doc.read_text()
        name = doc.relative_to(source)
        for sub, options in synopses(text):
            if sub not in helps:
                out = subprocess.run([binary, sub, "--help"], capture_output=True, text=True)
                helps[sub] = out.stdout if out.returncode == 0 else ""
                if out.returncode != 0:
                    failures.append(f"{name}: `kdskip {sub} --help` failed: {out.stderr.strip()}")
            options_checked += len(options)
            missing = [o for o in options if not re.search(re.escape(o) + r"(?![\w-])", helps[sub])]
            if helps[sub] and missing:
                failures.append(f"{name}: `kdskip {sub}` has no option {', '.join(missing)} (its --help)")

        commands = shell_commands(text)
        if not commands:
            continue
        with tempfile.TemporaryDirectory(prefix="kdskip-doc-") as tmp:
            work = sandbox(Path(tmp), source, binary, data)
            for command in commands:
                if "../shared/data" in command and not data.is_dir():
                    skipped += 1
                    print(f"kdskip: real-volume test without its data: {name}: {command}")
                    if require_data:
                        failures.append(f"{name}: no data for `{command}` (KDSKIP_REQUIRE_DATA is set)")
                    continue
                print(f"{name}: {command}", flush=True)
                try:
                    run = subprocess.run(shlex.split(command), cwd=work, capture_output=True, text=True,
                                         timeout=COMMAND_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    failures.append(f"{name}: `{command}` ran past {COMMAND_TIMEOUT_S} s")
                    continue
                ran += 1
                if run.returncode != 0:
                    failures.append(f"{name}: `{command}` exited {run.returncode}: {run.stderr.strip()}")

    print(f"{ran} documented commands ran, {skipped} skipped for want of data, "
          f"{options_checked} synopsis options checked")
    for failure in failures:
        print("FAIL:", failure)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
