"""The paper's Fig. 11: many real trials on one context, to see an agent adapt (or not).

The paper plays 50 trials of one *Bounce* context with PhyPlan and PhyPlan-NoAdapt and plots
where the ball landed, relative to the goal, after each trial. This command does the same for any
registered agents, in any settings::

    python -m phyplan_agents.leaderboard.adaptation --agents phyplan phyplan-noadapt phyplan-modeladapt \\
        --task Bounce --trials 50 --setting ideal realistic

It runs one unit per (agent, setting) through the harness (context 0 of the split, resumable like
any unit) into its own results folder (default ``results/adaptation``: a 50-trial unit cannot share
a folder with the leaderboard's 5-trial units), then writes ``adaptation.png`` (landing points
relative to the goal, coloured by trial, one panel per agent and setting, and the regret after
each trial) and ``adaptation.csv`` (one row per trial). ``--collect`` only plots what is on disk.
"""
from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import phyplan_envs
from phyplan_agents.eval import results
from phyplan_agents.eval.cli import parse_tasks
from phyplan_agents.eval.contexts import CONTEXT_SEED, SPLITS
from phyplan_agents.eval.executors import make_executor, usable_cores
from phyplan_agents.eval.harness import SweepError, UnitSpec, run_sweep
from phyplan_agents.eval.provenance import is_installed
from phyplan_agents.eval.registry import get_agent
from phyplan_agents.leaderboard.plots import pyplot
from phyplan_agents.runtime import setup_runtime

#: The paper's Fig. 11: Bounce, 50 trials.
PAPER_TASK, PAPER_TRIALS = "Bounce", 50
DEFAULT_ROOT = results.DEFAULT_ROOT / "adaptation"
CSV_FIELDS = ("agent", "setting", "task", "trial", "dx", "dy", "reward", "regret", "status")


def units(agents: Sequence[str], task: str, settings: Sequence[str], trials: int, seed: int, split: str,
          root: str, test_seed: int = CONTEXT_SEED, trial_timeout_s: float = 600.0) -> list[UnitSpec]:
    """One single-context unit per (agent, setting): context 0 of ``split``, ``trials`` real trials."""
    specs = [get_agent(name) for name in agents]
    return [UnitSpec(agent=spec.name, entry_point=spec.entry_point, task=task, split=split, seed=seed, contexts=1,
                     trials=trials, fit_budget=spec.fit_budget, trial_timeout_s=trial_timeout_s, results_root=root,
                     setting=setting, test_seed=test_seed, spec=spec)
            for spec in specs for setting in settings]


def trial_rows(unit: UnitSpec) -> list[dict]:
    """One row per trial of the unit's context: the landing point relative to the goal, reward, regret so far."""
    data = results.read_json(unit.path)
    context = data["contexts"][0]
    goal = np.array(context["goal"])
    return [{"agent": unit.agent, "setting": unit.setting, "task": unit.task, "trial": trial["trial"],
             "dx": trial["outcome"][0] - goal[0], "dy": trial["outcome"][1] - goal[1], "reward": trial["reward"],
             "regret": trial["regret"], "status": context["status"]} for trial in context["trials"]]


def plot_adaptation(path: Path, rows_by_unit: dict[UnitSpec, list[dict]], trials: int) -> None:
    """Landing points relative to the goal per (agent, setting), coloured by trial; then regret per trial."""
    plt = pyplot()
    panels = list(rows_by_unit)
    figure, axes = plt.subplots(1, len(panels) + 1, figsize=(3.4 * (len(panels) + 1), 3.4), squeeze=False)
    for axis, unit in zip(axes[0], panels):
        rows = rows_by_unit[unit]
        points = axis.scatter([r["dx"] for r in rows], [r["dy"] for r in rows], c=[r["trial"] for r in rows],
                              cmap="viridis", vmin=1, vmax=trials, s=14)
        axis.scatter([0], [0], marker="*", s=120, color="red", label="goal")
        axis.set(title=f"{unit.agent} ({unit.setting})", xlabel="x - goal x (m)", ylabel="y - goal y (m)",
                 aspect="equal")
        axis.autoscale()
    figure.colorbar(points, ax=axes[0][len(panels) - 1], label="trial")
    curve_axis = axes[0][-1]
    for unit, rows in rows_by_unit.items():
        curve_axis.plot([r["trial"] for r in rows], [r["regret"] for r in rows], label=f"{unit.agent} ({unit.setting})")
    curve_axis.set(title="regret (best so far)", xlabel="trial")
    curve_axis.legend(fontsize="x-small")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m phyplan_agents.leaderboard.adaptation``; returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m phyplan_agents.leaderboard.adaptation",
                                     description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--agent", "--agents", dest="agents", nargs="+", metavar="AGENT", required=True,
                        help="registered agent(s) or module:Class")
    parser.add_argument("--task", default=PAPER_TASK, help=f"the task (default: {PAPER_TASK}, as in the paper)")
    parser.add_argument("--setting", "--settings", dest="settings", nargs="+", choices=phyplan_envs.SETTING_NAMES,
                        default=list(phyplan_envs.SETTING_NAMES), help="env settings (default: all)")
    parser.add_argument("--trials", type=int, default=PAPER_TRIALS,
                        help=f"real trials on the context (default: {PAPER_TRIALS}, as in the paper)")
    parser.add_argument("--seed", type=int, default=0, help="evaluation seed (default: 0)")
    parser.add_argument("--split", choices=SPLITS, default="test", help="context stream (default: test)")
    parser.add_argument("--test-seed", type=int, default=CONTEXT_SEED,
                        help=f"the test split's context stream (default: {CONTEXT_SEED})")
    parser.add_argument("--trial-timeout", type=float, default=600.0,
                        help="seconds each reset/act/observe call may take (default: 600)")
    parser.add_argument("--results", default=str(DEFAULT_ROOT), help=f"results folder (default: {DEFAULT_ROOT})")
    parser.add_argument("--out", help="output folder (default: the results folder)")
    parser.add_argument("--workers", type=int, default=usable_cores(),
                        help=f"units run in parallel; 1 runs them in this process (default: the usable cores, "
                             f"{usable_cores()} here)")
    parser.add_argument("--collect", action="store_true", help="only plot results on disk; run nothing")
    parser.add_argument("--force", action="store_true", help="redo units that already have results")
    args = parser.parse_args(argv)
    try:
        [task] = parse_tasks([args.task])
        todo = units(args.agents, task, args.settings, args.trials, args.seed, args.split, args.results,
                     args.test_seed, args.trial_timeout)
    except ValueError as error:
        parser.error(str(error))
    status = 0
    if not args.collect:
        setup_runtime()
        executor = make_executor("process", min(args.workers, max(len(todo), 1)))
        try:
            run_sweep(todo, executor, force=args.force)
        except SweepError as error:
            print(error, file=sys.stderr)
            status = 1
        finally:
            executor.shutdown()
    done = {unit: trial_rows(unit) for unit in todo if unit.path.exists()}
    if not done:
        print("no results to plot", file=sys.stderr)
        return 1
    out = Path(args.out or args.results)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "adaptation.csv", "w", newline="") as file:
        writer = csv.DictWriter(file, CSV_FIELDS)
        writer.writeheader()
        writer.writerows(row for rows in done.values() for row in rows)
    print(f"wrote {out / 'adaptation.csv'}")
    if is_installed("matplotlib"):
        plot_adaptation(out / "adaptation.png", done, args.trials)
        print(f"wrote {out / 'adaptation.png'}")
    return status


if __name__ == "__main__":
    sys.exit(main())
