"""Profile PhyPlan's reasoning: dev contexts per task, played as the harness plays them, under cProfile.

Per task, one agent is built and plays contexts 0.. of the dev split: ``reset``, then ``act`` ->
``env.step`` -> ``observe`` for the trial budget, with the goal, env seed and agent seed the harness
gives each context (:func:`phyplan_agents.eval.harness._play_context`), in one thread as the
harness's agent process runs. Only the agent's calls are profiled and timed (the env's steps are
not reasoning). Prints the reasoning seconds per context of each task (reset, act, observe) and
the top cumulative costs of its calls, in CPU seconds (the load of a shared machine stays out)::

    python benchmarks/profile_phyplan.py                       # PhyPlan, every task, top 25
    python benchmarks/profile_phyplan.py --tasks Bridge --top 40
    python benchmarks/profile_phyplan.py --agent phyplan-modeladapt --setting ideal

The first context of a task pays the building of its proxy, as the harness's first context of a
unit does; ``--contexts 3`` spreads that over more.

``--baseline DIR`` times instead of profiling: the same contexts with the code of the source tree
``DIR`` (e.g. a copy of the checkout before a change) and with this checkout, in alternating
subprocesses (``--repeats`` each), and prints the median reasoning seconds per context, wall and
CPU, and their ratios (baseline / this checkout)::

    python benchmarks/profile_phyplan.py --baseline /tmp/phyplan_before --contexts 2 --repeats 3
"""
from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pstats
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from phyplan_agents.runtime import setup_runtime

setup_runtime(torch_threads=1)  # as the harness's agent process does, before torch is imported

import phyplan_envs  # noqa: E402  (after the runtime set-up, as in the agent process)
from phyplan_agents.eval.agent_process import load_entry_point  # noqa: E402
from phyplan_agents.eval.contexts import agent_seed, context_env_seed  # noqa: E402
from phyplan_agents.eval.harness import DEFAULT_TRIALS, UnitSpec  # noqa: E402
from phyplan_agents.eval.registry import get_agent  # noqa: E402
from phyplan_agents.eval.results import TrialRecord  # noqa: E402

PHASES = ("reset", "act", "observe")
REPOSITORY = Path(__file__).resolve().parent.parent


class _TimedCalls:
    """Runs agent calls, optionally under one profiler, and adds up their wall and CPU seconds per phase."""

    def __init__(self, profile: bool):
        # CPU seconds: on a shared machine a wall-clock profile mostly measures the other jobs.
        self.profile = cProfile.Profile(time.process_time) if profile else None
        self.seconds = dict.fromkeys(PHASES, 0.0)
        self.cpu_seconds = 0.0

    def call(self, phase: str, method: Callable[..., Any], *args: Any) -> Any:
        start, cpu_start = time.perf_counter(), time.process_time()
        if self.profile is not None:
            self.profile.enable()
        try:
            return method(*args)
        finally:
            if self.profile is not None:
                self.profile.disable()
            self.seconds[phase] += time.perf_counter() - start
            self.cpu_seconds += time.process_time() - cpu_start


def play_contexts(agent_name: str, task: str, setting: str, contexts: int, profile: bool) -> _TimedCalls:
    """Play dev contexts 0..``contexts``-1 of ``task`` with one fresh agent, timing (and profiling) its calls."""
    spec = get_agent(agent_name)
    unit = UnitSpec(agent=agent_name, entry_point=spec.entry_point, task=task, split="dev", setting=setting,
                    spec=spec)
    env = unit.make_env()
    agent = load_entry_point(spec.entry_point)()
    timed = _TimedCalls(profile)
    for index in range(contexts):
        obs, _ = env.reset(seed=context_env_seed(task, unit.split, index, unit.context_seed),
                           options={"goal": unit.context_goal(index)})
        timed.call("reset", agent.reset, env.unwrapped.description, obs,
                   agent_seed(unit.seed, task, unit.split, index))
        for number in range(1, DEFAULT_TRIALS + 1):
            action = timed.call("act", agent.act, obs)
            obs, reward, terminated, truncated, info = env.step(action)
            trial = TrialRecord.from_step(number, reward, info, 0.0)
            timed.call("observe", agent.observe, trial.commanded_action(), trial.reward, info["outcome"].copy(), obs)
            if terminated or truncated:
                break
    env.close()
    return timed


def _profile(args: argparse.Namespace) -> None:
    totals = {}
    for task in args.tasks:
        timed = play_contexts(args.agent, task, args.setting, args.contexts, profile=True)
        totals[task] = sum(timed.seconds.values()) / args.contexts
        phases = ", ".join(f"{phase} {seconds / args.contexts:.2f} s" for phase, seconds in timed.seconds.items())
        print(f"=== {task}: reasoning {totals[task]:.2f} s per context ({phases})")
        listing = io.StringIO()
        pstats.Stats(timed.profile, stream=listing).sort_stats("cumulative").print_stats(args.top)
        print(listing.getvalue().split("\n", 4)[-1].rstrip())  # the listing, without pstats' preamble
    print(f"\n{args.agent}, {args.setting}, dev contexts 0..{args.contexts - 1}: reasoning seconds per context "
          f"(under cProfile)")
    for task, seconds in totals.items():
        print(f"  {task:10s} {seconds:7.2f}")


def _time_only(args: argparse.Namespace) -> None:
    """One JSON line per task: wall and CPU reasoning seconds per context (what ``--baseline`` reads)."""
    for task in args.tasks:
        timed = play_contexts(args.agent, task, args.setting, args.contexts, profile=False)
        print(json.dumps({"task": task, "wall_s": sum(timed.seconds.values()) / args.contexts,
                          "cpu_s": timed.cpu_seconds / args.contexts}), flush=True)


def _timings(source: Path, args: argparse.Namespace) -> dict[str, dict[str, float]]:
    """This script's ``--time-only`` run with the code of ``source`` first on the import path."""
    command = [sys.executable, __file__, "--time-only", "--tasks", *args.tasks, "--setting", args.setting,
               "--agent", args.agent, "--contexts", str(args.contexts)]
    environment = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(source),
                                                                           os.environ.get("PYTHONPATH")])))
    output = subprocess.run(command, env=environment, check=True, capture_output=True, text=True).stdout
    rows = [json.loads(line) for line in output.splitlines() if line.startswith("{")]
    return {row["task"]: row for row in rows}


def _compare(args: argparse.Namespace) -> None:
    sources = {"baseline": Path(args.baseline).resolve(), "this": REPOSITORY}
    runs: dict[str, list[dict[str, dict[str, float]]]] = {name: [] for name in sources}
    for _ in range(args.repeats):  # alternating, so that both meet the same load on a shared machine
        for name, source in sources.items():
            runs[name].append(_timings(source, args))
    print(f"{args.agent}, {args.setting}, dev contexts 0..{args.contexts - 1}, median of {args.repeats} runs each: "
          f"reasoning seconds per context, baseline {sources['baseline']} / this checkout")
    print(f"  {'task':10s} {'wall':>7s} {'wall':>7s} {'ratio':>6s}   {'cpu':>7s} {'cpu':>7s} {'ratio':>6s}")
    for task in args.tasks:
        medians = {(name, kind): statistics.median(run[task][kind] for run in runs[name])
                   for name in sources for kind in ("wall_s", "cpu_s")}
        print(f"  {task:10s} " + "   ".join(
            f"{medians['baseline', kind]:7.2f} {medians['this', kind]:7.2f} "
            f"{medians['baseline', kind] / medians['this', kind]:5.2f}x" for kind in ("wall_s", "cpu_s")))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", nargs="+", default=list(phyplan_envs.TASK_NAMES), help="tasks (default: all)")
    parser.add_argument("--setting", default="realistic", choices=("ideal", "realistic"))
    parser.add_argument("--agent", default="phyplan", help="a registered agent (default: phyplan)")
    parser.add_argument("--top", type=int, default=25, help="cumulative costs listed per task")
    parser.add_argument("--contexts", type=int, default=1, help="dev contexts 0.. played per task (default: 1)")
    parser.add_argument("--baseline", metavar="DIR", help="time against the code of this source tree instead")
    parser.add_argument("--repeats", type=int, default=3, help="--baseline: runs of each tree (default: 3)")
    parser.add_argument("--time-only", action="store_true", help=argparse.SUPPRESS)  # --baseline's subprocesses
    args = parser.parse_args()
    if args.time_only:
        _time_only(args)
    elif args.baseline:
        _compare(args)
    else:
        _profile(args)


if __name__ == "__main__":
    main()
