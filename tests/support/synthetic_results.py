"""Small synthetic result files (the layout :func:`phyplan_agents.eval.harness.run_unit` writes), for
leaderboard tests that must not run agents."""
from __future__ import annotations

from pathlib import Path

import phyplan_envs
from phyplan_agents.eval import results
from phyplan_agents.eval.contexts import CONTEXT_SEED


def context(index: int, rewards: list[float], status: str = "ok", seconds: float = 0.01) -> dict:
    """A context record whose trials earned ``rewards`` (a failed one stops after them)."""
    trials, best = [], float("-inf")
    for number, reward in enumerate(rewards, start=1):
        best = max(best, reward)
        trials.append({"trial": number, "tools": [0], "controls": [0.0], "executed_controls": [0.0], "reward": reward,
                       "regret": 1.0 - best, "success": reward >= 0.9, "outcome": [0.1 * number, 0.0],
                       "event": "floor", "invalid": None, "clipped": {}, "act_s": seconds, "observe_s": 0.0,
                       "proxy_calls": 0})
    return {"index": index, "goal": [0.0, 0.0], "agent_seed": index, "status": status,
            "error": None if status == "ok" else "act() raised RuntimeError: boom", "reset_s": 0.0,
            "reset_proxy_calls": 0, "diagnostics": {}, "trials": trials}


def write_unit(root: Path, agent: str, task: str, contexts: list[dict], *, config_hash: str | None = "aaaa",
               paper_name: str | None = None, chooses_tools: bool = False, context_seed: int = CONTEXT_SEED,
               seed: int = 0, setting: str = "ideal", trials: int = 5) -> Path:
    """Write one unit's result file under ``root`` (the ideal setting's folder layout) and return its path."""
    path = results.unit_path(root, "test", agent, task, seed)
    results.write_json_atomic(path, {
        "header": {"schema": results.SCHEMA_VERSION, "agent": agent, "task": task, "env_id": phyplan_envs.ENV_ID_OF[task],
                   "split": "test", "setting": setting, "seed": seed, "trials": trials, "context_seed": context_seed,
                   "fit_budget": 0},
        "run": {"software": {"phyplan": "0.1.0", "git_commit": None, "python": "3.11"}},
        "preset": None,
        "configuration": {"spec": {"name": agent, "paper_name": paper_name}, "config": None, "fit_budget": 0,
                          "hash": config_hash},
        "capabilities": {"chooses_tools": chooses_tools, "trains": False},
        "fits": [],
        "contexts": contexts,
    })
    return path
