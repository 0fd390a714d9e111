"""Rebuild the generated result blocks of docs/phyplan.md and docs/baselines.md from the committed files.

    python benchmarks/results_tables.py            # rewrite both pages' blocks from leaderboard_results/
    python benchmarks/results_tables.py --check    # exit 1, naming the page, if a block is out of date

Each page holds one block between the lines ``<!-- results:begin ... -->`` and ``<!-- results:end -->``:
the paper preset's test results (both settings, the tuned tasks) for that page's agents, as the
leaderboard aggregates them (``phyplan-leaderboard --preset paper --collect`` reads the same files):

* docs/phyplan.md: every registered agent that is not a baseline (PhyPlan, its ablations and
  variants): regret after the budget with the paper's figure in brackets, and the success rate;
* docs/baselines.md: the baselines (the ``baselines`` package's agents): the same, and their fits
  (mean wall time and real trials of a fit, per setting).

The held-out tasks' table is the README's and ``leaderboard.md``'s (the generalisation section);
every other table (reasoning time, each trial's regret, the paired tests) is in
``leaderboard_results/leaderboard/leaderboard.md`` and ``leaderboard_results/realistic/leaderboard/``.
A test (``tests/leaderboard/test_docs_results.py``) checks that the committed pages equal what
this script builds from the committed files.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable, Sequence

from phyplan_agents.eval import results
from phyplan_agents.eval.cli import parse_tasks
from phyplan_agents.eval.registry import AgentSpec, registered_agents
from phyplan_agents.leaderboard import aggregate
from phyplan_agents.leaderboard.aggregate import AgentRow
from phyplan_agents.leaderboard.cli import baseline_names, split_held_out
from phyplan_agents.leaderboard.presets import COMMITTED_ROOT, PRESETS
# The leaderboard's own cell formats and table layout, so the pages read as leaderboard.md does.
from phyplan_agents.leaderboard.report import (_budget, _cached_fits_text, _fit_text, _percent, _table,
                                               regret_table)

REPO = Path(__file__).resolve().parents[1]
BEGIN = "<!-- results:begin (python benchmarks/results_tables.py) -->"
END = "<!-- results:end -->"


def _by_agent(rows_by_setting: dict[str, Sequence[AgentRow]]) -> list[tuple[str, AgentRow]]:
    """(setting, row) pairs, agent by agent and each agent's settings in order."""
    names = list(dict.fromkeys(row.name for rows in rows_by_setting.values() for row in rows))
    found = {(setting, row.name): row for setting, rows in rows_by_setting.items() for row in rows}
    return [(setting, found[setting, name]) for name in names for setting in rows_by_setting
            if (setting, name) in found]


def success_table(rows_by_setting: dict[str, Sequence[AgentRow]], tasks: Sequence[str]) -> list[str]:
    """Per agent and setting, the share of contexts whose goal was reached within the budget."""
    return _table(["agent", "setting", *tasks, "mean"],
                  [[row.name, setting, *(_percent(row.cells[task].success_rate) for task in tasks),
                    _percent(row.mean_success(tasks))] for setting, row in _by_agent(rows_by_setting)])


def fit_table(rows_by_setting: dict[str, Sequence[AgentRow]], tasks: Sequence[str]) -> list[str]:
    """Per learning agent and setting, a fit's mean wall time and real trials over the tasks that
    trained, and how many of its fits loaded a cached model (the leaderboard's training columns)."""
    lines = [[row.name, setting, _fit_text(row, tasks, "fit_wall_s", "{:.0f} s"),
              _fit_text(row, tasks, "fit_real_trials", "{:.0f}"), _cached_fits_text(row, tasks)]
             for setting, row in _by_agent(rows_by_setting)
             if any(row.cells[task].fits_trained or row.cells[task].fits_from_cache for task in tasks)]
    if not lines:
        return ["(no fit recorded yet)"]
    return _table(["agent", "setting", "fit wall time (mean over tasks)", "real trials per fit",
                   "fits loaded from cache"], lines)


#: Each page, and whether an agent's row belongs on it given the baselines' names.
PAGES: dict[str, Callable[[str, set[str]], bool]] = {
    "docs/phyplan.md": lambda name, baselines: name not in baselines,
    "docs/baselines.md": lambda name, baselines: name in baselines,
}


def collect_rows(agents: Sequence[AgentSpec], root: Path = REPO / COMMITTED_ROOT) -> tuple[dict[str, list[AgentRow]], list[str]]:
    """The paper preset's rows per setting from the result files under ``root``, and its tasks (the
    held-out ones included: the README's block is built from the same rows)."""
    preset = PRESETS["paper"]
    tasks = parse_tasks(list(preset.tasks))
    rows = {setting: aggregate.collect(results.setting_root(root, setting), "test", agents, tasks, preset.seeds,
                                       preset.contexts, unregistered=True) for setting in preset.settings}
    return rows, tasks


def block(page: str, rows_by_setting: dict[str, list[AgentRow]], tasks: Sequence[str],
          agents: Sequence[AgentSpec]) -> str:
    """The text between ``page``'s markers: the tables of its registered ``agents`` on the tuned tasks of
    ``tasks``, from ``rows_by_setting``."""
    tasks = split_held_out(tasks)[0]
    names, baselines = {spec.name for spec in agents}, baseline_names(agents)
    chosen = {setting: [row for row in rows if row.name in names and PAGES[page](row.name, baselines)]
              for setting, rows in rows_by_setting.items()}
    budget = _budget([row for rows in chosen.values() for row in rows])
    lines = [f"Regret after {budget} trials on the test split (mean ± SE over contexts; the paper's Table 1 in "
             "brackets; \"–\": not run yet or not run here, with the reason in the notes):", ""]
    lines += regret_table(chosen, tasks)
    lines += ["", f"Success rate (goal reached within {budget} trials):", ""]
    lines += success_table(chosen, tasks)
    if page == "docs/baselines.md":
        lines += ["", "Fits (each unit's own, at the paper's budget; `docs/leaderboard.md`, \"Dev and test\"):", ""]
        lines += fit_table(chosen, tasks)
    return "\n".join(lines) + "\n"


def replace_block(text: str, content: str, page: str) -> str:
    if text.count(BEGIN) != 1 or text.count(END) != 1:
        raise ValueError(f"{page} must hold the lines {BEGIN!r} and {END!r} once each")
    before, rest = text.split(BEGIN)
    return f"{before}{BEGIN}\n{content}{END}{rest.split(END, 1)[1]}"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only compare; exit 1 if a page's block is out of date")
    args = parser.parse_args(argv)
    agents = registered_agents()
    rows, tasks = collect_rows(agents)
    stale = []
    for page in PAGES:
        path = REPO / page
        text = path.read_text()
        updated = replace_block(text, block(page, rows, tasks, agents), page)
        if updated != text:
            stale.append(page)
            if not args.check:
                path.write_text(updated)
    if args.check and stale:
        print(f"out of date: {', '.join(stale)}; run python benchmarks/results_tables.py", file=sys.stderr)
        return 1
    print(("out of date: " if args.check else "rewrote: ") + ", ".join(stale) if stale else "up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
