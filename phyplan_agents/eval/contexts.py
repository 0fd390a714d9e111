"""The benchmark's contexts: the splits, the seed of the context stream, and what each context draws.

A context is named by (task, split, index) within a context stream (its seed). Its goal, the env's
seed (the realistic setting's draws) and the agent's seed all derive from
:func:`phyplan_envs.seeding.benchmark_context_sequence`, so every agent meets the same contexts on
every run and machine, and a context's draws do not depend on which contexts ran before it.
"""
from __future__ import annotations

import numpy as np

import phyplan_envs
from phyplan_envs.seeding import SPLIT_IDS, benchmark_context_sequence

#: ``dev`` (tuning) and ``test`` (reporting): disjoint context streams.
SPLITS: tuple[str, ...] = tuple(SPLIT_IDS)
#: Entropy shared by every context of the benchmark: the dev split's always, the test split's unless a
#: fresh test seed is given (``docs/leaderboard.md``, "Dev and test").
CONTEXT_SEED = 2026


def check_split(split: str) -> None:
    """Raise ``ValueError`` naming the splits unless ``split`` is one of them."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")


def context_goal(task: str, split: str, index: int, context_seed: int = CONTEXT_SEED) -> np.ndarray:
    """The goal of context ``index`` of ``task`` in ``split`` of the stream ``context_seed``: the same
    for every agent and run."""
    task_class = phyplan_envs.get_task(task)
    rng = np.random.default_rng(benchmark_context_sequence(context_seed, task, split, index))
    return task_class().sample_goal(rng)


def context_env_seed(task: str, split: str, index: int, context_seed: int = CONTEXT_SEED) -> int:
    """The env seed of context ``index``: the realistic setting's draws (execution errors, true
    materials, sensor noise) come from it, so every agent meets the same ones in that context."""
    return int(benchmark_context_sequence(context_seed, task, split, index).spawn(1)[0].generate_state(1)[0])


def agent_seed(seed: int, task: str, split: str, index: int) -> int:
    """The seed handed to ``agent.reset`` in one context of one evaluation seed."""
    return int(benchmark_context_sequence(seed, task, split, index).generate_state(1)[0])
