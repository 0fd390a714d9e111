"""The repository is self-contained: no tracked file points at the design notes outside it.

The specification this project started from lived next to the repository; its content is now in
``docs/tasks.md`` and ``docs/algorithms.md``. The names searched for are built from pieces so that
this file does not match itself.
"""
from __future__ import annotations

import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUTSIDE_REFERENCES = ("../" + "shared", "TASKS" + ".md", "ALGORITHMS" + ".md", "ARCHITECTURE" + ".md")


def tracked_files() -> list[pathlib.Path]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: the tracked files are unknown")
    listing = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True, capture_output=True).stdout
    return [ROOT / name for name in listing.decode().split("\0") if name]


def test_no_tracked_file_points_outside_the_repository():
    offenders = []
    for path in tracked_files():
        if not path.is_file():  # deleted in the working tree but still in the index
            continue
        text = path.read_bytes().decode("utf-8", errors="ignore")
        for line_number, line in enumerate(text.splitlines(), 1):
            offenders += [f"{path.relative_to(ROOT)}:{line_number}: {name}" for name in OUTSIDE_REFERENCES
                          if name in line]
    assert not offenders, "files that point outside the repository:\n" + "\n".join(offenders)
