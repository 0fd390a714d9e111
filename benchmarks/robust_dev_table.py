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
  with that trial's reward less the reference's second trial's: what an agent does after its first.

``--against BEFORE`` compares instead each of ``--agents`` with its own results in another folder
(the same agent before and after a change of its code, on the same contexts), context by context::

    python benchmarks/robust_dev_table.py --results results/after --against results/before --agents phyplan

per agent and task (the tasks with the agent's results in both): the mean regret after the budget
in each, their paired difference (mean +- SE, and the largest in any context), the one-sided paired
Wilcoxon p of "after is lower" and of "after is higher", how many contexts played every trial the
same (tools and controls), and the reasoning per context (wall, median over the contexts) and the
agent process's CPU seconds per context (mean), each before / after and as a ratio. ``--setting``
chooses the setting of every table (default: realistic).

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


def _contexts(root, setting: str, agent: str, task: str) -> dict[int, dict]:
    path = results.unit_path(results.setting_root(root, setting), "dev", agent, task, 0)
    return {context["index"]: context for context in results.read_json(path)["contexts"]}


def _reasoning_s(context: dict) -> float:
    """Reset plus every act and observe of a context, wall seconds."""
    return context["reset_s"] + sum(trial["act_s"] + trial["observe_s"] for trial in context["trials"])


def _played(context: dict) -> list[tuple]:
    return [(tuple(trial["tools"]), tuple(trial["controls"])) for trial in context["trials"]]


def compare_runs(after, before, agent: str, tasks: Sequence[str], setting: str = "realistic") -> list[dict]:
    """Per task, one agent's dev results in ``after`` against those in ``before``, over the contexts
    both played: mean regrets, the paired difference, identical contexts and reasoning times."""
    rows = []
    for task in tasks:
        new, old = _contexts(after, setting, agent, task), _contexts(before, setting, agent, task)
        both = sorted(set(new) & set(old))
        if not both:
            raise ValueError(f"{task}: no context of {agent} is in both {after} and {before}")
        regret = {name: np.array([runs[i]["trials"][-1]["regret"] for i in both])
                  for name, runs in (("after", new), ("before", old))}
        differences = regret["after"] - regret["before"]
        after, before = (dict(zip(both, regret[name])) for name in ("after", "before"))
        rows.append({
            "task": task, "contexts": len(both), "regret_before": float(regret["before"].mean()),
            "regret_after": float(regret["after"].mean()), "difference": float(differences.mean()),
            "difference_se": results.standard_error(differences), "largest": float(np.abs(differences).max()),
            "p_lower": paired_wilcoxon(after, before)[0], "p_higher": paired_wilcoxon(before, after)[0],
            "identical": sum(_played(new[i]) == _played(old[i]) for i in both),
            **{f"wall_{name}": float(np.median([_reasoning_s(runs[i]) for i in both]))
               for name, runs in (("after", new), ("before", old))},
            **{f"cpu_{name}": float(np.mean([runs[i]["agent_cpu_s"] for i in both]))
               for name, runs in (("after", new), ("before", old))}})
    return rows


def _p_text(p: float | None) -> str:
    return "n/a" if p is None else f"{p:.3f}"


def _print_comparison(rows: list[dict], agent: str) -> None:
    print(f"\n{agent}: before / after, paired over the contexts both played\n")
    print("| task | contexts | regret before | regret after | after - before | largest abs difference "
          "| p (after lower) | p (after higher) "
          "| identical contexts | reasoning wall s (median) | ratio | agent CPU s (mean) | ratio |")
    print("|---|" + "---|" * 12)
    for row in rows:
        print(f"| {row['task']} | {row['contexts']} | {row['regret_before']:.4f} | {row['regret_after']:.4f} "
              f"| {row['difference']:+.4f} ± {row['difference_se']:.4f} | {row['largest']:.4f} "
              f"| {_p_text(row['p_lower'])} | {_p_text(row['p_higher'])} "
              f"| {row['identical']} / {row['contexts']} "
              f"| {row['wall_before']:.2f} / {row['wall_after']:.2f} | {row['wall_before'] / row['wall_after']:.2f}x "
              f"| {row['cpu_before']:.2f} / {row['cpu_after']:.2f} | {row['cpu_before'] / row['cpu_after']:.2f}x |")
    wall = [sum(row[f"wall_{name}"] for row in rows) / len(rows) for name in ("before", "after")]
    cpu = [sum(row[f"cpu_{name}"] for row in rows) / len(rows) for name in ("before", "after")]
    print(f"| mean over tasks | | | | | | | | | {wall[0]:.2f} / {wall[1]:.2f} | {wall[0] / wall[1]:.2f}x "
          f"| {cpu[0]:.2f} / {cpu[1]:.2f} | {cpu[0] / cpu[1]:.2f}x |")


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--results", required=True)
    parser.add_argument("--agents", nargs="+", required=True)
    parser.add_argument("--reference", default="phyplan-noadapt")
    parser.add_argument("--contexts", type=int, default=20)
    parser.add_argument("--switches", action="store_true")
    parser.add_argument("--setting", default="realistic", choices=phyplan_envs.SETTING_NAMES,
                        help="the setting of the results read (default: realistic)")
    parser.add_argument("--against", metavar="BEFORE",
                        help="compare each agent's results in --results with its own results in BEFORE")
    args = parser.parse_args(argv)
    if args.against:
        for agent in args.agents:
            tasks = [t for t in TASKS if all(results.unit_path(results.setting_root(folder, args.setting), "dev",
                                                               agent, t, 0).exists()
                                             for folder in (args.results, args.against))]
            if not tasks:
                raise SystemExit(f"{agent} has no task with dev results in both {args.results} and {args.against}")
            _print_comparison(compare_runs(args.results, args.against, agent, tasks, args.setting), agent)
        return
    names = list(dict.fromkeys([args.reference, *args.agents]))

    def read(folder: str) -> dict[str, AgentRow]:
        return {row.name: row for row in collect(results.setting_root(folder, args.setting), "dev",
                                                 [get_agent(n) for n in names], TASKS, [0], args.contexts,
                                                 paper_only_rows=False)}

    root = results.setting_root(args.results, args.setting)
    rows = read(args.results)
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

    if args.switches:
        print(f"\nContexts whose second trial changed construction (its reward less {args.reference}'s second):\n")
        for name in names:
            for task in tasks:
                changed = switches(root, name, args.reference, task)
                listed = ", ".join(f"{index} ({difference:+.2f})" for index, difference in changed)
                print(f"  {name} {task}: {len(changed)}" + (f": {listed}" if changed else ""))

if __name__ == "__main__":
    main()
