"""What a registered Gymnasium id builds: the env of the task made by name, its reference construction resolved.

``gym.make("phyplan/<Name>-v<version>")`` calls :func:`make_env`. A task that declares no reference
construction (one from another package may leave it to the benchmark) gets the oracle search's here,
found once and cached (:mod:`phyplan_envs.analysis.reference`), so every agent, wrapper and fit env
made by id sees one ``TaskDescription.reference_construction``. This sits above the env and the search
(which builds envs of its own from task instances, as declared) rather than in either.
"""
from __future__ import annotations

from typing import Any

from phyplan_envs.analysis.reference import searched_reference
from phyplan_envs.env import PhyPlanEnv
from phyplan_envs.task import Task
from phyplan_envs.tasks import get_task


def make_task(name: str) -> Task:
    """An instance of the registered task ``name`` with its reference construction: the declared one, or
    for a task that declares none the oracle search's (found on first use, then read from the cache)."""
    task = get_task(name)()
    if task.reference_construction is None:
        task.reference_construction = searched_reference(task)
    return task


def make_env(task: str, **kwargs: Any) -> PhyPlanEnv:
    """The env a registered id builds: :class:`PhyPlanEnv` of :func:`make_task` ``(task)`` with ``kwargs``."""
    return PhyPlanEnv(make_task(task), **kwargs)


make_env.metadata = PhyPlanEnv.metadata  # what gym.make reads of an entry point (its render modes)
