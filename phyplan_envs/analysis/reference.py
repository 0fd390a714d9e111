"""The reference construction search: which tools a control-only baseline plays (docs/tasks.md).

One implementation for both of its uses:

* ``benchmarks/reference_search.py`` ran it, with :data:`BENCHMARK_SETTINGS`, to choose the
  constructions our five tasks declare (``docs/reference_constructions.md``);
* a task that declares none (``reference_construction = None``, e.g. one from another package) gets
  the one :func:`searched_reference` finds the first time the task is made by name, with the
  cheaper :data:`ON_DEMAND_SETTINGS`, cached under ``$PHYPLAN_CACHE_DIR/reference_constructions``.

Constructions are screened coordinate-wise (every option of slot 1, then of each further tool or
material entry with the others fixed at the best so far, then slot 1 again), each by the mean, over a
few sampled goals, of the best reward an oracle :class:`~phyplan_envs.analysis.oracle.ControlSearch`
finds. The best few are then scored on more goals with a larger budget; the best mean is the
reference, except that a task's declared reference keeps its place unless beaten by more than
:data:`TIE`. Every trial is on the ideal-setting simulator: the search is a study tool, never an agent.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from phyplan_envs.analysis.oracle import ControlSearch
from phyplan_envs.catalog import TOOL_CATALOG, ToolKind
from phyplan_envs.description import describe
from phyplan_envs.env import PhyPlanEnv
from phyplan_envs.files import atomic_write, cache_dir
from phyplan_envs.scene import build_scene
from phyplan_envs.task import Task

GOOD_ENOUGH = 0.98  # a goal's search stops once it reaches this reward: it cannot rank constructions further
TIE = 0.005  # mean best R differences below this do not replace the current reference
#: Bump when the search or its file changes, so that constructions cached by older code are searched again.
CACHE_VERSION = 1
#: Reports one line of the search's progress.
Progress = Callable[[str], None]
Construction = tuple[int, ...]


@dataclasses.dataclass(frozen=True)
class SearchSettings:
    """How much the search spends: its trials grow with ``pool`` and the goals times their budgets.

    :param screen_goals: goals each screened construction is scored on.
    :param pool: random control vectors each scored construction simulates first (shared by its goals).
    :param screen_budget: trials per goal while screening.
    :param finalists: how many of the best screened constructions are scored again.
    :param goals: goals each finalist is scored on.
    :param final_budget: trials per goal for the finalists.
    :param seed: seed of the goals, the pools and the local searches.
    :param striker_pendulums_only: screen only the empty option and the pendulums in a striker slot: a
        wedge or bridge there is held above the object, out of its reach, so it plays as the empty slot
        (and a trial where nothing moves runs the whole simulated time: most of an unpruned search's
        cost). The benchmark's search screened every option.
    """

    screen_goals: int = 6
    pool: int = 128
    screen_budget: int = 16
    finalists: int = 3
    goals: int = 50
    final_budget: int = 40
    seed: int = 0
    striker_pendulums_only: bool = False

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name == "striker_pendulums_only":
                if not isinstance(value, bool):
                    raise ValueError(f"striker_pendulums_only must be True or False, got {value!r}")
                continue
            minimum = 0 if field.name == "seed" else 1
            if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
                raise ValueError(f"{field.name} must be an integer >= {minimum}, got {value!r}")


#: What chose our five tasks' references (docs/reference_constructions.md): about an hour a task.
BENCHMARK_SETTINGS = SearchSettings()
#: What a task declaring no reference is searched with when first made: minutes, once per machine.
ON_DEMAND_SETTINGS = SearchSettings(screen_goals=3, pool=32, screen_budget=8, finalists=2, goals=8, final_budget=16,
                                    striker_pendulums_only=True)


def choose_reference(final: dict[Construction, float], current: Construction | None) -> Construction:
    """The finalist with the best mean, unless the current reference is within :data:`TIE` of it."""
    best = max(final, key=final.get)
    return current if current in final and final[current] >= final[best] - TIE else best


def score(task: Task, construction: Construction, goals: int, pool: int, budget: int, seed: int) -> float:
    """Mean over ``goals`` sampled goals of the best reward the oracle finds for ``construction`` (0 if
    the construction is invalid: one tool in two slots)."""
    env = PhyPlanEnv(task)
    if env.description.constructions.duplicate(construction) is not None:
        return 0.0
    rng = np.random.default_rng(seed)
    search = ControlSearch(env, construction, pool_size=pool, seed=seed)
    return float(np.mean([search.best_for_goal(task.sample_goal(rng), budget=budget, target=GOOD_ENOUGH)[0]
                          for _ in range(goals)]))


def screened_options(task: Task, option_counts: tuple[int, ...], settings: SearchSettings) -> list[range | list[int]]:
    """The options screened for each entry of a construction (tool slots, then material choices)."""
    options: list[range | list[int]] = [range(count) for count in option_counts]
    if settings.striker_pendulums_only:
        for index, slot in enumerate(task.slots):
            if slot.kind == "striker":
                options[index] = [variant.option for variant in TOOL_CATALOG
                                  if variant.kind in (ToolKind.EMPTY, ToolKind.PENDULUM)]
    return options


def search_reference(task: Task, settings: SearchSettings = BENCHMARK_SETTINGS,
                     progress: Progress | None = None) -> dict[str, Any]:
    """Search ``task``'s reference construction; the record of the search (``reference``, the
    ``screen`` and ``final`` scores by construction, ``seconds``, ``settings``).

    Starts from the task's declared reference, or from every entry at option 0 when it declares
    none. ``progress`` gets one line per screened entry and one for the final scoring.
    """
    started = time.time()
    report = progress or (lambda line: None)
    option_counts = PhyPlanEnv(task).description.constructions.option_counts
    options = screened_options(task, option_counts, settings)
    current = None if task.reference_construction is None else tuple(task.reference_construction)
    best = list(current or (0,) * len(option_counts))
    scores: dict[Construction, float] = {}
    # Coordinate-wise screening: slot 1, each further entry, slot 1 again.
    for entry in list(range(len(option_counts))) + ([0] if len(option_counts) > 1 else []):
        for option in options[entry]:
            candidate = tuple(best[:entry] + [option] + best[entry + 1:])
            if candidate not in scores:
                scores[candidate] = score(task, candidate, settings.screen_goals, settings.pool,
                                          settings.screen_budget, settings.seed)
        best = list(max((k for k in scores if all(k[i] == best[i] for i in range(len(option_counts)) if i != entry)),
                        key=scores.get))
        report(f"{task.name}: entry {entry} -> {tuple(best)} (screen {scores[tuple(best)]:.3f}, "
               f"{time.time() - started:.0f} s)")
    finalists = sorted(scores, key=scores.get, reverse=True)[:settings.finalists]
    finalists += [current] if current is not None and current not in finalists else []
    final = {c: score(task, c, settings.goals, settings.pool, settings.final_budget, settings.seed + 1)
             for c in finalists}
    reference = choose_reference(final, current)
    report(f"{task.name}: reference {reference} (mean best R {final[reference]:.3f} on {settings.goals} goals, "
           f"{time.time() - started:.0f} s)")
    return {"task": task.name, "reference": reference, "final": final, "screen": scores,
            "seconds": time.time() - started, "settings": dataclasses.asdict(settings)}


def encode_result(result: dict[str, Any]) -> dict[str, Any]:
    """A search record as JSON-ready data (constructions, tuples, become lists)."""
    return {**result, "reference": list(result["reference"]),
            "final": [[list(k), v] for k, v in result["final"].items()],
            "screen": [[list(k), v] for k, v in result["screen"].items()]}


def decode_result(raw: dict[str, Any]) -> dict[str, Any]:
    """The search record :func:`encode_result` encoded."""
    return {**raw, "reference": tuple(raw["reference"]), "final": {tuple(k): v for k, v in raw["final"]},
            "screen": {tuple(k): v for k, v in raw["screen"]}}


def task_fingerprint(task: Task) -> str:
    """A digest of what the search's answer depends on in ``task`` (its description, fixtures included,
    but the reference): a revised task is searched again, not served a stale construction."""
    description = dataclasses.asdict(describe(task, build_scene(task).fixtures))
    description.pop("reference_construction")
    return hashlib.sha256(json.dumps(description, sort_keys=True, default=str).encode()).hexdigest()[:16]


def cache_path(task: Task) -> Path:
    """Where the on-demand search's result for ``task`` is kept."""
    return cache_dir() / "reference_constructions" / f"{task.name}-v{task.version}.json"


def _print_progress(line: str) -> None:
    print(f"reference search: {line}", file=sys.stderr, flush=True)


def searched_reference(task: Task, settings: SearchSettings = ON_DEMAND_SETTINGS,
                       progress: Progress | None = _print_progress) -> Construction:
    """``task``'s reference construction from the cache, or searched now (progress on stderr) and cached.

    A cached result is used whatever settings found it (a test or a user may have run a cheaper or
    a dearer search first), as long as it was found for this version of the task and of the search.
    Two processes that miss the cache at once both search: the search is seeded, so both write the
    same file, atomically.
    """
    path = cache_path(task)
    fingerprint = {"task": task_fingerprint(task), "version": CACHE_VERSION}
    if path.exists():
        try:
            cached = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            cached = None  # unreadable: searched again and rewritten
        if cached is not None and cached.get("fingerprint") == fingerprint:
            return tuple(cached["reference"])
    if progress is not None:
        progress(f"{task.name} declares no reference construction: searching one on the simulator "
                 f"(once; cached in {path})")
    result = search_reference(task, settings, progress)
    atomic_write(path, json.dumps({**encode_result(result), "fingerprint": fingerprint}, indent=1))
    return result["reference"]
