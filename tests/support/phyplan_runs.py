"""PhyPlan configurations small enough for a test, and one context of an agent played by the harness."""
from __future__ import annotations

import dataclasses
from collections.abc import Callable

from phyplan_agents import UnitSpec, run_unit
from phyplan_agents.eval import results


def tiny(config, **fields):
    """``config`` with 4 divisions and 6 iterations per search and a 4-step GFlowNet of batch 8 (every
    switch of the variant kept), and ``fields`` replaced too."""
    return dataclasses.replace(config.with_searches(divisions=4, iterations=6),
                               gflownet=dataclasses.replace(config.gflownet, steps=4, batch_size=8), **fields)


def play_one_context(name: str, build: Callable, task: str, tmp_path, **unit) -> dict:
    """Context 0 of ``task`` played by the harness with the agent ``build()`` makes (``unit``: more
    :class:`UnitSpec` fields, e.g. ``trials``, ``setting``), checked to have ended "ok"; its record."""
    spec = UnitSpec(agent=name, entry_point=build, task=task, contexts=1, results_root=str(tmp_path), **unit)
    context = results.read_json(run_unit(spec))["contexts"][0]
    assert context["status"] == "ok", context["error"]
    return context
