"""``phyplan-leaderboard``: run every available agent on every task, then tabulate, test and plot.

Writes to the output folder (default ``results/leaderboard/``):

- ``leaderboard.md``: the paper's Table 1 layout (regret after the budget, mean +- SE over
  contexts, the paper's figure in brackets), success rates, reasoning and training times, and
  paired one-sided Wilcoxon signed-rank tests between agents (same contexts for every agent);
- ``leaderboard.csv``: one row per (agent, task);
- ``regret_vs_trial.png``: best-so-far regret after each trial, per task;
- ``regret_vs_time.png``: regret against cumulative reasoning time, averaged over tasks (paper Fig. 9).

``phyplan-leaderboard`` with no options is the quick default (5 contexts per task, seed 0);
``--collect`` only reads results already on disk.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from phyplan_agents.eval import results
from phyplan_agents.eval.aggregate import AgentRow, collect
from phyplan_agents.eval.cli import add_run_arguments, add_selection_arguments, parse_tasks, run_units, units_for
from phyplan_agents.eval.executors import make_executor
from phyplan_agents.eval.plots import plot_regret_vs_time, plot_regret_vs_trial
from phyplan_agents.eval.provenance import is_installed
from phyplan_agents.eval.registry import get_agent, registered_agents
from phyplan_agents.eval.report import render_markdown, write_csv
from phyplan_agents.runtime import setup_runtime

DESCRIPTION = """run every available agent on every task, then tabulate, test and plot.

Writes leaderboard.md (the paper's Table 1 layout, success rates, reasoning and training times,
paired Wilcoxon tests), leaderboard.csv, regret_vs_trial.png and regret_vs_time.png (with
matplotlib) into the output folder."""
EXAMPLES = """examples:
  phyplan-leaderboard                                   quick default: 5 contexts per task, seed 0
  phyplan-leaderboard --agents random phyplan --tasks launch bridge --contexts 20
  phyplan-leaderboard --collect                         tabulate what is on disk, run nothing
  phyplan-leaderboard --agents mypackage.agents:MyAgent --tasks phyplan/Launch-v0
"""


def write_leaderboard(out: Path, rows: Sequence[AgentRow], tasks: Sequence[str], split: str, contexts: int,
                      seeds: Sequence[int], command: str) -> list[Path]:
    """Write the Markdown, the CSV and (with matplotlib installed) the plots into ``out``; return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "leaderboard.md", out / "leaderboard.csv"]
    paths[0].write_text(render_markdown(rows, tasks, split, contexts, seeds, command))
    write_csv(paths[1], rows, tasks, split)
    if not is_installed("matplotlib"):
        print("matplotlib is not installed: plots skipped (pip install 'phyplan[agents]' adds it)", file=sys.stderr)
        return paths
    paths += [out / "regret_vs_trial.png", out / "regret_vs_time.png"]
    plot_regret_vs_trial(paths[2], rows, tasks)
    plot_regret_vs_time(paths[3], rows, tasks)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    """``phyplan-leaderboard`` (and ``python -m phyplan_agents.eval.leaderboard``); returns the exit status."""
    parser = argparse.ArgumentParser(prog="phyplan-leaderboard", description=DESCRIPTION, epilog=EXAMPLES,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_selection_arguments(parser, default_tasks=["all"])
    parser.add_argument("--out", help="output folder (default: <results>/leaderboard)")
    parser.add_argument("--collect", action="store_true",
                        help="only read results on disk; run nothing (every agent found under the results folder "
                             "is shown, registered or not)")
    add_run_arguments(parser, contexts=5)
    args = parser.parse_args(argv)
    try:
        agents = [get_agent(name) for name in args.agents] if args.agents else registered_agents()
        tasks = parse_tasks(args.tasks)
        units = units_for(args, [spec for spec in agents if spec.check_available()[0]], tasks)
        executor = None if args.collect else make_executor(args.executor, args.workers)
    except ValueError as error:
        parser.error(str(error))
    if executor is not None:
        setup_runtime()
    errors = [] if executor is None else run_units(args, units, executor)
    everything = args.agents is None
    root = results.setting_root(args.results, args.setting)
    rows = collect(root, args.split, agents, tasks, args.seeds, args.contexts, paper_only_rows=everything,
                   unregistered=everything)
    command = " ".join(["phyplan-leaderboard", *(sys.argv[1:] if argv is None else argv)])
    out = Path(args.out) if args.out else root / "leaderboard"
    for path in write_leaderboard(out, rows, tasks, args.split, args.contexts, args.seeds, command):
        print(f"wrote {path}")
    for error in errors:
        print(error, file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
