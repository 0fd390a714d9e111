"""What produced a result: the package version, its git commit and the versions of the software under it.

Every result file records :func:`software_versions`; the leaderboard prints them, and every CLI's
``--version`` shows them. Versions are read from package metadata, so nothing heavy (torch) is imported.
"""
from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
import os
import platform
import subprocess
from collections.abc import Collection
from pathlib import Path

from phyplan_envs import __version__
from phyplan_envs._version import MUJOCO_VERSION

#: Result files, which change nothing that runs: the unit files in the subfolders of the committed
#: results folder (``leaderboard_results/<setting>/...``), left out of :func:`git_commit`'s and
#: :func:`code_identity`'s view of the tree, so a long run's finished units do not make the units
#: after them ``+dirty``. Files at its top (the freeze record and its test seed, which the paper preset
#: reads) still count.
RESULT_FILES = ":(exclude,glob)leaderboard_results/*/**"

#: Distributions whose versions a result depends on (``None`` where one is not installed).
RECORDED_DISTRIBUTIONS = {"mujoco": "mujoco", "gymnasium": "gymnasium", "torch": "torch"}


@functools.cache
def git_commit(source: Path = Path(__file__).resolve().parents[2]) -> str | None:
    """The commit of the checkout ``source`` (by default the one the package is imported from), if it is
    one; ``+dirty`` when the tree differs from it: a changed tracked file, or an untracked one that git
    does not ignore (a new module can change what runs as much as an edit); result files
    (:data:`RESULT_FILES`) do not count."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=source, capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=normal", "--", ".",
                                RESULT_FILES], cwd=source,
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):  # no git, or not a checkout (an installed wheel)
        return None
    return commit + ("+dirty" if dirty else "")


@functools.cache
def code_identity(source: Path = Path(__file__).resolve().parents[2]) -> str:
    """What identifies the code that runs: the checkout's commit; in a dirty checkout the commit and a
    digest of its changes (``<commit>+dirty:<digest>``: the diff against the commit and every untracked
    file git does not ignore, names and contents), so two different edits never share an identity;
    for an installed package (no checkout), its version, e.g. ``phyplan 0.1.0``."""
    commit = git_commit(source)
    if commit is None:
        return f"phyplan {__version__}"
    if not commit.endswith("+dirty"):
        return commit
    digest = hashlib.sha256()
    try:
        digest.update(subprocess.run(["git", "diff", "HEAD", "--binary", "--", ".", RESULT_FILES], cwd=source,
                                     capture_output=True, timeout=60, check=True).stdout)
        untracked = subprocess.run(["git", "ls-files", "--others", "--exclude-standard", "-z", "--", ".",
                                    RESULT_FILES], cwd=source,
                                   capture_output=True, timeout=60, check=True).stdout.split(b"\0")
        for name in sorted(filter(None, untracked)):
            digest.update(name + b"\0" + (source / name.decode()).read_bytes())
    except (OSError, subprocess.SubprocessError):
        return f"{commit}:unknown-changes-{os.getpid()}"  # changes that cannot be read match nothing
    return f"{commit}:{digest.hexdigest()[:16]}"


def is_installed(module: str) -> bool:
    """Whether ``module`` can be imported here, without importing it."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # e.g. a parent package that cannot be imported
        return False


def _installed_version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def software_versions() -> dict[str, str | None]:
    """``phyplan``, ``git_commit``, ``python`` and the versions of :data:`RECORDED_DISTRIBUTIONS`."""
    return {"phyplan": __version__, "git_commit": git_commit(), "python": platform.python_version(),
            **{key: _installed_version(name) for key, name in RECORDED_DISTRIBUTIONS.items()}}


def describe_versions(versions: dict[str, str | None]) -> str:
    """One line, e.g. ``phyplan 0.1.0 (git 1a2b3c4d), Python 3.11.7, mujoco 3.2.0, gymnasium 1.0.0, torch 2.4.0``."""
    commit = versions.get("git_commit")
    text = f"phyplan {versions.get('phyplan')}" + (f" (git {commit[:8]}{'+dirty' if commit.endswith('+dirty') else ''})"
                                                   if commit else "")
    others = [f"Python {versions.get('python')}"] + [f"{key} {versions[key]}" for key in RECORDED_DISTRIBUTIONS
                                                       if versions.get(key)]
    return ", ".join([text, *others])


def mujoco_warning(recorded: Collection[str], where: str) -> str | None:
    """One line when the installed MuJoCo is not the one results were recorded with, else None.

    :param recorded: the MuJoCo versions of the result files that will be read (their
        ``run.software.mujoco``); empty for a fresh run, which is compared with the pinned
        :data:`~phyplan_envs._version.MUJOCO_VERSION` the committed results were recorded with.
    :param where: the results folder, for the message.
    """
    installed = _installed_version("mujoco")
    expected = set(recorded) or {MUJOCO_VERSION}
    if installed is None or expected == {installed}:
        return None
    versions = " and ".join(sorted(expected))
    source = f"the results in {where} were recorded with {versions}" if recorded else \
        f"this package pins {MUJOCO_VERSION}, with which its committed results were recorded"
    # Other releases keep the calibrated physics within tolerance but not bit for bit.
    return (f"warning: MuJoCo {installed} is installed; {source}, so rerun trials may land millimetres to "
            "centimetres apart and table cells move within their errors (docs/tasks.md, 'MuJoCo versions')")
