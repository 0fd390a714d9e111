"""Where the benchmark's random streams come from: one module for both seed derivations.

* :func:`benchmark_context_sequence` is the evaluation harness's: context ``index`` of ``task`` in
  ``split`` of the context stream ``base`` (the goal, the env seed and the agent seed of that
  context are drawn from it). Every coordinate enters the entropy, the split as its id in
  :data:`SPLIT_IDS` and the task as its name's bytes (stable across runs and machines, unlike
  ``hash()``), so each context of the benchmark has its own stream, the same for every agent.
* :func:`env_context_root` is the env's, for the realistic setting: ``reset(seed=s)`` has only a
  seed and its task, and each later ``reset()`` takes the next context, so ``s`` is the entropy, the
  task name's CRC-32 is the spawn key (two tasks reset with one seed still draw independently) and
  the contexts are the root's children in turn (``ContextSeeds`` then splits each into streams).

Both derive a task's streams from its name alone, so a task from another package gets streams of
its own without any table to extend, and ours stay as they were. Distinct names never share a
harness stream: the name's bytes (none of them zero, as a task name is letters, digits and '_')
enter the entropy one word each. The env's spawn key, :func:`env_stream_key`, is a 32-bit CRC, so two
names could share one; the task registry (:mod:`phyplan_envs.tasks`) refuses to register such a pair.

They differ because they answer different questions (a context named by its benchmark
coordinates, against the n-th context after a user's seed), and both are frozen: the committed
results and the recorded trials were drawn from these exact streams, so changing an id, the
entropy's order or the spawn key changes every context. ``tests/envs/test_seeding.py`` pins them.
"""
from __future__ import annotations

import zlib

import numpy as np

#: The id with which each split enters a context's entropy. Frozen: a new split takes a new id, and
#: no id is ever reused or renumbered.
SPLIT_IDS: dict[str, int] = {"dev": 0, "test": 1}


def benchmark_context_sequence(base: int, task: str, split: str, index: int) -> np.random.SeedSequence:
    """The harness's sequence of context ``index`` of ``task`` in ``split`` of the stream ``base``."""
    if split not in SPLIT_IDS:
        raise ValueError(f"split must be one of {tuple(SPLIT_IDS)}, got {split!r}")
    return np.random.SeedSequence([base, SPLIT_IDS[split], index, *task.encode()])


def env_stream_key(task_name: str) -> int:
    """The spawn key of ``task_name``'s realistic-setting streams (:func:`env_context_root`)."""
    return zlib.crc32(task_name.encode())


def env_context_root(seed: int | None, task_name: str) -> np.random.SeedSequence:
    """The sequence whose children seed a task's contexts after ``reset(seed=seed)`` in the realistic
    setting (``None``: fresh OS entropy)."""
    return np.random.SeedSequence(seed, spawn_key=(env_stream_key(task_name),))
