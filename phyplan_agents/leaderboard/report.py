"""The leaderboard's Markdown and CSV, from the cells of :mod:`.aggregate`."""
from __future__ import annotations

import csv
import datetime
import math
from collections.abc import Collection, Sequence
from pathlib import Path

import numpy as np

from phyplan_agents.eval.harness import format_duration
from phyplan_agents.eval.provenance import is_installed
from phyplan_agents.leaderboard.aggregate import AgentRow, CellResult, ComputeTime, SIGNIFICANCE, holm_adjusted, \
    paired_wilcoxon
from phyplan_agents.leaderboard.claims import headline_claims
from phyplan_agents.leaderboard.generalisation import RATIO_GOAL, generalisation_claims, generalisation_lines
from phyplan_agents.leaderboard.paper import PAPER_REGRET
from phyplan_envs._version import MUJOCO_VERSION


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


def _seconds(seconds: float) -> str:
    return "–" if not math.isfinite(seconds) else f"{seconds:.3g} s"


def _training_share_text(cell: CellResult) -> str:
    """A cell's training share per context; "cached" when its model came from the model cache (unknown)."""
    return "cached" if cell.training_cached else _seconds(cell.training_share_s)


def _time_to_solution_text(cell: CellResult) -> str:
    """``total (reasoning + training share)`` per context; "?" for a total whose training is unknown."""
    if not math.isfinite(cell.median_context_reasoning_s):
        return "–"
    total = "?" if cell.training_cached else _seconds(cell.time_to_solution_s)
    return f"{total} ({_seconds(cell.median_context_reasoning_s)} + {_training_share_text(cell)})"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + \
           ["| " + " | ".join(row) + " |" for row in rows]


def _budget(rows: Sequence[AgentRow]) -> int:
    return next((cell.budget for row in rows for cell in row.cells.values() if cell.budget), 5)


def regret_table(rows_by_setting: dict[str, Sequence[AgentRow]], tasks: Sequence[str]) -> list[str]:
    """Table 1's layout: regret after the budget per task and on average, the paper's figure in
    brackets, failed runs marked in their cell and counted in a column; with a ``setting`` column
    when there is more than one setting."""
    settings = list(rows_by_setting)
    # Agents that report replaced replies (an LLM's fallbacks) get them counted in a column of their own.
    cells = [cell for rows in rows_by_setting.values() for row in rows for cell in row.cells.values()]
    fallbacks = any(cell.fallbacks is not None for cell in cells)
    failed = any(cell.failed for cell in cells)
    header = ["agent", "tools", *(["setting"] if len(settings) > 1 else []), *tasks, "mean",
              *(["failed"] if failed else []), *(["fallbacks"] if fallbacks else []), "notes"]
    table = []
    for row, setting in sorted(((row, setting) for setting in settings for row in rows_by_setting[setting]),
                               key=lambda pair: (_row_order(rows_by_setting[settings[0]], pair[0].name),
                                                 settings.index(pair[1]))):
        paper = PAPER_REGRET.get(row.paper_name, {})
        mean, mean_se = row.mean_regret(tasks)
        paper_mean = [paper[t][0] for t in tasks if t in paper]
        mean_text = f"{_number(mean)} ± {_number(mean_se)}" if math.isfinite(mean) else "–"
        if len(paper_mean) == len(tasks):
            mean_text += f" [{np.mean(paper_mean):.2f}]"
        notes = row.status if row.status != "ok" else _missing_cells_note(row, tasks)
        table.append([row.name, row.tools, *([setting] if len(settings) > 1 else []),
                      *(_regret_text(row.cells[t], paper.get(t)) for t in tasks), mean_text,
                      *([_failed_text(row, tasks)] if failed else []),
                      *([_fallbacks_text(row, tasks)] if fallbacks else []), notes])
    return _table(header, table)


def _missing_cells_note(row: AgentRow, tasks: Sequence[str]) -> str:
    """The notes of a row that ran: nothing when complete, the tasks it lacks when it has some results."""
    missing = [task for task in tasks if not row.cells[task].has_results]
    if not missing:
        return ""
    if len(missing) == len(tasks):
        return "; ".join(sorted({row.cells[task].status for task in tasks}))
    return f"results missing for {', '.join(missing)}"


def _row_order(rows: Sequence[AgentRow], name: str) -> int:
    names = [row.name for row in rows]
    return names.index(name) if name in names else len(names)


def claims_lines(rows: Sequence[AgentRow], tasks: Sequence[str]) -> list[str]:
    """The paper's headline claims recomputed (:func:`.claims.headline_claims`), as bullets."""
    return [f"- {claim.text}" for claim in headline_claims(rows, tasks)]


def generalisation_section(rows: Sequence[AgentRow], tasks: Sequence[str], held_out: Sequence[str],
                           baselines: Collection[str], heading: str = "##") -> list[str]:
    """The held-out tasks' table and the generalisation claims (:mod:`.generalisation`); empty when no
    agent has results on a held-out task."""
    table = generalisation_lines(rows, tasks, held_out, baselines)
    if not table:
        return []
    return [f"{heading} Generalisation: the held-out tasks", "",
            "Held-out tasks were registered after every agent was frozen (`docs/leaderboard.md`, \"Dev and test\"): "
            "no agent or setting was tuned with them in sight. Each cell: regret after the budget (mean ± SE over "
            "contexts), its ratio to the agent's mean on the tuned tasks (the first column; the goal for PhyPlan "
            f"is at most {RATIO_GOAL}x) and p, the one-sided paired Wilcoxon test of \"lower than the best "
            "baseline's on this task\" (the baseline with the lowest mean there), **Holm-adjusted** over every "
            "test of this table (bold: adjusted p < 0.05).", "", *table, "",
            *(f"- {line}" for line in generalisation_claims(rows, tasks, held_out, baselines)), ""]


def render_markdown(rows: Sequence[AgentRow], tasks: Sequence[str], split: str, contexts: int,
                    seeds: Sequence[int], command: str, setting: str = "ideal", preset: str | None = None,
                    held_out: Sequence[str] = (), baselines: Collection[str] = ()) -> str:
    """The leaderboard of one split and setting as Markdown: every table over ``tasks``, then the
    generalisation section over ``held_out`` (tested against the rows named in ``baselines``)."""
    budget = _budget(rows)
    software = sorted({line for row in rows for cell in row.cells.values() for line in cell.software})
    other_mujoco = sorted({version for row in rows for cell in row.cells.values() for version in cell.mujoco_versions}
                          - {MUJOCO_VERSION})
    streams = sorted({seed for row in rows for cell in row.cells.values() for seed in cell.context_seeds})
    lines = [f"# PhyPlan leaderboard ({split} split, {setting} setting)", "",
             f"{contexts} contexts per task, seed(s) {', '.join(map(str, seeds))}, {budget} real trials per "
             f"context" + (f", context seed {streams[0]}" if streams else "") +
             (f", preset `{preset}`" if preset else "") +
             f". Produced by `{command}` on {datetime.date.today().isoformat()}.", "",
             *(["Results from " + ("; ".join(software) if len(software) == 1 else
                                   f"{len(software)} software versions: " + "; ".join(software)) + ".", ""]
               if software else []),
             *([f"Recorded with MuJoCo {' and '.join(other_mujoco)}, not the {MUJOCO_VERSION} this package pins "
                "and its committed results were recorded with: trials differ by millimetres to centimetres, "
                "so cells may differ within their errors (`docs/tasks.md`, \"MuJoCo versions\").", ""] if other_mujoco else []),
             f"## Regret after {budget} trials (mean ± SE over contexts; lower is better)", "",
             "Regret = 1 - best reward so far. In brackets: the paper's Table 1 figure for the same agent "
             "and task (Isaac Gym scenes; the paper's own contexts). \"tools\": *chooses* = the agent picks "
             "the construction, *reference* = it gets the task's reference construction and picks controls only. "
             "A failed run counts at the regret it had reached (1 if it played no trial); \"(k/n failed)\" marks "
             "the cells with failures, listed at the end.",
             ""]
    lines += regret_table({setting: rows}, tasks)
    lines += ["", "## The paper's headline claims, recomputed", "",
              "Over the tasks above: regret is the mean over tasks of the regret after the budget, reasoning "
              "time the mean over tasks of the cumulative reasoning time per context; time to solution adds each "
              "context's share of the per-task training (see \"Time to solution\" below).", ""]
    lines += claims_lines(rows, tasks)
    ran = [row for row in rows if any(cell.has_results for cell in row.cells.values())]
    lines += ["", f"## Success rate (goal reached within {budget} trials)", ""]
    lines += _table(["agent", *tasks, "mean"], [[row.name, *(_percent(row.cells[t].success_rate) for t in tasks),
                                                 _percent(row.mean_success(tasks))]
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
    lines += ["", "## Time to solution per context (reasoning + training share)", "",
              "As the paper counts it: the median over contexts of a context's reasoning time (its `reset`, "
              "`act`s and `observe`s, as above), plus the context's share of the per-task training (the wall "
              "time of the fit that trained the unit's model divided by the contexts of the unit, which it "
              "all served; 0 for an agent that does not train). \"cached\": the model was loaded from the "
              "model cache, trained by a run these result files do not record, so its share is unknown, not 0 s. "
              "Training real trials: real trials a unit's training spent.", ""]
    lines += _table(["agent", *tasks, "training real trials"],
                    [[row.name, *(_time_to_solution_text(row.cells[t]) for t in tasks),
                      _fit_text(row, tasks, "training_real_trials", "{:.0f}")]
                     for row in ran])
    lines += ["", "## Regret after each trial (best so far, mean over contexts)", ""]
    lines += _table(["agent", "task", *(f"trial {t}" for t in range(1, budget + 1))],
                    [[row.name, task, *(f"{regret:.3f}" for regret in row.cells[task].regret_curve)]
                     for row in ran for task in tasks if row.cells[task].has_results])
    lines += ["", "## Paired one-sided Wilcoxon signed-rank tests", "",
              f"p-value of \"the row agent's regret after {budget} trials is lower than the column agent's\", "
              "paired over the contexts both completed (every agent plays the same contexts; seeds are "
              f"averaged per context), **Holm-adjusted** over its family: every test in one task's table "
              f"(each ordered pair of agents, {len(ran)} x {len(ran) - 1} = {len(ran) * (len(ran) - 1)} here), so "
              "a bold p (adjusted p < 0.05) holds the chance of any false positive in that table below 5 %. "
              f"With n pairs the smallest possible raw p is 2^-n (n = {contexts}: {2.0 ** -contexts:.3g}). "
              "– : no pair differs.", ""]
    can_test = is_installed("scipy")
    if len(ran) < 2:
        lines.append("(fewer than two agents with results: nothing to compare)")
    elif not can_test:
        lines.append("(scipy is not installed, so no tests: pip install 'phyplan[agents]' adds it)")
    for task in tasks if len(ran) >= 2 and can_test else ():
        lines += [f"**{task}**", ""]
        pairs = [(row, column) for row in ran for column in ran if column is not row]
        adjusted = dict(zip(((row.name, column.name) for row, column in pairs), holm_adjusted(
            [paired_wilcoxon(row.cells[task].regret_by_context, column.cells[task].regret_by_context)[0]
             for row, column in pairs])))
        matrix = []
        for row in ran:
            entries = []
            for column in ran:
                p = None if column is row else adjusted[row.name, column.name]
                entries.append("" if column is row else "–" if p is None else
                               f"**{p:.3f}**" if p < SIGNIFICANCE else f"{p:.3f}")
            matrix.append([row.name, *entries])
        lines += _table(["row < column", *(row.name for row in ran)], matrix) + [""]
    lines += generalisation_section(rows, tasks, held_out, baselines)
    lines += ["## Configurations", "",
              "The hash of each agent's recorded configuration (entry point, config dataclass, fit budget; "
              "`docs/leaderboard.md`, \"Dev and test\"). A table never mixes two hashes of one agent.", ""]
    lines += _table(["agent", "configuration hash", "fit budget"],
                    [[row.name, ", ".join(sorted({h for c in row.cells.values() for h in c.configuration_hashes}))
                      or "–", _fit_budget_text(row)] for row in ran])
    lines.append("")
    unrecorded = [(row.name, cell) for row in ran for cell in row.cells.values() if cell.unrecorded_fit_seeds]
    if unrecorded:
        lines += ["## Fits without a record", "",
                  "These learning units record no model trained on their whole fit budget (a result file keeps "
                  "the record of the model it used under `fits[i].model`: the code that trained it and its real "
                  "trials); older files, or a model cache filled by a run that recorded nothing:", ""]
        lines += [f"- {name} / {cell.task}: seed(s) {', '.join(map(str, sorted(cell.unrecorded_fit_seeds)))}"
                  for name, cell in unrecorded] + [""]
    failures = [(row.name, cell) for row in rows for cell in row.cells.values() if cell.failed]
    if failures:
        lines += ["## Failed contexts", "", "Each counts in the tables above at the regret it had reached.", ""]
        for name, cell in failures:
            lines.append(f"- {name} / {cell.task}: {cell.failed} of {cell.runs} runs failed")
            lines += [f"  - {error.splitlines()[0][:300]}" for error in cell.errors]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _failed_text(row: AgentRow, tasks: Sequence[str]) -> str:
    runs = sum(row.cells[t].runs for t in tasks)
    return f"{sum(row.cells[t].failed for t in tasks)} of {runs}" if runs else "–"


def _fit_budget_text(row: AgentRow) -> str:
    budgets = sorted({cell.fit_budget for cell in row.cells.values() if cell.fit_budget is not None})
    return ", ".join(map(str, budgets)) or "–"


def _fallbacks_text(row: AgentRow, tasks: Sequence[str]) -> str:
    reported = [row.cells[t].fallbacks for t in tasks if row.cells[t].fallbacks is not None]
    return str(sum(reported)) if reported else "–"


def _fit_text(row: AgentRow, tasks: Sequence[str], field: str, form: str) -> str:
    """A training figure, mean over the tasks that trained; "cached" when every fit loaded a cached model."""
    values = [getattr(row.cells[t], field) for t in tasks if math.isfinite(getattr(row.cells[t], field))]
    if values:
        return form.format(np.mean(values))
    return "cached" if any(row.cells[t].training_cached for t in tasks) else "–"


def _cached_fits_text(row: AgentRow, tasks: Sequence[str]) -> str:
    cached = sum(row.cells[t].fits_from_cache for t in tasks)
    fits = cached + sum(row.cells[t].fits_trained for t in tasks)
    return f"{cached} of {fits}" if fits else "–"


CSV_FIELDS = ("split", "agent", "paper_name", "task", "status", "tools", "budget", "runs", "failed", "contexts_ok",
              "regret_mean", "regret_se", "success_rate", "median_reasoning_s", "proxy_calls_per_context", "fit_wall_s",
              "fit_real_trials", "fits_trained", "fits_from_cache", "fallbacks",
              "paper_regret", "paper_regret_se", "median_context_reasoning_s", "training_share_s", "training",
              "time_to_solution_s", "training_real_trials", "cpu_s", "cpu_units", "wall_s_without_cpu",
              "units_without_cpu")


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
                    "fits_from_cache": cell.fits_from_cache,
                    "fallbacks": "" if cell.fallbacks is None else cell.fallbacks,
                    "paper_regret": paper[0], "paper_regret_se": paper[1],
                    "median_context_reasoning_s": cell.median_context_reasoning_s,
                    "training_share_s": cell.training_share_s, "training": _training_status(cell),
                    "time_to_solution_s": cell.time_to_solution_s, "training_real_trials": cell.training_real_trials,
                    "cpu_s": cell.compute.cpu_s, "cpu_units": cell.compute.cpu_units,
                    "wall_s_without_cpu": cell.compute.wall_s, "units_without_cpu": cell.compute.wall_units,
                })


def _training_status(cell: CellResult) -> str:
    """The CSV's ``training``: "cached" (share unknown), "none" (the agent does not train), "trained",
    or "" for a cell without results."""
    if cell.training_cached:
        return "cached"
    if not math.isfinite(cell.training_share_s):
        return ""
    return "trained" if cell.training_share_s > 0 else "none"


def _units(count: int) -> str:
    return f"{count} unit" + ("" if count == 1 else "s")


def _compute_text(compute: ComputeTime) -> str:
    """Recorded CPU time, and the wall time of the units that record none, each saying which it is."""
    parts = ([f"{format_duration(compute.cpu_s)} CPU ({_units(compute.cpu_units)})"] if compute.cpu_units else []) + \
            ([f"{format_duration(compute.wall_s)} wall ({_units(compute.wall_units)} without CPU time)"]
             if compute.wall_units else []) + \
            ([f"{_units(compute.untimed_units)} without any time"] if compute.untimed_units else [])
    return " + ".join(parts) or "no units"


def compute_time_lines(rows_by_setting: dict[str, Sequence[AgentRow]], tasks: Sequence[str]) -> list[str]:
    """What the tabulated results cost to make, per agent and in total: the CPU seconds the result
    files record (the agent's process: its fit and its calls; the harness's: the env's trials), else
    the unit's wall time, saying which."""
    by_agent: dict[str, ComputeTime] = {}
    for rows in rows_by_setting.values():
        for row in rows:
            by_agent[row.name] = by_agent.get(row.name, ComputeTime()) + row.compute(tasks)
    timed = {name: compute for name, compute in by_agent.items() if compute.units}
    total = sum(timed.values(), ComputeTime())
    return [f"Compute time of the tabulated results ({', '.join(rows_by_setting)} setting; CPU where a result "
            "file records it, else its run's wall time):",
            *(f"  {name}: {_compute_text(compute)}" for name, compute in timed.items()),
            f"  total: {_compute_text(total)}"]
