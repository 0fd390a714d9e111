"""``phyplan-leaderboard``: run every available agent on every task under a preset, then tabulate, test and plot.

A preset (:mod:`phyplan_agents.eval.presets`) fixes the protocol: ``quick`` (the default, a few
minutes) or ``paper`` (Table 1's: 30 test contexts per task, 1000 real samples per fit, both
settings, results in the committed ``leaderboard_results/``). ``--contexts``, ``--seeds``,
``--fit-budget``, ``--setting`` and ``--test-seed`` override it. Each setting is tabulated apart,
in its results folder's ``leaderboard/`` (``<results>/leaderboard/`` for the ideal setting,
``<results>/realistic/leaderboard/`` for the realistic one), or in ``--out`` (one subfolder per
setting when there are several):

- ``leaderboard.md``: the paper's Table 1 layout (regret after the budget, mean +- SE over
  contexts, the paper's figure in brackets, failed runs counted), the paper's headline claims
  recomputed, success rates, reasoning and training times, the regret after each trial, paired
  one-sided Wilcoxon signed-rank tests, the configuration hashes and the failed contexts;
- ``leaderboard.csv``: one row per (agent, task);
- ``regret_vs_trial.png``: best-so-far regret after each trial, per task;
- ``regret_vs_time.png``: regret against cumulative reasoning time, averaged over tasks (paper Fig. 9).

``summary.md`` (in ``--out``, else beside the first setting's tables) holds the table of every
setting and the claims: what the
README shows (``--readme README.md`` rewrites the README's block from it). ``--collect`` only
reads results already on disk.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence
from pathlib import Path

from phyplan_agents.eval import results
from phyplan_agents.eval.aggregate import AgentRow, collect
from phyplan_agents.eval.cli import add_run_arguments, add_selection_arguments, parse_tasks, run_units, units_for
from phyplan_agents.eval.executors import make_executor
from phyplan_agents.eval.plots import plot_regret_vs_time, plot_regret_vs_trial
from phyplan_agents.eval.presets import DEFAULT_PRESET, PRESETS, Preset, get_preset
from phyplan_agents.eval.provenance import is_installed
from phyplan_agents.eval.registry import get_agent, registered_agents
from phyplan_agents.eval.report import claims_lines, regret_table, render_markdown, write_csv
from phyplan_agents.runtime import setup_runtime

DESCRIPTION = """run every available agent on every task under a preset, then tabulate, test and plot.

Presets: """ + "; ".join(f"{name}: {preset.summary}" for name, preset in PRESETS.items()) + """.
Writes leaderboard.md (the paper's Table 1 layout, its headline claims recomputed, success rates,
reasoning and training times, paired Wilcoxon tests), leaderboard.csv, regret_vs_trial.png and
regret_vs_time.png (with matplotlib) per setting, and summary.md (every setting's table) into
the output folder."""
EXAMPLES = """examples:
  phyplan-leaderboard                                   the quick preset: 5 contexts per task, seed 0
  phyplan-leaderboard --preset paper                    the paper's protocol (hours), into leaderboard_results/
  phyplan-leaderboard --preset paper --collect --readme README.md   rebuild every table, plot and the README's
  phyplan-leaderboard --agents random phyplan --tasks launch bridge --contexts 20
  phyplan-leaderboard --collect                         tabulate what is on disk, run nothing
  phyplan-leaderboard --agents mypackage.agents:MyAgent --tasks phyplan/Launch-v0
"""
#: The options a preset fills when they are not given: (option's dest, the preset's field).
PRESET_OPTIONS = {"contexts": "contexts", "seeds": "seeds", "fit_budget": "fit_budget", "test_seed": "test_seed",
                  "results": "results_root"}
#: The README's leaderboard block lies between these lines (``--readme`` rewrites it).
README_BEGIN = "<!-- leaderboard:begin (phyplan-leaderboard --preset paper --collect --readme README.md) -->"
README_END = "<!-- leaderboard:end -->"


def apply_preset(args: argparse.Namespace) -> tuple[Preset, tuple[str, ...]]:
    """Fill the options left unset from ``args.preset``; return the preset as run (overrides applied,
    and named in ``overridden``) and the settings to run."""
    preset = get_preset(args.preset)
    overrides = {}
    for option, field in PRESET_OPTIONS.items():
        given = getattr(args, option)
        if given is None:
            setattr(args, option, getattr(preset, field))
        elif given != getattr(preset, field):
            overrides[field] = tuple(given) if isinstance(given, list) else given
    settings = preset.settings if args.setting is None else (args.setting,)
    if settings != preset.settings:
        overrides["settings"] = settings
    return dataclasses.replace(preset, **overrides, overridden=tuple(sorted(overrides))), settings


def write_leaderboard(out: Path, rows: Sequence[AgentRow], tasks: Sequence[str], split: str, contexts: int,
                      seeds: Sequence[int], command: str, setting: str = "ideal",
                      preset: str | None = None) -> list[Path]:
    """Write the Markdown, the CSV and (with matplotlib installed) the plots into ``out``; return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "leaderboard.md", out / "leaderboard.csv"]
    paths[0].write_text(render_markdown(rows, tasks, split, contexts, seeds, command, setting, preset))
    write_csv(paths[1], rows, tasks, split)
    if not is_installed("matplotlib"):
        print("matplotlib is not installed: plots skipped (pip install 'phyplan[agents]' adds it)", file=sys.stderr)
        return paths
    paths += [out / "regret_vs_trial.png", out / "regret_vs_time.png"]
    plot_regret_vs_trial(paths[2], rows, tasks)
    plot_regret_vs_time(paths[3], rows, tasks)
    return paths


def summary_markdown(rows_by_setting: dict[str, Sequence[AgentRow]], tasks: Sequence[str]) -> str:
    """Every setting's regret table and headline claims: the README's block, a function of the result files only."""
    lines = regret_table(rows_by_setting, tasks)
    for setting, rows in rows_by_setting.items():
        lines += ["", f"Headline claims, {setting} setting:", "", *claims_lines(rows, tasks)]
    return "\n".join(lines) + "\n"


def replace_readme_block(readme: str, block: str) -> str:
    """``readme`` with the text between :data:`README_BEGIN` and :data:`README_END` replaced by ``block``."""
    if readme.count(README_BEGIN) != 1 or readme.count(README_END) != 1:
        raise ValueError(f"the README must hold the lines {README_BEGIN!r} and {README_END!r} once each")
    before, rest = readme.split(README_BEGIN)
    _, after = rest.split(README_END)
    return f"{before}{README_BEGIN}\n{block}{README_END}{after}"


def readme_block(readme: str) -> str:
    """The text between the README's leaderboard markers (what :func:`replace_readme_block` wrote)."""
    return readme.split(README_BEGIN + "\n", 1)[1].split(README_END, 1)[0]


def _out_folder(args: argparse.Namespace, setting: str, several: bool) -> Path:
    """Where one setting's tables go: ``--out`` (a subfolder per setting when there are several),
    else the setting's results folder's ``leaderboard/``."""
    if args.out:
        return Path(args.out) / setting if several else Path(args.out)
    return results.setting_root(args.results, setting) / "leaderboard"


def main(argv: Sequence[str] | None = None) -> int:
    """``phyplan-leaderboard`` (and ``python -m phyplan_agents.eval.leaderboard``); returns the exit status."""
    parser = argparse.ArgumentParser(prog="phyplan-leaderboard", description=DESCRIPTION, epilog=EXAMPLES,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_selection_arguments(parser, default_tasks=["all"])
    parser.add_argument("--preset", choices=list(PRESETS), default=DEFAULT_PRESET,
                        help=f"the protocol (default: {DEFAULT_PRESET}); the options below override its fields")
    parser.add_argument("--out", help="output folder (default: <results>/leaderboard)")
    parser.add_argument("--collect", action="store_true",
                        help="only read results on disk; run nothing (every agent found under the results folder "
                             "is shown, registered or not)")
    parser.add_argument("--readme", metavar="PATH",
                        help="rewrite the leaderboard block of this README with summary.md's table")
    add_run_arguments(parser, contexts=PRESETS[DEFAULT_PRESET].contexts)
    # Left unset, these come from the preset (apply_preset); given, they override it.
    parser.set_defaults(**dict.fromkeys(PRESET_OPTIONS), setting=None)
    args = parser.parse_args(argv)
    try:
        preset, settings = apply_preset(args)
        agents = ([get_agent(name) for name in args.agents] if args.agents else
                  [spec for spec in registered_agents() if preset.ablations or not spec.ablation])
        tasks = parse_tasks(args.tasks)
        available = [spec for spec in agents if spec.check_available()[0]]
        units = [unit for setting in settings
                 for unit in units_for(argparse.Namespace(**{**vars(args), "setting": setting}), available, tasks,
                                       preset)]
        executor = None if args.collect else make_executor(args.executor, args.workers)
    except ValueError as error:
        parser.error(str(error))
    if executor is not None:
        setup_runtime()
    errors = [] if executor is None else run_units(args, units, executor)
    everything = args.agents is None
    command = " ".join(["phyplan-leaderboard", *(sys.argv[1:] if argv is None else argv)])
    rows_by_setting = {}
    for setting in settings:
        try:
            rows_by_setting[setting] = rows = collect(
                results.setting_root(args.results, setting), args.split, agents, tasks, args.seeds, args.contexts,
                paper_only_rows=everything, unregistered=everything)
        except ValueError as error:  # results of two configurations or context streams: no table
            print(f"phyplan-leaderboard: {setting} setting: {error}", file=sys.stderr)
            return 2
        folder = _out_folder(args, setting, len(settings) > 1)
        for path in write_leaderboard(folder, rows, tasks, args.split, args.contexts, args.seeds, command, setting,
                                      preset.name):
            print(f"wrote {path}")
    for setting, rows in rows_by_setting.items():
        print(f"The paper's headline claims, {setting} setting:", *claims_lines(rows, tasks), sep="\n")
    summary = summary_markdown(rows_by_setting, tasks)
    summary_path = (Path(args.out) if args.out else _out_folder(args, settings[0], False)) / "summary.md"
    summary_path.write_text(summary)
    print(f"wrote {summary_path}")
    if args.readme:
        readme = Path(args.readme)
        readme.write_text(replace_readme_block(readme.read_text(), summary))
        print(f"wrote {readme}")
    for error in errors:
        print(error, file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
