"""Sweeps on Ray give the same results as on a local process pool (timings aside)."""
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import pytest

from phyplan_agents import UnitSpec, run_sweep
from phyplan_agents.eval import results
from phyplan_agents.eval.executors import RayExecutor

ray = pytest.importorskip("ray")


def units(root):
    return [UnitSpec(agent="random", entry_point="baselines.random_agent:RandomAgent", task=task, contexts=2,
                     trials=2, results_root=str(root)) for task in ("Launch", "Bounce")]


def comparable(path):
    data = results.read_json(path)
    del data["run"]  # start and finish times
    for context in data["contexts"]:
        context["reset_s"] = context["agent_cpu_s"] = context["harness_cpu_s"] = None
        for trial in context["trials"]:
            trial["act_s"] = trial["observe_s"] = None
    return data


def test_ray_sweep_equals_process_pool_sweep(tmp_path, monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)  # a local Ray instance, not someone's cluster
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        pool_files = run_sweep(units(tmp_path / "pool"), pool, progress=False)
    try:
        ray_files = run_sweep(units(tmp_path / "ray"), RayExecutor(num_cpus=2, include_dashboard=False,
                                                                   log_to_driver=False), progress=False)
    finally:
        ray.shutdown()
    assert [comparable(path) for path in ray_files] == [comparable(path) for path in pool_files]
