"""The generalisation table: every agent on the held-out tasks, beside its mean on the tasks it was tuned with.

Held-out tasks (``Task.held_out``) are registered after the agents were frozen
(:mod:`.freeze`, ``add-tasks``), so no agent and no setting was tuned with them in sight; they are
PHYRE's cross-template split for this benchmark. For one setting, :func:`generalisation_table` gives
per agent its mean regret over the tuned tasks, its regret on each held-out task and the ratio of
the two, and tests it against the best *baseline* on that task (the baseline row with the lowest
mean regret there; the baselines are the agents of the ``baselines`` package): a paired one-sided
Wilcoxon signed-rank test of "this agent's regret is lower", Holm-adjusted over the family of every
such test in the table (:func:`.aggregate.holm_adjusted`). :func:`generalisation_claims` states the
paper's generalisation claim and ours: PhyPlan below every baseline on each held-out task, and
within :data:`RATIO_GOAL` of its own mean on the tuned tasks.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection, Sequence

from phyplan_agents.leaderboard.aggregate import SIGNIFICANCE, AgentRow, holm_adjusted, paired_wilcoxon

#: The paper's claim (its abstract), which it shows on its five tasks, none of them held out.
PAPER_GENERALISATION_CLAIM = "generalizability across novel physical reasoning tasks"
#: Our goal on a held-out task: PhyPlan's regret at most this multiple of its mean on the tuned tasks.
RATIO_GOAL = 1.5


@dataclasses.dataclass(frozen=True)
class HeldOutCell:
    """One agent on one held-out task: regret mean and SE, ratio to its tuned mean, the test against the best baseline."""

    regret: float
    regret_se: float
    ratio: float  # regret / the agent's mean on the tuned tasks
    best_baseline: str | None  # the row it is tested against (None: no baseline has results here)
    p_adjusted: float | None  # Holm-adjusted; None when untested (no baseline, itself, or every pair tied)


def best_baseline(rows: Sequence[AgentRow], task: str, baselines: Collection[str]) -> AgentRow | None:
    """The baseline row with the lowest mean regret on ``task`` (None when no baseline has results there)."""
    candidates = [row for row in rows if row.name in baselines and row.cells[task].has_results]
    return min(candidates, key=lambda row: row.cells[task].regret_mean) if candidates else None


def generalisation_table(rows: Sequence[AgentRow], tuned: Sequence[str], held_out: Sequence[str],
                         baselines: Collection[str]) -> dict[str, dict[str, HeldOutCell]]:
    """Per agent with results on a held-out task, per such task: its :class:`HeldOutCell`."""
    ran = [row for row in rows if any(row.cells[task].has_results for task in held_out)]
    best = {task: best_baseline(rows, task, baselines) for task in held_out}
    tests = [(row, task) for row in ran for task in held_out
             if row.cells[task].has_results and best[task] is not None and best[task] is not row]
    adjusted = dict(zip(((row.name, task) for row, task in tests), holm_adjusted(
        [paired_wilcoxon(row.cells[task].regret_by_context, best[task].cells[task].regret_by_context)[0]
         for row, task in tests])))
    table: dict[str, dict[str, HeldOutCell]] = {}
    for row in ran:
        tuned_mean = row.mean_regret(tuned)[0]
        table[row.name] = {
            task: HeldOutCell(cell.regret_mean, cell.regret_se,
                              cell.regret_mean / tuned_mean if tuned_mean > 0 else math.nan,
                              None if best[task] is None else best[task].name, adjusted.get((row.name, task)))
            for task, cell in ((task, row.cells[task]) for task in held_out) if cell.has_results}
    return table


def _number(value: float) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.2f}"


def generalisation_lines(rows: Sequence[AgentRow], tuned: Sequence[str], held_out: Sequence[str],
                         baselines: Collection[str]) -> list[str]:
    """The table as Markdown lines (empty when no agent has results on a held-out task)."""
    table = generalisation_table(rows, tuned, held_out, baselines)
    if not table:
        return []
    header = ["agent", "tuned tasks (mean)", *(f"{task} (ratio; p)" for task in held_out), "held-out mean"]
    by_name = {row.name: row for row in rows}
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, cells in table.items():
        row = by_name[name]
        mean, se = row.mean_regret(tuned)
        entries = []
        for task in held_out:
            cell = cells.get(task)
            if cell is None:
                entries.append("–")
                continue
            p = "best baseline" if cell.best_baseline == name else "–" if cell.p_adjusted is None else (
                f"**{cell.p_adjusted:.3f}**" if cell.p_adjusted < SIGNIFICANCE else f"{cell.p_adjusted:.3f}")
            entries.append(f"{_number(cell.regret)} ± {_number(cell.regret_se)} ({_number(cell.ratio)}x; {p})")
        held_out_mean = row.mean_regret(held_out)[0]
        lines.append("| " + " | ".join([name, f"{_number(mean)} ± {_number(se)}", *entries,
                                        _number(held_out_mean)]) + " |")
    return lines


def generalisation_claims(rows: Sequence[AgentRow], tuned: Sequence[str], held_out: Sequence[str],
                          baselines: Collection[str]) -> list[str]:
    """The paper's generalisation claim and ours, computed from ``rows`` (one setting)."""
    lines = [f"the paper claims {PAPER_GENERALISATION_CLAIM}; its tasks are the five it tuned on, none held out"]
    phyplan = next((row for row in rows if row.paper_name == "PhyPlan" and row.status == "ok"), None)
    table = generalisation_table(rows, tuned, held_out, baselines)
    if phyplan is None or phyplan.name not in table or not held_out:
        return lines + ["ours: no PhyPlan results on the held-out tasks yet"]
    cells = table[phyplan.name]
    below = [task for task in held_out if task in cells and all(
        cells[task].regret < row.cells[task].regret_mean for row in rows
        if row.name in baselines and row.cells[task].has_results)]
    within = [task for task in held_out if task in cells and cells[task].ratio <= RATIO_GOAL]
    significant = [task for task in held_out if task in cells and cells[task].p_adjusted is not None
                   and cells[task].p_adjusted < SIGNIFICANCE]
    tuned_mean = phyplan.mean_regret(tuned)[0]
    return lines + [
        f"ours, on {len(held_out)} held-out task(s) met first in this run: {phyplan.name}'s regret is below every "
        f"baseline's on {len(below)} ({', '.join(below) or 'none'}), significantly below the best baseline's on "
        f"{len(significant)} ({', '.join(significant) or 'none'}; Holm-adjusted p < {SIGNIFICANCE}), and within "
        f"{RATIO_GOAL}x of its mean on the tuned tasks ({_number(tuned_mean)}) on {len(within)} "
        f"({', '.join(within) or 'none'})"]
