"""The dev table of PhyPlan's adaptation and robustness variants: regret, success, paired differences, time.

    python benchmarks/robust_dev_table.py --results results/dev \\
        --agents phyplan-noadapt phyplan phyplan-latentadapt phyplan-robust ... [--reference phyplan-noadapt]

Reads the realistic dev results under ``--results`` with the leaderboard's :func:`collect` (so one
agent's files must share one configuration hash and one context stream) and prints, as markdown:

* regret after the budget, mean +- SE over the contexts, per task and averaged, and the share of
  contexts solved within the budget;
* the paired difference to ``--reference`` per task (mean +- SE over the contexts both played of
  ``regret(agent) - regret(reference)``; a star where it is beyond two SEs), then the one-sided
  paired Wilcoxon p-values of "the agent's regret is lower" (the leaderboard's test: a mean
  difference that one context dominates can be significant by ranks and not by its SE);
* each agent's time as a ratio to the reference's: reasoning per context (reset plus every act and
  observe, wall seconds, median over the contexts, mean over the tasks) and the agent process's
  CPU seconds (all contexts and tasks); both runs should have shared the machine alike;
* ``--switches``: per agent and task, the contexts whose second trial changed construction, each
  with that trial's reward less the reference's second trial's: what an agent does after its first;
* ``--against OTHER``: per agent, the paired difference to the same agent's results under the
  results folder ``OTHER`` (another version of the code on the same contexts: ``this - other``, mean
  +- SE, and the one-sided Wilcoxon p of "this version's regret is lower" and of "higher"), on the
  tasks both folders have.

The time ratios compare like with like only where the units ran side by side (one command, one
after the other, as ``docs/phyplan.md`` times them); across runs made at different loads they do not.
"""
from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

import numpy as np

import phyplan_envs
from phyplan_agents.eval import results
from phyplan_agents.eval.registry import get_agent
from phyplan_agents.leaderboard.aggregate import AgentRow, collect, paired_wilcoxon

TASKS = tuple(phyplan_envs.TASK_NAMES)


def _cell(mean: float, se: float, digits: int = 3) -> str:
    return "n/a" if math.isnan(mean) else f"{mean:.{digits}f} ± {se:.{digits}f}"


def paired(row: AgentRow, reference: AgentRow, task: str) -> tuple[float, float, int]:
    """Mean and SE of regret(row) - regret(reference) over the contexts both have, and their number."""
    mine, theirs = row.cells[task].regret_by_context, reference.cells[task].regret_by_context
    both = sorted(set(mine) & set(theirs))
    differences = [mine[i] - theirs[i] for i in both]
    if not differences:
        return math.nan, math.nan, 0
    return float(np.mean(differences)), results.standard_error(differences), len(differences)


def versus_other(rows: dict[str, AgentRow], others: dict[str, AgentRow], tasks: Sequence[str]) -> None:
    """Print each agent's paired difference to its row from another results folder, per task (the
    agents and tasks with results in both)."""
    names = [n for n in rows if any(others[n].cells[t].has_results for t in tasks)]
    tasks = [t for t in tasks if all(others[n].cells[t].has_results for n in names)]
    print("\n| A (this) - A (other) | " + " | ".join(tasks) + " |")
    print("|---|" + "---|" * len(tasks))
    for name in names:
        row, cells = rows[name], []
        for task in tasks:
            mean, se, n = paired(row, others[name], task)
            lower = paired_wilcoxon(row.cells[task].regret_by_context, others[name].cells[task].regret_by_context)[0]
            higher = paired_wilcoxon(others[name].cells[task].regret_by_context, row.cells[task].regret_by_context)[0]
            p = "n/a" if lower is None else f"p< {lower:.3f}, p> {higher:.3f}"
            cells.append("n/a" if n == 0 else f"{mean:+.3f} ± {se:.3f} ({p})")
        print(f"| {name} | " + " | ".join(cells) + " |")


def agent_cpu_s(root, agent: str, tasks: Sequence[str]) -> float:
    """The agent process's CPU seconds over every context of ``tasks`` (as the result files record them)."""
    return sum(context.get("agent_cpu_s") or 0.0 for task in tasks
               for context in results.read_json(results.unit_path(root, "dev", agent, task, 0))["contexts"])


def switches(root, agent: str, reference: str, task: str) -> list[tuple[int, float]]:
    """The contexts whose second trial used another construction than the first, each with that
    trial's reward less the reference's second trial's in the same context."""
    mine, theirs = ({context["index"]: context for context in results.read_json(
        results.unit_path(root, "dev", name, task, 0))["contexts"]} for name in (agent, reference))
    return [(index, context["trials"][1]["reward"] - theirs[index]["trials"][1]["reward"])
            for index, context in sorted(mine.items())
            if len(context["trials"]) > 1 and context["trials"][0]["tools"] != context["trials"][1]["tools"]
            and index in theirs and len(theirs[index]["trials"]) > 1]


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--results", required=True)
    parser.add_argument("--agents", nargs="+", required=True)
    parser.add_argument("--reference", default="phyplan-noadapt")
    parser.add_argument("--contexts", type=int, default=20)
    parser.add_argument("--switches", action="store_true")
    parser.add_argument("--against", help="another results folder: each agent's paired difference to its results there")
    args = parser.parse_args(argv)
    names = list(dict.fromkeys([args.reference, *args.agents]))

    def read(folder: str) -> dict[str, AgentRow]:
        return {row.name: row for row in collect(results.setting_root(folder, "realistic"), "dev",
                                                 [get_agent(n) for n in names], TASKS, [0], args.contexts,
                                                 paper_only_rows=False)}

    root = results.setting_root(args.results, "realistic")
    rows = read(args.results)
    others = read(args.against) if args.against else {}
    tasks = [t for t in TASKS if all(row.cells[t].has_results for row in rows.values())]
    reference = rows[args.reference]

    print("| agent | " + " | ".join(tasks) + " | mean | success |")
    print("|---|" + "---|" * (len(tasks) + 2))
    for name in names:
        row = rows[name]
        mean = float(np.mean([row.cells[t].regret_mean for t in tasks]))
        se = float(np.sqrt(np.sum(np.square([row.cells[t].regret_se for t in tasks]))) / len(tasks))
        print(f"| {name} | " + " | ".join(_cell(row.cells[t].regret_mean, row.cells[t].regret_se) for t in tasks)
              + f" | {_cell(mean, se)} | {100 * row.mean_success(tasks):.0f} % |")

    print(f"\n| A - {args.reference} | " + " | ".join(tasks) + " | reasoning wall ratio | agent CPU ratio |")
    print("|---|" + "---|" * (len(tasks) + 2))
    reference_time = np.mean([reference.cells[t].median_context_reasoning_s for t in tasks])
    reference_cpu = agent_cpu_s(root, args.reference, tasks)
    for name in names:
        if name == args.reference:
            continue
        cells = []
        for task in tasks:
            mean, se, _ = paired(rows[name], reference, task)
            cells.append(f"{mean:+.3f} ± {se:.3f}" + (" *" if abs(mean) > 2 * se else ""))
        ratio = np.mean([rows[name].cells[t].median_context_reasoning_s for t in tasks]) / reference_time
        cpu_ratio = agent_cpu_s(root, name, tasks) / reference_cpu
        print(f"| {name} | " + " | ".join(cells) + f" | {ratio:.2f}x | {cpu_ratio:.2f}x |")

    print(f"\n| p (Wilcoxon, A < {args.reference}) | " + " | ".join(tasks) + " |")
    print("|---|" + "---|" * len(tasks))
    for name in names:
        if name == args.reference:
            continue
        values = [paired_wilcoxon(rows[name].cells[t].regret_by_context, reference.cells[t].regret_by_context)[0]
                  for t in tasks]
        print(f"| {name} | " + " | ".join("n/a" if p is None else f"{p:.3f}" for p in values) + " |")

    print("\nSuccess within the budget (% of contexts):\n")
    print("| agent | " + " | ".join(tasks) + " |")
    print("|---|" + "---|" * len(tasks))
    for name in names:
        print(f"| {name} | " + " | ".join(f"{100 * rows[name].cells[t].success_rate:.0f}" for t in tasks) + " |")

    if others:
        versus_other(rows, others, tasks)

    if args.switches:
        print(f"\nContexts whose second trial changed construction (its reward less {args.reference}'s second):\n")
        for name in names:
            for task in tasks:
                changed = switches(root, name, args.reference, task)
                listed = ", ".join(f"{index} ({difference:+.2f})" for index, difference in changed)
                print(f"  {name} {task}: {len(changed)}" + (f": {listed}" if changed else ""))

if __name__ == "__main__":
    main()
