"""The leaderboard's presets: ``quick`` (the README's main job) and ``paper`` (Table 1's protocol).

A preset fixes what ``phyplan-leaderboard`` runs and where its results go; ``--contexts``,
``--seeds``, ``--fit-budget``, ``--setting`` and ``--test-seed`` override its fields, and every
result file records the preset it was run under (:meth:`Preset.record`).
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import phyplan_envs
from phyplan_agents.eval import results
from phyplan_agents.eval.cli import DEFAULT_SETTING, HELD_OUT
from phyplan_agents.eval.contexts import CONTEXT_SEED

#: Where the paper preset's results are committed (``results/`` is not in git).
COMMITTED_ROOT = Path("leaderboard_results")
#: The freeze record (:mod:`phyplan_agents.leaderboard.freeze`), beside the results it freezes.
FREEZE_FILE = COMMITTED_ROOT / "freeze.json"
#: The test stream of the committed paper-preset run: drawn with ``secrets.randbelow(2**31)`` on
#: 2026-12-16 and committed 18 minutes before the commit its configurations are recorded at
#: (``docs/leaderboard.md``, "The committed run"). Once ``python -m phyplan_agents.leaderboard.freeze
#: draw-test-seed`` has recorded a seed in the freeze record, the paper preset uses that one.
PAPER_TEST_SEED = 213380355


@dataclasses.dataclass(frozen=True)
class Preset:
    """One protocol of the leaderboard.

    :param name: the ``--preset`` value.
    :param contexts: contexts per task (0..contexts-1 of the split).
    :param seeds: evaluation seeds.
    :param settings: the env settings run, each tabulated apart.
    :param fit_budget: real trials each training agent's ``fit`` may spend; None: the agent's registered budget.
    :param test_seed: the seed of the test split's context stream (the dev split's is always
        :data:`CONTEXT_SEED`); a fresh one gives contexts no one has looked at.
    :param results_root: the results folder.
    :param summary: one line for ``--help``.
    :param tasks: the ``--task`` words run when ``--task`` is not given: ``all`` (every task but the held-out
        ones), and for the frozen rerun ``held-out`` too (``phyplan_agents.eval.cli.parse_tasks``).
    :param ablations: run the agents registered as ablation rows (``AgentSpec.ablation``) too.
    :param seed_from_freeze: once the freeze record holds a test seed drawn after the freeze
        (:mod:`phyplan_agents.leaderboard.freeze`), :func:`get_preset` gives that one as ``test_seed``.
    :param overridden: the fields the command line changed (set by the leaderboard, recorded with it).
    """

    name: str
    contexts: int
    seeds: tuple[int, ...]
    settings: tuple[str, ...]
    fit_budget: int | None
    test_seed: int
    results_root: str
    summary: str
    tasks: tuple[str, ...] = ("all",)
    ablations: bool = True
    seed_from_freeze: bool = False
    overridden: tuple[str, ...] = ()

    def __post_init__(self):
        unknown = [setting for setting in self.settings if setting not in phyplan_envs.SETTING_NAMES]
        if unknown or not self.settings:
            raise ValueError(f"preset {self.name!r}: settings must be some of {phyplan_envs.SETTING_NAMES}, "
                             f"got {self.settings!r}")

    def record(self) -> dict[str, Any]:
        """The preset as a result file records it."""
        return {**dataclasses.asdict(self), "seeds": list(self.seeds), "settings": list(self.settings),
                "tasks": list(self.tasks), "overridden": list(self.overridden)}


PRESETS: dict[str, Preset] = {preset.name: preset for preset in (
    # The README's main job: the CLIs' default setting (the paper's, realistic), without the ablation rows.
    Preset("quick", contexts=5, seeds=(0,), settings=(DEFAULT_SETTING,), fit_budget=None, test_seed=CONTEXT_SEED,
           results_root=str(results.DEFAULT_ROOT), ablations=False,
           summary="5 test contexts per task, seed 0, the realistic setting, the registered (reduced) fit budgets, "
                   "no ablation rows (its run time on 2 cores: the README's 'The main job itself')"),
    # The paper's protocol (section 7): 1000 real samples for the learning baselines (their 1000
    # candidate actions per trial are their configs' default), 5 trials per context, both settings;
    # the held-out tasks too, for the generalisation table of the frozen rerun (docs/tasks.md section 11).
    Preset("paper", contexts=30, seeds=(0,), settings=tuple(phyplan_envs.SETTING_NAMES), fit_budget=1000,
           test_seed=PAPER_TEST_SEED, results_root=str(COMMITTED_ROOT), seed_from_freeze=True,
           tasks=("all", HELD_OUT),
           summary="the paper's protocol: 30 test contexts per task, the held-out tasks included, 1000 real samples "
                   "per fit, both settings, results committed in leaderboard_results/"),
)}
DEFAULT_PRESET = "quick"
#: The options a preset fills when they are not given: (option's dest, the preset's field); ``--setting``
#: picks one of the preset's ``settings``.
PRESET_OPTIONS = {"contexts": "contexts", "seeds": "seeds", "fit_budget": "fit_budget", "test_seed": "test_seed",
                  "results": "results_root", "tasks": "tasks"}


def _describe_field(preset: Preset, field: str) -> str:
    """A preset's value of ``field`` as ``--help`` shows it."""
    value = getattr(preset, field)
    if field == "fit_budget" and value is None:
        return "each agent's registered budget"
    if isinstance(value, tuple):
        return " and ".join(map(str, value))
    return str(value)


def describe_defaults(field: str) -> str:
    """The default ``--help`` shows for an option a preset fills: each preset's value of ``field``."""
    return "the preset's: " + ", ".join(f"{name} {_describe_field(preset, field)}" for name, preset in PRESETS.items())


def frozen_test_seed(path: Path = FREEZE_FILE) -> int | None:
    """The test seed drawn into the freeze record at ``path`` after the freeze, or None (no record, or
    no seed drawn yet)."""
    if not path.exists():
        return None
    try:
        drawn = json.loads(path.read_text()).get("test_seed")
    except ValueError as error:
        raise ValueError(f"{path} is not a freeze record ({error}); restore it from git") from None
    return None if drawn is None else int(drawn["seed"])


def get_preset(name: str) -> Preset:
    """The preset ``name``; raises ``ValueError`` naming the presets for an unknown one."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; presets are {list(PRESETS)}")
    preset = PRESETS[name]
    drawn = frozen_test_seed() if preset.seed_from_freeze else None
    return preset if drawn is None else dataclasses.replace(preset, test_seed=drawn)
