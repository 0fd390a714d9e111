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
import csv
import dataclasses
import datetime
import math
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from phyplan_agents.eval import results
from phyplan_agents.eval.cli import TASK_ORDER, add_run_arguments, parse_tasks, run_units, units_for
from phyplan_agents.eval.executors import make_executor
from phyplan_agents.eval.registry import AGENTS, AgentSpec, get_agent

#: The paper's Table 1: regret after 5 trials, (mean, SE) over its contexts.
PAPER_REGRET: dict[str, dict[str, tuple[float, float]]] = {
    "PhyPlan": {"Bounce": (0.08, 0.01), "Launch": (0.05, 0.01), "Slide": (0.29, 0.03), "Bridge": (0.15, 0.06),
                "Ricochet": (0.56, 0.10)},
    "MCTS Tool+Control": {"Bounce": (0.20, 0.01), "Launch": (0.17, 0.01), "Slide": (0.49, 0.05),
                          "Bridge": (0.42, 0.06), "Ricochet": (0.73, 0.09)},
    "Random": {"Bounce": (0.42, 0.04), "Launch": (0.40, 0.08), "Slide": (0.46, 0.07), "Bridge": (0.27, 0.03),
               "Ricochet": (1.53, 0.15)},
    "LLM": {"Bounce": (0.41, 0.07), "Launch": (0.40, 0.08), "Slide": (0.47, 0.08), "Bridge": (0.31, 0.06),
            "Ricochet": (1.90, 0.22)},
    "PPO": {"Bounce": (0.29, 0.05), "Launch": (0.35, 0.05), "Slide": (0.45, 0.08), "Bridge": (0.44, 0.03),
            "Ricochet": (1.11, 0.11)},
    "DQN": {"Bounce": (0.08, 0.02), "Launch": (0.36, 0.05), "Slide": (0.56, 0.10), "Bridge": (0.25, 0.06),
            "Ricochet": (0.83, 0.07)},
    "MBPO": {"Bounce": (0.48, 0.07), "Launch": (0.52, 0.10), "Slide": (0.58, 0.07), "Bridge": (0.63, 0.09),
             "Ricochet": (1.72, 0.17)},
}
#: The paper's joint tool+control reasoners (section 7); the others are control selectors.
PAPER_TOOLS = {"PhyPlan": "chooses", "MCTS Tool+Control": "chooses"}


@dataclasses.dataclass
class CellResult:
    """One agent on one task, over the requested contexts and seeds.

    Failed runs of a context are counted in ``failed`` and left out of every mean (counting them as
    some regret would reward crashing on tasks where random play scores worse than that).
    """

    agent: str
    task: str
    status: str = "ok"  # or why there is nothing to show
    budget: int = 0
    runs: int = 0  # (context, seed) runs found
    failed: int = 0
    errors: list[str] = dataclasses.field(default_factory=list)
    regret_by_context: dict[int, float] = dataclasses.field(default_factory=dict)  # mean over seeds
    regret_curve: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # mean after each trial
    regret_curve_se: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    cumulative_reasoning_s: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    success_rate: float = math.nan
    median_reasoning_s: float = math.nan
    proxy_calls_per_context: float = math.nan  # as the agent reported them (reset and every trial)
    fit_wall_s: float = math.nan  # mean over the fits that trained
    fit_real_trials: float = math.nan
    fits_trained: int = 0
    fits_from_cache: int = 0  # fits that loaded a cached model: no real trials, and no training time
    tools: str = "?"  # "chooses" or "reference", from the declared capabilities

    @property
    def has_results(self) -> bool:
        return bool(self.regret_by_context)

    @property
    def regret_mean(self) -> float:
        return float(np.mean(list(self.regret_by_context.values()))) if self.has_results else math.nan

    @property
    def regret_se(self) -> float:
        values = list(self.regret_by_context.values())
        return float(np.std(values, ddof=1) / np.sqrt(len(values))) if len(values) > 1 else math.nan


def summarize_units(agent: str, task: str, units: Sequence[dict], contexts: int) -> CellResult:
    """The :class:`CellResult` of result files ``units`` (one per seed), over contexts 0..contexts-1."""
    cell = CellResult(agent, task)
    budgets = {unit["header"]["trials"] for unit in units}
    if len(budgets) != 1:
        raise ValueError(f"{agent}/{task}: seeds were run with different trial budgets {sorted(budgets)}")
    cell.budget = budget = budgets.pop()
    regrets: dict[int, list[float]] = {}
    curves, times, reasoning, successes, proxy_calls = [], [], [], [], []
    for unit in units:
        capabilities = unit.get("capabilities")
        if capabilities is not None:
            cell.tools = "chooses" if capabilities["chooses_tools"] else "reference"
        for context in unit["contexts"]:
            if context["index"] >= contexts:
                continue
            cell.runs += 1
            if context["status"] != "ok":
                cell.failed += 1
                cell.errors.append(f"context {context['index']} (seed {unit['header']['seed']}): {context['error']}")
                continue
            curve = results.regret_curve(context, budget)
            curves.append(curve)
            regrets.setdefault(context["index"], []).append(curve[-1])
            thinking = results.reasoning_times(context)
            reasoning += thinking
            cumulative = np.cumsum(thinking)
            times.append(np.concatenate([cumulative, np.full(budget - len(cumulative), cumulative[-1])]))
            successes.append(any(trial["success"] for trial in context["trials"]))
            proxy_calls.append(context["reset_proxy_calls"] + sum(trial["proxy_calls"] for trial in context["trials"]))
    if curves:
        cell.regret_by_context = {index: float(np.mean(values)) for index, values in sorted(regrets.items())}
        curves = np.array(curves)
        cell.regret_curve = curves.mean(axis=0)
        cell.regret_curve_se = curves.std(axis=0, ddof=1) / np.sqrt(len(curves)) if len(curves) > 1 \
            else np.full(budget, np.nan)
        cell.cumulative_reasoning_s = np.mean(times, axis=0)
        cell.success_rate = float(np.mean(successes))
        cell.median_reasoning_s = float(np.median(reasoning))
        cell.proxy_calls_per_context = float(np.mean(proxy_calls))
    fits = [fit for unit in units for fit in unit["fits"] if fit["error"] is None]
    # Training spends at least one real trial (the harness refuses a budget of 0), so a fit that ran
    # none loaded its model from the cache: its milliseconds are not what training costs.
    trained = [fit for fit in fits if fit["real_trials"]]
    cell.fits_trained, cell.fits_from_cache = len(trained), len(fits) - len(trained)
    if trained:
        cell.fit_wall_s = float(np.mean([fit["wall_s"] for fit in trained]))
        cell.fit_real_trials = float(np.mean([fit["real_trials"] for fit in trained]))
    return cell


def summarize_unit(unit: dict, contexts: int) -> dict[str, float]:
    """Headline figures of one result file (what ``phyplan-eval`` prints)."""
    cell = summarize_units(unit["header"]["agent"], unit["header"]["task"], [unit], contexts)
    return {"regret_mean": cell.regret_mean, "regret_se": cell.regret_se, "success_rate": cell.success_rate,
            "failed": cell.failed, "runs": cell.runs}


@dataclasses.dataclass
class AgentRow:
    """A leaderboard row: one agent (registered, or known only from the paper) on every task."""

    name: str
    paper_name: str | None
    status: str  # "ok" or why it was not run
    cells: dict[str, CellResult]

    @property
    def tools(self) -> str:
        """From the capabilities recorded with the results, else from the paper's description."""
        recorded = {cell.tools for cell in self.cells.values()} - {"?"}
        if recorded:
            return recorded.pop()
        if self.paper_name in PAPER_REGRET:
            return PAPER_TOOLS.get(self.paper_name, "reference")
        return "?"


def collect(root: str | os.PathLike, split: str, agents: Sequence[AgentSpec], tasks: Sequence[str],
            seeds: Sequence[int], contexts: int, paper_only_rows: bool = True) -> list[AgentRow]:
    """Read every (agent, task, seed) result under ``root`` into leaderboard rows.

    Unavailable agents get a row that says why; with ``paper_only_rows``, the paper's agents that
    no registered agent stands for get a row with the paper's figures only.
    """
    rows = []
    for spec in agents:
        available, reason = spec.check_available()
        status = "ok" if available else f"not run: {reason}"
        cells = {}
        for task in tasks:
            files = [results.unit_path(root, split, spec.name, task, seed) for seed in seeds]
            found = [results.read_json(file) for file in files if file.exists()]
            if not available:
                cells[task] = CellResult(spec.name, task, status=status)
            elif not found:
                cells[task] = CellResult(spec.name, task, status=f"no results under {root}")
            else:
                cells[task] = summarize_units(spec.name, task, found, contexts)
        rows.append(AgentRow(spec.name, spec.paper_name, status, cells))
    if paper_only_rows:
        represented = {spec.paper_name for spec in agents}
        for paper_name in PAPER_REGRET:
            if paper_name not in represented:
                status = "not run: no agent in this repository implements it yet"
                rows.append(AgentRow(paper_name, paper_name, status,
                                     {task: CellResult(paper_name, task, status=status) for task in tasks}))
    return rows


def paired_wilcoxon(better: dict[int, float], worse: dict[int, float]) -> tuple[float | None, int]:
    """One-sided paired Wilcoxon signed-rank test of "``better``'s regret is lower than ``worse``'s"
    over the contexts both have; returns (p-value, number of pairs). The p-value is None when
    there is no pair or every pair is tied (no evidence either way)."""
    from scipy.stats import wilcoxon

    shared = sorted(set(better) & set(worse))
    differences = np.array([better[i] - worse[i] for i in shared])
    if not np.any(differences != 0):
        return None, len(shared)
    with warnings.catch_warnings():  # scipy warns on ties, which the test handles
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(wilcoxon(differences, alternative="less").pvalue), len(shared)


# --- output -----------------------------------------------------------------------------------------------
def _number(value: float, digits: int = 2) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def _regret_text(cell: CellResult, paper: tuple[float, float] | None) -> str:
    text = f"{_number(cell.regret_mean)} ± {_number(cell.regret_se)}" if cell.has_results else "–"
    if cell.failed:
        text += f" ({cell.failed}/{cell.runs} failed)"
    if paper is not None:
        text += f" [{paper[0]:.2f}]"
    return text


def _percent(fraction: float) -> str:
    return "–" if not math.isfinite(fraction) else f"{100 * fraction:.0f} %"


def _milliseconds(seconds: float) -> str:
    return "–" if not math.isfinite(seconds) else f"{1000 * seconds:.3g} ms"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + \
           ["| " + " | ".join(row) + " |" for row in rows]


def _task_mean(row: AgentRow, tasks: Sequence[str]) -> tuple[float, float]:
    """The average over tasks of the per-task means, with the SE of that average (independent tasks)."""
    cells = [row.cells[task] for task in tasks]
    if not all(cell.has_results for cell in cells):
        return math.nan, math.nan
    means = [cell.regret_mean for cell in cells]
    ses = [cell.regret_se for cell in cells]
    return float(np.mean(means)), float(np.sqrt(np.sum(np.square(ses))) / len(cells))


def render_markdown(rows: Sequence[AgentRow], tasks: Sequence[str], split: str, contexts: int,
                    seeds: Sequence[int], command: str) -> str:
    """The leaderboard as Markdown."""
    budget = next((cell.budget for row in rows for cell in row.cells.values() if cell.budget), 5)
    lines = [f"# PhyPlan leaderboard ({split} split)", "",
             f"{contexts} contexts per task, seed(s) {', '.join(map(str, seeds))}, {budget} real trials per "
             f"context. Produced by `{command}` on {datetime.date.today().isoformat()}.", "",
             f"## Regret after {budget} trials (mean ± SE over contexts; lower is better)", "",
             "Regret = 1 - best reward so far. In brackets: the paper's Table 1 figure for the same agent "
             "and task (Isaac Gym scenes; the paper's own contexts). \"tools\": *chooses* = the agent picks "
             "the construction, *reference* = it gets the task's reference construction and picks controls only.",
             ""]
    header = ["agent", "tools", *tasks, "mean", "notes"]
    table = []
    for row in rows:
        paper = PAPER_REGRET.get(row.paper_name, {})
        mean, mean_se = _task_mean(row, tasks)
        paper_mean = [paper[t][0] for t in tasks if t in paper]
        mean_text = f"{_number(mean)} ± {_number(mean_se)}" if math.isfinite(mean) else "–"
        if len(paper_mean) == len(tasks):
            mean_text += f" [{np.mean(paper_mean):.2f}]"
        notes = row.status if row.status != "ok" else \
            "; ".join(sorted({c.status for c in row.cells.values() if c.status != "ok"}))
        table.append([row.name, row.tools, *(_regret_text(row.cells[t], paper.get(t)) for t in tasks),
                      mean_text, notes])
    lines += _table(header, table)
    ran = [row for row in rows if any(cell.has_results for cell in row.cells.values())]
    lines += ["", f"## Success rate (goal reached within {budget} trials)", ""]
    lines += _table(["agent", *tasks, "mean"], [[row.name, *(_percent(row.cells[t].success_rate) for t in tasks),
                                                 _percent(np.mean([row.cells[t].success_rate for t in tasks]))]
                                                for row in ran])
    lines += ["", "## Reasoning time (median per trial) and training", "",
              "Reasoning time of a trial: the agent's `act` plus the `observe` of the previous trial "
              "(`reset` for the first), measured in the agent's process. Training (`fit`) is reported apart: "
              "mean wall time and real trials per fit that trained. A fit that loaded its model from the "
              "model cache runs no real trials and is counted apart, not averaged in "
              "(`PHYPLAN_MODEL_CACHE=off` measures every fit).", ""]
    lines += _table(["agent", *tasks, "fit time", "fit real trials", "fits loaded from cache"],
                    [[row.name, *(_milliseconds(row.cells[t].median_reasoning_s) for t in tasks),
                      _fit_text(row, tasks, "fit_wall_s", "{:.1f} s"), _fit_text(row, tasks, "fit_real_trials", "{:.0f}"),
                      _cached_fits_text(row, tasks)]
                     for row in ran])
    lines += ["", "## Regret after each trial (best so far, mean over contexts)", ""]
    lines += _table(["agent", "task", *(f"trial {t}" for t in range(1, budget + 1))],
                    [[row.name, task, *(f"{regret:.3f}" for regret in row.cells[task].regret_curve)]
                     for row in ran for task in tasks if row.cells[task].has_results])
    lines += ["", "## Paired one-sided Wilcoxon signed-rank tests", "",
              f"p-value of \"the row agent's regret after {budget} trials is lower than the column agent's\", "
              "paired over the contexts both completed (every agent plays the same contexts; seeds are "
              f"averaged per context). With n pairs the smallest possible p is 2^-n (n = {contexts}: "
              f"{2.0 ** -contexts:.3g}). – : no pair differs.", ""]
    if len(ran) < 2:
        lines.append("(fewer than two agents with results: nothing to compare)")
    for task in tasks:
        lines += [f"**{task}**", ""]
        matrix = []
        for row in ran:
            entries = []
            for column in ran:
                if column is row:
                    entries.append("")
                    continue
                p, _ = paired_wilcoxon(row.cells[task].regret_by_context, column.cells[task].regret_by_context)
                entries.append("–" if p is None else (f"**{p:.3f}**" if p < 0.05 else f"{p:.3f}"))
            matrix.append([row.name, *entries])
        lines += _table(["row < column", *(row.name for row in ran)], matrix) + [""]
    failures = [(row.name, cell) for row in rows for cell in row.cells.values() if cell.failed]
    if failures:
        lines += ["## Failed contexts", ""]
        for name, cell in failures:
            lines.append(f"- {name} / {cell.task}: {cell.failed} of {cell.runs} runs failed; first: {cell.errors[0]}")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _fit_text(row: AgentRow, tasks: Sequence[str], field: str, form: str) -> str:
    values = [getattr(row.cells[t], field) for t in tasks if math.isfinite(getattr(row.cells[t], field))]
    return form.format(np.mean(values)) if values else "–"


def _cached_fits_text(row: AgentRow, tasks: Sequence[str]) -> str:
    cached = sum(row.cells[t].fits_from_cache for t in tasks)
    fits = cached + sum(row.cells[t].fits_trained for t in tasks)
    return f"{cached} of {fits}" if fits else "–"


CSV_FIELDS = ("split", "agent", "paper_name", "task", "status", "tools", "budget", "runs", "failed", "contexts_ok",
              "regret_mean", "regret_se", "success_rate", "median_reasoning_s", "proxy_calls_per_context", "fit_wall_s",
              "fit_real_trials", "fits_trained", "fits_from_cache",
              "paper_regret", "paper_regret_se")


def write_csv(path: Path, rows: Sequence[AgentRow], tasks: Sequence[str], split: str) -> None:
    """One line per (agent, task) with the figures of the Markdown tables."""
    with open(path, "w", newline="") as file:
        writer = csv.DictWriter(file, CSV_FIELDS)
        writer.writeheader()
        for row in rows:
            for task in tasks:
                cell = row.cells[task]
                paper = PAPER_REGRET.get(row.paper_name, {}).get(task, (None, None))
                writer.writerow({
                    "split": split, "agent": row.name, "paper_name": row.paper_name or "", "task": task,
                    "status": cell.status, "tools": row.tools, "budget": cell.budget or "", "runs": cell.runs,
                    "failed": cell.failed, "contexts_ok": len(cell.regret_by_context),
                    "regret_mean": cell.regret_mean, "regret_se": cell.regret_se, "success_rate": cell.success_rate,
                    "median_reasoning_s": cell.median_reasoning_s,
                    "proxy_calls_per_context": cell.proxy_calls_per_context, "fit_wall_s": cell.fit_wall_s,
                    "fit_real_trials": cell.fit_real_trials, "fits_trained": cell.fits_trained,
                    "fits_from_cache": cell.fits_from_cache, "paper_regret": paper[0], "paper_regret_se": paper[1],
                })


def _pyplot():
    """matplotlib's pyplot on the file-only Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_regret_vs_trial(path: Path, rows: Sequence[AgentRow], tasks: Sequence[str]) -> None:
    """Best-so-far regret after each trial (mean +- SE over contexts), one panel per task."""
    plt = _pyplot()
    figure, axes = plt.subplots(1, len(tasks), figsize=(3.2 * len(tasks), 3.2), squeeze=False, sharex=True)
    for axis, task in zip(axes[0], tasks):
        for row in rows:
            cell = row.cells[task]
            if not cell.has_results:
                continue
            trials = np.arange(1, cell.budget + 1)
            (line,) = axis.plot(trials, cell.regret_curve, marker="o", label=row.name)
            axis.fill_between(trials, cell.regret_curve - cell.regret_curve_se,
                              cell.regret_curve + cell.regret_curve_se, color=line.get_color(), alpha=0.2)
        axis.set(title=task, xlabel="trial")
        axis.xaxis.get_major_locator().set_params(integer=True)
    axes[0][0].set_ylabel("regret (1 - best reward so far)")
    axes[0][-1].legend(fontsize="small")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def plot_regret_vs_time(path: Path, rows: Sequence[AgentRow], tasks: Sequence[str]) -> None:
    """The paper's Fig. 9: regret after t trials against the cumulative reasoning time, both averaged
    over the tasks (an agent is drawn when it has results on every task)."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(5, 3.6))
    for row in rows:
        cells = [row.cells[task] for task in tasks]
        if not all(cell.has_results for cell in cells):
            continue
        time = np.mean([cell.cumulative_reasoning_s for cell in cells], axis=0)
        regret = np.mean([cell.regret_curve for cell in cells], axis=0)
        axis.plot(time, regret, marker="o", label=row.name)
    axis.set(xscale="log", xlabel="cumulative reasoning time per context (s)", ylabel="mean regret over tasks",
             title="Regret vs reasoning time (trials 1..budget)")
    if axis.lines:
        axis.legend(fontsize="small")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def write_leaderboard(out: Path, rows: Sequence[AgentRow], tasks: Sequence[str], split: str, contexts: int,
                      seeds: Sequence[int], command: str) -> list[Path]:
    """Write the Markdown, CSV and plots into ``out``; return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "leaderboard.md", out / "leaderboard.csv", out / "regret_vs_trial.png", out / "regret_vs_time.png"]
    paths[0].write_text(render_markdown(rows, tasks, split, contexts, seeds, command))
    write_csv(paths[1], rows, tasks, split)
    plot_regret_vs_trial(paths[2], rows, tasks)
    plot_regret_vs_time(paths[3], rows, tasks)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    """``phyplan-leaderboard`` (and ``python -m phyplan_agents.eval.leaderboard``); returns the exit status."""
    parser = argparse.ArgumentParser(prog="phyplan-leaderboard", description=__doc__.split("\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--agents", nargs="+", metavar="NAME",
                        help=f"agents to include (default: every registered one: {', '.join(AGENTS)})")
    parser.add_argument("--tasks", nargs="+", default=["all"], metavar="TASK",
                        help=f"tasks (default: all: {', '.join(TASK_ORDER)})")
    parser.add_argument("--out", help="output folder (default: <results>/leaderboard)")
    parser.add_argument("--collect", action="store_true", help="only read results on disk; run nothing")
    add_run_arguments(parser, contexts=5)
    args = parser.parse_args(argv)
    try:
        agents = [get_agent(name) for name in args.agents] if args.agents else list(AGENTS.values())
        tasks = parse_tasks(args.tasks)
        units = units_for(args, [spec for spec in agents if spec.check_available()[0]], tasks)
        executor = None if args.collect else make_executor(args.executor, args.workers)
    except ValueError as error:
        parser.error(str(error))
    errors = [] if executor is None else run_units(args, units, executor)
    rows = collect(args.results, args.split, agents, tasks, args.seeds, args.contexts,
                   paper_only_rows=args.agents is None)
    command = " ".join(["phyplan-leaderboard", *(sys.argv[1:] if argv is None else argv)])
    out = Path(args.out) if args.out else Path(args.results) / "leaderboard"
    for path in write_leaderboard(out, rows, tasks, args.split, args.contexts, args.seeds, command):
        print(f"wrote {path}")
    for error in errors:
        print(error, file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
