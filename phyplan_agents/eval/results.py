"""Where results live and how they are written and read.

One JSON file per (split, agent, task, seed)::

    <root>/<split>/<agent>/<task>/seed<k>.json

While a unit runs, every finished context is written at once to
``<root>/<split>/<agent>/<task>/seed<k>.partial/context<i>.json`` (and the fit runs to
``fits.json`` there), so an interrupted run resumes at the next context. When all contexts are done
they are assembled into the unit file and the partial folder is removed. Every file is written
atomically (:func:`phyplan_envs.files.atomic_write`): a reader never sees half a file.
"""
from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

import phyplan_envs
from phyplan_envs.files import atomic_write

#: Bump when the layout of a result file changes.
SCHEMA_VERSION = 2  # 2: the preset and the agent's configuration (and its hash); the test seed
SPLITS = ("dev", "test")
DEFAULT_ROOT = Path("results")


def unit_path(root: str | os.PathLike, split: str, agent: str, task: str, seed: int) -> Path:
    """The result file of one (split, agent, task, seed)."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    return Path(root) / split / agent / task / f"seed{seed}.json"


def setting_root(root: str | os.PathLike, setting: str) -> Path:
    """The results folder of one env setting: ``root`` itself for the ideal setting (where results
    always were), ``root/<setting>`` for another, so that the settings' results are kept apart."""
    if setting not in phyplan_envs.SETTING_NAMES:
        raise ValueError(f"setting must be one of {phyplan_envs.SETTING_NAMES}, got {setting!r}")
    return Path(root) if setting == "ideal" else Path(root) / setting


def agents_with_results(root: str | os.PathLike, split: str) -> list[str]:
    """The names of the agents with at least one finished result file under ``root`` in ``split``."""
    folder = Path(root) / split
    return sorted(agent.name for agent in folder.glob("*") if agent.is_dir() and any(agent.glob("*/seed*.json")))


def partial_dir(unit_file: Path) -> Path:
    """The folder of per-context files of a unit that is still running."""
    return unit_file.with_suffix(".partial")


def context_file(unit_file: Path, index: int) -> Path:
    return partial_dir(unit_file) / f"context{index:04d}.json"


def _to_json(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def write_json_atomic(path: Path, data: Any) -> None:
    """Write ``data`` as JSON to ``path`` so that the file is either the old one or the whole new one."""
    atomic_write(path, json.dumps(data, indent=1, default=_to_json, allow_nan=True))


class CorruptResultFile(ValueError):
    """A result file that is not valid JSON (e.g. truncated by a full disk or a copy cut short)."""


def read_json(path: Path) -> Any:
    """The JSON in ``path``; raises :class:`CorruptResultFile`, naming the file, when it is not valid JSON."""
    with open(path) as file:
        try:
            return json.load(file)
        except json.JSONDecodeError as error:
            raise CorruptResultFile(f"{path} is not valid JSON ({error.msg} at line {error.lineno}; truncated?): "
                                    "delete it or use --force") from None


def remove_partials(unit_file: Path) -> None:
    """Delete a unit's per-context files (once they are assembled into the unit file)."""
    shutil.rmtree(partial_dir(unit_file), ignore_errors=True)


def remove_unit(unit_file: Path) -> None:
    """Delete a unit's result and any partial contexts (``--force``)."""
    unit_file.unlink(missing_ok=True)
    remove_partials(unit_file)


# --- reading the metrics of a context record -------------------------------------------------------
#: The regret of a context before any trial (no reward yet): what a context that failed before its
#: first trial counts at.
NO_TRIAL_REGRET = 1.0


def regret_curve(context: dict, budget: int) -> list[float]:
    """Best-so-far regret after 1..budget trials (``1 - max_{j<=t} R_j``).

    A context that ended early (a success, or a failure) keeps its regret so far for the trials it
    did not play: a failed context counts, at the regret it had reached (:data:`NO_TRIAL_REGRET`
    if it played no trial), so an agent that crashes on hard contexts is not flattered.
    """
    curve: list[float] = []
    best = -math.inf
    for trial in context["trials"]:
        best = max(best, trial["reward"])
        curve.append(1.0 - best)
    filler = curve[-1] if curve else NO_TRIAL_REGRET
    return (curve + [filler] * budget)[:budget]


def reasoning_times(context: dict) -> list[float]:
    """The agent's thinking time before each trial: ``reset`` and ``act`` for the first, then the
    previous ``observe`` and this ``act`` (so planning moved into ``observe`` still counts)."""
    previous = context["reset_s"]
    times = []
    for trial in context["trials"]:
        times.append(previous + trial["act_s"])
        previous = trial["observe_s"]
    return times
