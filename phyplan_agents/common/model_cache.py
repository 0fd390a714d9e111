"""Trained models on disk, one file per (agent, task, seed, configuration fingerprint), written
atomically, so a rerun (more contexts, ``--force``, a refit after a crash) loads instead of training.

* :func:`default_cache_dir`: where the models go (``$PHYPLAN_MODEL_CACHE``; ``off`` disables it);
* :class:`ModelCache`: the file of one fit, and writing it atomically;
* :func:`fingerprint_of`, :func:`task_fingerprint_of`: what identifies a trained model.

Each model file has a record beside it (``seed<s>-<digest>.record.json``): the code that trained it
(:func:`~phyplan_agents.eval.provenance.code_identity`: the commit, with a digest of the local
changes in a dirty checkout), its fingerprint, the real trials it spent and its training time. A
cached model counts, and is loaded, only when its record shows the same code and the same
fingerprint; other models are trained again. The agent returns the record from ``fit``, and the harness writes it
into the unit's result file (``fits[i].model``), so every learning unit says how its model was trained.
"""
from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym

from phyplan_agents.eval.provenance import code_identity
from phyplan_envs import make_task
from phyplan_envs.files import atomic_path, cache_dir


def default_cache_dir() -> Path | None:
    """``$PHYPLAN_MODEL_CACHE`` (``off`` disables caching), else ``models`` in phyplan's cache folder
    (``$PHYPLAN_CACHE_DIR``, else ``~/.cache/phyplan``)."""
    setting = os.environ.get("PHYPLAN_MODEL_CACHE")
    if setting is not None:
        return None if setting.strip().lower() in ("", "off", "0", "none") else Path(setting).expanduser()
    return cache_dir() / "models"


class ModelCache:
    """Trained models of one agent, one file per (task, seed, configuration fingerprint).

    :param directory: the cache folder; ``None`` disables the cache (nothing is read or written).
    :param agent: the agent's folder name inside it, e.g. ``"dqn"``.
    """

    def __init__(self, directory: str | os.PathLike | None, agent: str):
        self.directory = None if directory is None else Path(directory)
        self.agent = agent

    def path(self, task_id: str, seed: int, fingerprint: dict[str, Any], suffix: str) -> Path | None:
        """Where the model of this fit lives (``None`` when caching is off). ``fingerprint`` holds
        everything that changes the trained model: the config and the number of real samples."""
        if self.directory is None:
            return None
        digest = hashlib.sha256(json.dumps(fingerprint, sort_keys=True, default=str).encode()).hexdigest()[:16]
        return self.directory / self.agent / task_id.replace("/", "_") / f"seed{seed}-{digest}{suffix}"

    @staticmethod
    def write(path: Path | None, write_to: Callable[[Path], None], record: dict[str, Any]) -> None:
        """Write a model with ``write_to(temporary_path)`` and then its ``record``, each moved into place
        atomically, so a reader never sees half a file and a record always has its model (two
        processes fitting the same model just race to it). The cache only saves time: a model that
        cannot be written (a folder that cannot be created, a full disk) is a warning, not a failed fit."""
        if path is None:
            return
        try:
            with atomic_path(path) as temporary:
                write_to(temporary)
            with atomic_path(record_path(path)) as temporary:
                temporary.write_text(json.dumps(record, indent=1, sort_keys=True, default=str))
        except OSError as error:
            warnings.warn(f"not caching the trained model: {error}", stacklevel=2)

    @staticmethod
    def reusable(path: Path | None, fingerprint: dict[str, Any]) -> dict[str, Any] | None:
        """The record of the cached model at ``path`` if it counts here (same code, same fingerprint), else
        None: then the model is trained again."""
        if path is None or not path.exists() or not record_path(path).exists():
            return None
        try:
            record = json.loads(record_path(path).read_text())
        except (OSError, ValueError):
            return None
        same_fingerprint = record.get("fingerprint") == json.loads(json.dumps(fingerprint, default=str))
        return record if record.get("code") == code_identity() and same_fingerprint else None


def record_path(model: Path) -> Path:
    """Where the record of the model file ``model`` is."""
    return model.with_suffix(".record.json")


def fit_record(fingerprint: dict[str, Any], real_trials: int, wall_s: float, cpu_s: float) -> dict[str, Any]:
    """The record of a model trained now by this code on ``real_trials`` real trials."""
    return {"code": code_identity(), "fingerprint": json.loads(json.dumps(fingerprint, default=str)),
            "real_trials": int(real_trials), "wall_s": float(wall_s), "cpu_s": float(cpu_s),
            "trained_at": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}


def fingerprint_of(config: Any, samples: int, version: int = 1, task: dict[str, Any] | None = None) -> dict[str, Any]:
    """What identifies a trained model: the config dataclass's fields (less ``cache_dir``, where it is
    cached, and the fields that only act within a context, its ``in_context_fields``), the real samples
    it was trained on, the version of the agent's training and file format, and what of the task it
    was trained on may be revised (:func:`task_fingerprint_of`)."""
    ignored = {"cache_dir", *config.in_context_fields}
    fields = {key: value for key, value in dataclasses.asdict(config).items() if key not in ignored}
    return {"config": fields, "real_samples": samples, "version": version, "task": task or {}}


def task_fingerprint_of(task_id: str) -> dict[str, Any]:
    """The parts of a registered task (e.g. ``"phyplan/Launch-v0"``) that have been revised without a
    new env version: the reference construction a control-only agent trains on, and the goal
    distribution its training contexts are drawn from (Ricochet's changed, ``docs/tasks.md``); for a task
    that declares no reference construction, the one the oracle search found for it."""
    task = make_task(gym.spec(task_id).kwargs["task"])
    return {"construction": list(task.reference_construction), "goal": dataclasses.asdict(task.goal)}
