"""``phyplan-eval``: evaluate agents on tasks and write one result file per (agent, task, seed)."""
from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence

from phyplan_agents.eval import results
from phyplan_agents.eval.cli import (add_run_arguments, add_selection_arguments, executor_for, parse_tasks,
                                     run_units, units_for)
from phyplan_agents.eval.harness import UnitSpec
from phyplan_agents.eval.registry import get_agent
from phyplan_agents.runtime import setup_runtime

EXAMPLES = """examples:
  phyplan-eval --agent random --task Launch --split test --contexts 20
  phyplan-eval --agents random random-tools --tasks all --seeds 0 1 2 --workers 2
  phyplan-eval --agent mypackage.agents:MyAgent --task phyplan/Bridge-v0
  RAY_ADDRESS=auto phyplan-eval --agent random --task all --executor ray
"""


def unit_summary(unit: UnitSpec) -> str:
    """One line on a finished unit: its regret and success (after the trials its file holds), or why it has none."""
    headline = results.unit_headline(results.read_json(unit.path), unit.contexts)
    where = f"{unit.agent:>14} {unit.task:>9} seed {unit.seed}"
    failed, runs = headline.failed, headline.runs
    if failed == runs:
        return (f"{where}: every context failed ({failed}/{runs}), counted at regret {headline.regret_mean:.3f}; "
                f"first: {headline.errors[0]}  -> {unit.path}")
    spread = f" +- {headline.regret_se:.3f}" if math.isfinite(headline.regret_se) else ""
    return (f"{where}: regret after {headline.budget} trials {headline.regret_mean:.3f}{spread}, success "
            f"{headline.success_rate:.0%}, failed {failed}/{runs}  -> {unit.path}")


def main(argv: Sequence[str] | None = None) -> int:
    """``phyplan-eval`` (and ``python -m phyplan_agents.eval.evaluate``); returns the exit status."""
    parser = argparse.ArgumentParser(prog="phyplan-eval", description=__doc__.split(": ", 1)[1], epilog=EXAMPLES,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_selection_arguments(parser, default_tasks=None)
    add_run_arguments(parser, contexts=20)
    args = parser.parse_args(argv)
    try:
        if not args.agents:
            raise ValueError("give at least one agent with --agent")
        agents = [get_agent(name) for name in args.agents]
        tasks = parse_tasks(args.tasks)
        units = units_for(args, agents, tasks)
        for spec in agents:
            available, reason = spec.check_available()
            if not available:
                raise ValueError(f"agent {spec.name!r} cannot run here: {reason}")
        executor = executor_for(args, units)
    except ValueError as error:
        parser.error(str(error))
    setup_runtime()
    failed = run_units(args, units, executor)
    # A unit that could not run keeps the file it had, which is not this command's result: no summary.
    for unit in units:
        if unit.path.exists() and not (failed and unit in failed.failures):
            print(unit_summary(unit))
    if failed:
        print(failed, file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
