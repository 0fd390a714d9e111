"""Where results live, what a trial writes, and how result files are written and read.

One JSON file per (split, agent, task, seed), in the results folder of its setting
(:func:`setting_root`)::

    <root>/<split>/<agent>/<task>/seed<k>.json

While a unit runs, its partial folder ``<root>/<split>/<agent>/<task>/seed<k>.partial/`` holds
``header.json`` (what the unit must agree on to be resumed), ``agent.json`` (the fit runs, the
declared capabilities and the agent's configuration) and one ``context<i>.json`` (e.g.
``context0003.json``) per finished context, written at once, so an interrupted run resumes at the
next context. When all contexts are done they are assembled into the unit file and the partial
folder is removed. The agent's own files of the unit go to ``seed<k>.files/`` beside it. Every
file is written atomically (:func:`phyplan_envs.files.atomic_write`): a reader never sees half a file.

Each context's ``trials`` are :class:`TrialRecord` s. Besides wall times (each call's, measured in the
agent's process), newer files record CPU seconds: each fit's ``cpu_s``, and each
context's ``agent_cpu_s`` (the agent's process: its calls, building it included) and ``harness_cpu_s``
(the harness's process: the env's trials); :func:`unit_cpu_s` adds them up. Older files have none.
"""
from __future__ import annotations

import dataclasses
import datetime
import json
import math
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import phyplan_envs
from phyplan_agents.eval.contexts import check_split
from phyplan_agents.eval.protocol import Action
from phyplan_envs.files import atomic_write

#: Bump when the layout of a result file changes.
SCHEMA_VERSION = 2  # 2: the preset and the agent's configuration (and its hash); the test seed
DEFAULT_ROOT = Path("results")


# --- where results live ----------------------------------------------------------------------------------
def _unit_relative_path(split: str, agent: str, task: str, seed: int | str) -> Path:
    return Path(split, agent, task, f"seed{seed}.json")


def unit_path(root: str | os.PathLike, split: str, agent: str, task: str, seed: int) -> Path:
    """The result file of one (split, agent, task, seed)."""
    check_split(split)
    return Path(root) / _unit_relative_path(split, agent, task, seed)


def setting_root(root: str | os.PathLike, setting: str) -> Path:
    """The results folder of one env setting: ``root`` itself for the ideal setting (where results
    always were), ``root/<setting>`` for another, so that the settings' results are kept apart."""
    if setting not in phyplan_envs.SETTING_NAMES:
        raise ValueError(f"setting must be one of {phyplan_envs.SETTING_NAMES}, got {setting!r}")
    return Path(root) if setting == "ideal" else Path(root) / setting


def agents_with_results(root: str | os.PathLike, split: str) -> list[str]:
    """The names of the agents with at least one finished result file under ``root`` in ``split``."""
    files = Path(root).glob(str(_unit_relative_path(split, "*", "*", "*")))
    return sorted({file.parent.parent.name for file in files})


def partial_dir(unit_file: Path) -> Path:
    """The folder of per-context files of a unit that is still running."""
    return unit_file.with_suffix(".partial")


def partial_header_file(unit_file: Path) -> Path:
    """The header of a unit in progress: what its partial files must agree on to be resumed."""
    return partial_dir(unit_file) / "header.json"


def partial_agent_file(unit_file: Path) -> Path:
    """The fit runs, capabilities and configuration of a unit in progress."""
    return partial_dir(unit_file) / "agent.json"


def context_file(unit_file: Path, index: int) -> Path:
    """The file of one finished context of a unit in progress."""
    return partial_dir(unit_file) / f"context{index:04d}.json"


def partial_context_files(unit_file: Path) -> list[Path]:
    """The files of the finished contexts of a unit in progress, in index order."""
    return sorted(partial_dir(unit_file).glob("context*.json"))


def agent_output_dir(unit_file: Path) -> Path:
    """Where the agent's own files of a unit go (``seed<k>.files/``), beside its results."""
    return unit_file.with_suffix(".files")


# --- what a trial writes ----------------------------------------------------------------------------------
@dataclasses.dataclass
class TrialRecord:
    """One real trial as a result file records it, in its context's ``trials``.

    Everything but the timings comes from the env's ``info``: the agent's action as the env played
    it (its construction and its controls as commanded, i.e. clipped to their bounds), the controls
    as executed, and the best-so-far regret the env reports.
    """

    trial: int  # 1..budget
    tools: list[int]  # the construction: tool options per slot, then material choices
    controls: list[float]  # as commanded (clipped to their bounds)
    executed_controls: list[float]  # after the realistic setting's execution errors
    reward: float
    regret: float  # 1 - the best reward of the context so far
    success: bool
    outcome: list[float]  # the object's final xy
    event: str
    invalid: str | None  # why the trial could not be played (None: it was played)
    clipped: dict[str, tuple[float, float]]  # control name -> (given, used)
    act_s: float
    observe_s: float | None = None  # None until ``observe`` returned
    proxy_calls: int | None = None  # of ``act`` and ``observe``; None until ``observe`` returned

    @classmethod
    def from_step(cls, number: int, reward: float, info: dict[str, Any], act_s: float) -> TrialRecord:
        """The record of trial ``number``, from what ``env.step`` returned, before ``observe``."""
        return cls(trial=number, tools=list(info["construction"]), controls=info["commanded_controls"].tolist(),
                   executed_controls=info["executed_controls"].tolist(), reward=float(reward),
                   regret=info["regret"], success=bool(info["success"]), outcome=info["outcome"].tolist(),
                   event=str(info["event"]), invalid=info["invalid"] or None, clipped=info["clipped"], act_s=act_s)

    def commanded_action(self) -> Action:
        """The action as commanded: what ``observe`` is told (never the executed controls)."""
        return {"tools": np.array(self.tools, dtype=np.int64), "controls": np.array(self.controls)}

    def to_json(self) -> dict[str, Any]:
        """The record as the result file holds it (the fields' names and order are the file's)."""
        return dataclasses.asdict(self)


# --- writing and reading files ------------------------------------------------------------------------------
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


def unit_wall_s(data: dict) -> float | None:
    """The wall seconds the result file ``data`` records for its unit's run (the last run of a resumed
    unit), from its ``run`` start and finish; None when it lacks either."""
    run = data.get("run") or {}
    if "started" not in run or "finished" not in run:
        return None
    return (datetime.datetime.fromisoformat(run["finished"]) -
            datetime.datetime.fromisoformat(run["started"])).total_seconds()


def unit_cpu_s(data: dict) -> float | None:
    """The CPU seconds the result file ``data`` records: its fits' (the agent's process) and each
    context's (the agent's process, and the harness's: the env's trials); None when a part has none
    (files written before CPU time was recorded, or a fit cut off at its deadline)."""
    parts = [fit.get("cpu_s") for fit in data["fits"]] + \
            [context.get(key) for context in data["contexts"] for key in ("agent_cpu_s", "harness_cpu_s")]
    return None if None in parts else float(sum(parts))


def standard_error(values: Sequence[float]) -> float:
    """The standard error of the mean of ``values`` (nan for fewer than two)."""
    return float(np.std(values, ddof=1) / np.sqrt(len(values))) if len(values) > 1 else math.nan


def context_failure(context: dict, seed: int, regret: float) -> str:
    """How a failed context is listed: its index, the evaluation seed, the regret it counts at, its error."""
    return f"context {context['index']} (seed {seed}, regret {regret:.2f}): {context['error']}"


@dataclasses.dataclass(frozen=True)
class UnitHeadline:
    """The headline figures of one result file: what ``phyplan-eval`` and a sweep's log print.

    A failed context counts at the regret it had reached (see :func:`regret_curve`) and as no success.
    """

    budget: int  # real trials per context
    final_regrets: tuple[float, ...]  # per context, after the budget
    successes: int  # contexts that reached the goal
    errors: tuple[str, ...]  # one line per failed context (:func:`context_failure`)

    @property
    def runs(self) -> int:
        return len(self.final_regrets)

    @property
    def failed(self) -> int:
        return len(self.errors)

    @property
    def regret_mean(self) -> float:
        return float(np.mean(self.final_regrets)) if self.final_regrets else math.nan

    @property
    def regret_se(self) -> float:
        return standard_error(self.final_regrets)

    @property
    def success_rate(self) -> float:
        return self.successes / self.runs if self.runs else math.nan


def unit_headline(data: dict, contexts: int) -> UnitHeadline:
    """The :class:`UnitHeadline` of the result file ``data`` over its contexts 0..contexts-1."""
    budget = data["header"]["trials"]
    played = [context for context in data["contexts"] if context["index"] < contexts]
    final_regrets = tuple(regret_curve(context, budget)[-1] for context in played)
    errors = tuple(context_failure(context, data["header"]["seed"], regret)
                   for context, regret in zip(played, final_regrets) if context["status"] != "ok")
    successes = sum(any(trial["success"] for trial in context["trials"]) for context in played)
    return UnitHeadline(budget, final_regrets, successes, errors)
