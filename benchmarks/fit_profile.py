"""Where the learning baselines' fits spend their time: each fit run as the harness runs it, under cProfile.

    python benchmarks/fit_profile.py [--agents dqn ppo mbpo] [--tasks Launch ...] [--setting realistic]
                                     [--budget 200] [--seed 0] [--top 0] [--wall]

Each fit is the harness's (``phyplan_agents/eval/harness.py``, ``agent_process.py``): the agent is
built from its registry entry in a process set up like the agent's (one torch thread), with the model
cache off, and ``fit(env_id, budget, seed, make_env)`` gets a trial-counting ``CountedEnvFactory`` of
the setting. One row per (agent, task), in seconds of the profiled fit (inclusive time of these
functions; cProfile inflates pure-Python parts, so ``--wall`` also times one fit without it):

* ``reset``: ``PhyPlanEnv.reset``; of it, ``render`` (the workspace camera's RGB and depth frames),
  ``noise`` (the sensor noise on them) and ``perceive`` (the perception pipeline): the realistic
  setting's camera perception, 0 in the ideal setting;
* ``step``: ``PhyPlanEnv.step``, the simulated trials;
* ``make env``: building envs (``gym.make``);
* ``GP``: MBPO's outcome GPs (``OutcomeModel.fit``: the MAP hyperparameter fit and the posterior);
* ``training``: the agent's ``train`` less all of the above (network updates; PPO's rollouts' policy calls);
* ``other``: the rest of ``fit``.

``--top N`` also prints each fit's N functions of largest cumulative time.
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import tempfile
import time
from typing import Any

os.environ["PHYPLAN_MODEL_CACHE"] = "off"  # every fit trains: a cached model would load instead

from phyplan_agents.runtime import setup_runtime  # noqa: E402

setup_runtime(torch_threads=1)  # as the harness's agent process does, before torch is imported

import phyplan_envs  # noqa: E402
from baselines import specs  # noqa: E402
from phyplan_agents.eval.agent_process import CountedEnvFactory, count_real_trials, load_entry_point  # noqa: E402

AGENTS = {spec.name: spec for spec in (specs.DQN, specs.PPO, specs.MBPO)}

# (file suffix, function name) of the functions whose inclusive time makes each column.
RESET = [("phyplan_envs/env.py", "reset")]
CAPTURE = [("phyplan_envs/perception.py", "capture")]  # the frames and their noise
NOISE = [("phyplan_envs/perception.py", "apply")]
PERCEIVE = [("phyplan_envs/perception.py", "perceive")]
STEP = [("phyplan_envs/env.py", "step")]
MAKE_ENV = [("phyplan_agents/eval/agent_process.py", "__call__")]
GP = [("baselines/mbpo_agent.py", "fit")]
TRAIN = [("baselines/dqn_agent.py", "train"), ("baselines/ppo_agent.py", "train"), ("baselines/mbpo_agent.py", "train")]
COLUMNS = ("fit", "reset", "render", "noise", "perceive", "step", "make env", "GP", "training", "other")


def inclusive_seconds(stats: pstats.Stats, functions: list[tuple[str, str]]) -> float:
    """Summed cumulative time of ``functions``, each given as (file path suffix, function name)."""
    return sum(cumulative for (filename, _, name), (_, _, _, cumulative, _) in stats.stats.items()
               if any(filename.endswith(suffix) and name == wanted for suffix, wanted in functions))


def run_fit(agent_name: str, task: str, setting: str, budget: int, seed: int,
            profiler: cProfile.Profile | None) -> tuple[float, int]:
    """One fit as the harness runs it; its wall seconds and the real trials it counted."""
    spec = AGENTS[agent_name]
    agent = load_entry_point(spec.entry_point)()
    env_id = phyplan_envs.ENV_ID_OF[task]
    with tempfile.NamedTemporaryFile(prefix="fit-trials-") as counter:
        make_env = CountedEnvFactory(env_id, counter.name, setting)
        start = time.perf_counter()
        if profiler is None:
            agent.fit(env_id, budget, seed, make_env)
        else:
            profiler.runcall(agent.fit, env_id, budget, seed, make_env)
        return time.perf_counter() - start, count_real_trials(counter.name)


def profile_row(agent_name: str, task: str, setting: str, budget: int, seed: int, top: int,
                wall: bool) -> dict[str, Any]:
    """The table's row of one (agent, task): a profiled fit's split (and, with ``wall``, an unprofiled fit's time)."""
    profiler = cProfile.Profile()
    fit_s, trials = run_fit(agent_name, task, setting, budget, seed, profiler)
    stats = pstats.Stats(profiler)
    reset, step, make_env, gp = (inclusive_seconds(stats, functions) for functions in (RESET, STEP, MAKE_ENV, GP))
    noise = inclusive_seconds(stats, NOISE)
    training = inclusive_seconds(stats, TRAIN) - reset - step - make_env - gp
    row = {"fit": fit_s, "reset": reset, "render": inclusive_seconds(stats, CAPTURE) - noise, "noise": noise,
           "perceive": inclusive_seconds(stats, PERCEIVE), "step": step, "make env": make_env, "GP": gp,
           "training": training, "other": fit_s - reset - step - make_env - gp - training, "trials": trials,
           "unprofiled": run_fit(agent_name, task, setting, budget, seed, profiler=None)[0] if wall else None}
    if top:
        print(f"--- {agent_name} on {task}: the {top} functions of largest cumulative time")
        stats.sort_stats("cumulative").print_stats(top)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--agents", nargs="+", choices=sorted(AGENTS), default=list(AGENTS))
    parser.add_argument("--tasks", nargs="+", choices=phyplan_envs.TASK_NAMES, default=list(phyplan_envs.TASK_NAMES))
    parser.add_argument("--setting", choices=phyplan_envs.SETTING_NAMES, default="realistic")
    parser.add_argument("--budget", type=int, default=200, help="real trials per fit (the paper's preset: 1000)")
    parser.add_argument("--seed", type=int, default=0, help="the fit seed (the harness's evaluation seed)")
    parser.add_argument("--top", type=int, default=0, help="also print the N functions of largest cumulative time")
    parser.add_argument("--wall", action="store_true", help="also time each fit once without the profiler")
    args = parser.parse_args()
    rows = {(agent, task): profile_row(agent, task, args.setting, args.budget, args.seed, args.top, args.wall)
            for agent in args.agents for task in args.tasks}
    print(f"fits of {args.budget} real trials, {args.setting} setting, seconds under cProfile")
    print(f"{'agent':6s} {'task':9s} " + " ".join(f"{name:>9s}" for name in COLUMNS) + "  trials"
          + ("  unprofiled" if args.wall else ""))
    for (agent, task), row in rows.items():
        unprofiled = f"  {row['unprofiled']:10.1f}" if args.wall else ""
        print(f"{agent:6s} {task:9s} " + " ".join(f"{row[name]:9.1f}" for name in COLUMNS)
              + f"  {row['trials']:6d}{unprofiled}")


if __name__ == "__main__":
    main()
