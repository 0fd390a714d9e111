"""``phyplan-eval``: evaluate registered agents on tasks and write one result file per unit.

Example::

    phyplan-eval --agent random --task Launch --split test --contexts 20
    phyplan-eval --agent random random-tools --task all --seeds 0 1 2 --workers 2
    RAY_ADDRESS=auto phyplan-eval --agent random --task all --executor ray
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from phyplan_agents.eval import results
from phyplan_agents.eval.cli import TASK_ORDER, add_run_arguments, parse_tasks, run_units, units_for
from phyplan_agents.eval.executors import make_executor
from phyplan_agents.eval.leaderboard import summarize_unit
from phyplan_agents.eval.registry import AGENTS, get_agent


def main(argv: Sequence[str] | None = None) -> int:
    """``phyplan-eval`` (and ``python -m phyplan_agents.eval.evaluate``); returns the exit status."""
    parser = argparse.ArgumentParser(prog="phyplan-eval", description=__doc__.split("\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--agent", nargs="+", required=True, metavar="NAME",
                        help=f"registered agent(s): {', '.join(sorted(AGENTS))}")
    parser.add_argument("--task", nargs="+", required=True, metavar="TASK",
                        help=f"task(s): {', '.join(TASK_ORDER)}, or 'all'")
    add_run_arguments(parser, contexts=20)
    args = parser.parse_args(argv)
    try:
        agents = [get_agent(name) for name in args.agent]
        tasks = parse_tasks(args.task)
        units = units_for(args, agents, tasks)
        for spec in agents:
            available, reason = spec.check_available()
            if not available:
                raise ValueError(f"agent {spec.name!r} cannot run here: {reason}")
        executor = make_executor(args.executor, args.workers)
    except ValueError as error:
        parser.error(str(error))
    errors = run_units(args, units, executor)
    for unit in units:
        if unit.path.exists():
            summary = summarize_unit(results.read_json(unit.path), unit.contexts)
            print(f"{unit.agent:>14} {unit.task:>9} seed {unit.seed}: regret after {unit.trials} trials "
                  f"{summary['regret_mean']:.3f} +- {summary['regret_se']:.3f}, success "
                  f"{summary['success_rate']:.0%}, failed {summary['failed']}/{summary['runs']}  -> {unit.path}")
    for error in errors:
        print(error, file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
