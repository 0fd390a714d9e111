"""``phyplan-leaderboard``: run every available agent on every task under a preset, then tabulate, test and plot.

A preset (:mod:`phyplan_agents.leaderboard.presets`) fixes the protocol: ``quick`` (the default, the
README's main job; the README says how long it takes) or ``paper`` (Table 1's: 30 test contexts per
task, 1000 real samples per fit, both settings, results in the committed ``leaderboard_results/``).
``--contexts``, ``--seeds``, ``--fit-budget``, ``--setting`` and ``--test-seed`` override it. Each
setting is tabulated apart, in its results folder's ``leaderboard/`` (``<results>/leaderboard/``
for the ideal setting, ``<results>/realistic/leaderboard/`` for the realistic one, so the quick
preset's table is ``results/realistic/leaderboard/leaderboard.md``), or in ``--out`` (one subfolder
per setting when there are several):

- ``leaderboard.md``: the paper's Table 1 layout (regret after the budget, mean +- SE over
  contexts, the paper's figure in brackets, failed runs counted), the paper's headline claims
  recomputed, success rates, reasoning and training times, the regret after each trial, paired
  one-sided Wilcoxon signed-rank tests, the configuration hashes and the failed contexts;
- ``leaderboard.csv``: one row per (agent, task);
- ``regret_vs_trial.png``: best-so-far regret after each trial, per task;
- ``regret_vs_time.png``: regret against cumulative reasoning time, averaged over tasks (paper Fig. 9);
- ``regret_vs_time_with_training.png``: the same against time to solution (reasoning plus each
  context's share of the per-task training).

``summary.md`` (in ``--out``, else beside the first setting's tables) holds the table of every
setting and the claims: what the
README shows (``--readme README.md`` rewrites the README's block from it). ``--collect`` only
reads results already on disk.

The run starts by saying what it runs, which agents it skips and why, and whether the installed
MuJoCo is not the pinned one; once the results are read, it warns when they were recorded with
another MuJoCo than the installed one; it ends with the compute time of the results it tabulated
(per agent and in total: CPU seconds where the files record them, else wall) and the files it wrote.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Collection, Sequence
from pathlib import Path

import phyplan_envs
from phyplan_agents.eval import results
from phyplan_agents.eval.cli import (add_run_arguments, add_selection_arguments, executor_for, parse_tasks,
                                     run_units, units_for)
from phyplan_agents.eval.provenance import is_installed, mujoco_warning
from phyplan_agents.eval.registry import AgentSpec, agent_package, get_agent, registered_agents
from phyplan_agents.leaderboard.aggregate import AgentRow, collect
from phyplan_agents.leaderboard.plots import plot_regret_vs_time, plot_regret_vs_trial
from phyplan_agents.leaderboard.presets import (DEFAULT_PRESET, PRESET_OPTIONS, PRESETS, Preset, describe_defaults,
                                                get_preset)
from phyplan_agents.leaderboard.report import (claims_lines, compute_time_lines, generalisation_section,
                                               regret_table, render_markdown, write_csv)
from phyplan_agents.runtime import setup_runtime

DESCRIPTION = """run every available agent on every task under a preset, then tabulate, test and plot.

Presets: """ + "; ".join(f"{name}: {preset.summary}" for name, preset in PRESETS.items()) + """.
Writes leaderboard.md (the paper's Table 1 layout, its headline claims recomputed, success rates,
reasoning and training times, time to solution, paired Wilcoxon tests), leaderboard.csv,
regret_vs_trial.png, regret_vs_time.png and regret_vs_time_with_training.png (with matplotlib) per
setting, and summary.md (every setting's table) into the output folder."""
EXAMPLES = """examples:
  phyplan-leaderboard                                   the quick preset: 5 contexts per task, seed 0
  phyplan-leaderboard --preset paper                    the paper's protocol (hours), into leaderboard_results/
  phyplan-leaderboard --preset paper --collect --readme README.md   rebuild every table, plot and the README's
  phyplan-leaderboard --agents random phyplan --tasks launch bridge --contexts 20
  phyplan-leaderboard --collect                         tabulate what is on disk, run nothing
  phyplan-leaderboard --agents mypackage.agents:MyAgent --tasks phyplan/Launch-v0
"""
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
        given = tuple(given) if isinstance(given, list) else given  # nargs options are lists, a preset's tuples
        if given is None:
            setattr(args, option, getattr(preset, field))
        elif given != getattr(preset, field):
            overrides[field] = given
    settings = preset.settings if args.setting is None else (args.setting,)
    if settings != preset.settings:
        overrides["settings"] = settings
    return dataclasses.replace(preset, **overrides, overridden=tuple(sorted(overrides))), settings


def split_held_out(tasks: Sequence[str]) -> tuple[list[str], list[str]]:
    """``tasks`` as (the tuned ones, the held-out ones: ``phyplan_envs.HELD_OUT_TASKS``), each in the given order."""
    held_out = [task for task in tasks if task in phyplan_envs.HELD_OUT_TASKS]
    return [task for task in tasks if task not in held_out], held_out


def baseline_names(agents: Sequence[AgentSpec]) -> set[str]:
    """The agents of the ``baselines`` package: what the generalisation table tests against."""
    return {spec.name for spec in agents if agent_package(spec.entry_point) == "baselines"}


def write_leaderboard(out: Path, rows: Sequence[AgentRow], tasks: Sequence[str], split: str, contexts: int,
                      seeds: Sequence[int], command: str, setting: str = "ideal",
                      preset: str | None = None, baselines: Collection[str] = ()) -> list[Path]:
    """Write the Markdown, the CSV and (with matplotlib installed) the plots into ``out``; return their paths.
    Held-out tasks among ``tasks`` get the generalisation section; every other table and plot is over the rest."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "leaderboard.md", out / "leaderboard.csv"]
    write_csv(paths[1], rows, tasks, split)
    tasks, held_out = split_held_out(tasks)
    paths[0].write_text(render_markdown(rows, tasks, split, contexts, seeds, command, setting, preset, held_out,
                                        baselines))
    if not is_installed("matplotlib"):
        print("matplotlib is not installed: plots skipped (pip install 'phyplan[agents]' adds it)", file=sys.stderr)
        return paths
    paths += [out / "regret_vs_trial.png", out / "regret_vs_time.png", out / "regret_vs_time_with_training.png"]
    plot_regret_vs_trial(paths[2], rows, tasks)
    plot_regret_vs_time(paths[3], rows, tasks)
    plot_regret_vs_time(paths[4], rows, tasks, with_training=True)
    return paths


def summary_markdown(rows_by_setting: dict[str, Sequence[AgentRow]], tasks: Sequence[str],
                     baselines: Collection[str] = ()) -> str:
    """Every setting's regret table and headline claims, then each setting's generalisation section
    when ``tasks`` hold held-out ones: the README's block, a function of the result files only."""
    tasks, held_out = split_held_out(tasks)
    lines = regret_table(rows_by_setting, tasks)
    for setting, rows in rows_by_setting.items():
        lines += ["", f"Headline claims, {setting} setting:", "", *claims_lines(rows, tasks)]
    for setting, rows in rows_by_setting.items():
        section = generalisation_section(rows, tasks, held_out, baselines, heading="###")
        if section:
            lines += ["", section[0] + f", {setting} setting", *section[1:]]
    return "\n".join(lines).rstrip() + "\n"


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


def _results_folders(args: argparse.Namespace, settings: Sequence[str]) -> str:
    return ", ".join(str(results.setting_root(args.results, setting)) for setting in settings)


def _print_header(args: argparse.Namespace, preset: Preset, settings: Sequence[str], agents: Sequence[AgentSpec],
                  availability: dict[str, tuple[bool, str]], tasks: Sequence[str]) -> None:
    """What the run does, every agent it skips and why, and, before a run, a warning when the installed
    MuJoCo is not the pinned one (the results' own versions are checked once they are read)."""
    folders = _results_folders(args, settings)
    overridden = f" (overridden: {', '.join(preset.overridden)})" if preset.overridden else ""
    action = "tabulating the results in" if args.collect else "results in"
    print(f"phyplan-leaderboard: preset {preset.name}{overridden}: {' and '.join(settings)} setting, {args.split} "
          f"split, {args.contexts} contexts per task, seed(s) {' '.join(map(str, args.seeds))}, "
          f"{len(agents)} agent(s) on {len(tasks)} task(s); {action} {folders}", flush=True)
    if not args.collect:
        for spec in agents:
            available, reason = availability[spec.name]
            if not available:
                print(f"skipping {spec.name}: {reason}", flush=True)
    if not args.collect:
        _warn_of_mujoco(set(), folders)


def _warn_of_mujoco(recorded: set[str], folders: str) -> None:
    """One line on stderr when the installed MuJoCo is not the one of ``recorded`` (empty: the pinned one)."""
    warning = mujoco_warning(recorded, folders)
    if warning:
        print(warning, file=sys.stderr, flush=True)


def _found_results_line(args: argparse.Namespace, settings: Sequence[str]) -> tuple[str, bool]:
    """``--collect``: which settings have results under ``--results`` (and where it looked), and whether
    any of ``settings`` has."""
    found = {setting: results.agents_with_results(results.setting_root(args.results, setting), args.split)
             for setting in phyplan_envs.SETTING_NAMES}
    parts = [f"the {setting} setting: {f'{len(names)} agent(s)' if names else 'none'} in "
             f"{results.setting_root(args.results, setting) / args.split}" for setting, names in found.items()]
    line = "found results for " + "; ".join(parts)
    others = [setting for setting, names in found.items() if names and setting not in settings]
    if others:
        line += f" (--setting {others[0]} tabulates the {others[0]} setting's)"
    return line, any(found[setting] for setting in settings)


def _contexts_note(rows: Sequence[AgentRow], contexts: int, setting: str) -> str | None:
    """A note when the files hold more contexts than the table uses."""
    on_disk = max((cell.contexts_on_disk for row in rows for cell in row.cells.values()), default=0)
    if on_disk <= contexts:
        return None
    return (f"{setting} setting: the table uses {contexts} of the {on_disk} contexts on disk per task "
            f"(--contexts {on_disk} uses them all)")


def main(argv: Sequence[str] | None = None) -> int:
    """``phyplan-leaderboard`` (and ``python -m phyplan_agents.leaderboard``); returns the exit status."""
    parser = argparse.ArgumentParser(prog="phyplan-leaderboard", description=DESCRIPTION, epilog=EXAMPLES,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_selection_arguments(parser, default_tasks=None, default_help=describe_defaults("tasks"))
    parser.add_argument("--preset", choices=list(PRESETS), default=DEFAULT_PRESET,
                        help=f"the protocol (default: {DEFAULT_PRESET}); the options below override its fields")
    parser.add_argument("--out", help="output folder (default: <results>/leaderboard for the ideal setting, "
                                      "<results>/<setting>/leaderboard for another)")
    parser.add_argument("--collect", action="store_true",
                        help="only read results on disk; run nothing (every agent found under the results folder "
                             "is shown, registered or not)")
    parser.add_argument("--readme", metavar="PATH",
                        help="rewrite the leaderboard block of this README with summary.md's table")
    add_run_arguments(parser, preset_defaults=describe_defaults)  # left unset, apply_preset fills them
    args = parser.parse_args(argv)
    try:
        preset, settings = apply_preset(args)
        agents = ([get_agent(name) for name in args.agents] if args.agents else
                  [spec for spec in registered_agents() if preset.ablations or not spec.ablation])
        tasks = parse_tasks(args.tasks)
        availability = {spec.name: spec.check_available() for spec in agents}
        available = [spec for spec in agents if availability[spec.name][0]]
        units = [unit for setting in settings
                 for unit in units_for(argparse.Namespace(**{**vars(args), "setting": setting}), available, tasks,
                                       preset.record())]
        executor = None if args.collect else executor_for(args, units)
    except ValueError as error:
        parser.error(str(error))
    everything = args.agents is None
    _print_header(args, preset, settings, agents, availability, tasks)
    if args.collect:
        line, any_found = _found_results_line(args, settings)
        print(line)
        if not any_found:
            print(f"phyplan-leaderboard: nothing to tabulate: no results for the {' or '.join(settings)} setting "
                  "(run without --collect to make them)", file=sys.stderr)
            return 1
    if executor is not None:
        setup_runtime()
    failed = None if executor is None else run_units(args, units, executor)
    command = " ".join(["phyplan-leaderboard", *(sys.argv[1:] if argv is None else argv)])
    rows_by_setting = {}
    for setting in settings:
        try:
            rows_by_setting[setting] = collect(
                results.setting_root(args.results, setting), args.split, agents, tasks, args.seeds, args.contexts,
                paper_only_rows=everything, unregistered=everything)
        except ValueError as error:  # unreadable files, or results of two configurations or context streams
            print(f"phyplan-leaderboard: {setting} setting: {error}", file=sys.stderr)
            return 2
        note = _contexts_note(rows_by_setting[setting], args.contexts, setting)
        if note:
            print(note)
    # The versions the tables' files were recorded with, as collect read them (no second read).
    recorded = {version for rows in rows_by_setting.values() for row in rows for cell in row.cells.values()
                for version in cell.mujoco_versions}
    if recorded:
        _warn_of_mujoco(recorded, _results_folders(args, settings))
    try:
        written = _write_outputs(args, preset, settings, rows_by_setting, tasks, command, baseline_names(agents))
    except OSError as error:  # e.g. --collect on a read-only results folder
        print(f"phyplan-leaderboard: cannot write {error.filename}: {error.strerror}; give --out a writable folder",
              file=sys.stderr)
        return 2
    tuned = split_held_out(tasks)[0]
    for setting, rows in rows_by_setting.items():
        print(f"The paper's headline claims, {setting} setting:", *claims_lines(rows, tuned), sep="\n")
    print(*compute_time_lines(rows_by_setting, tasks), sep="\n")
    print(*written, sep="\n")
    if failed:
        print(failed, file=sys.stderr)
        return 1
    return 0


def _write_outputs(args: argparse.Namespace, preset: Preset, settings: Sequence[str],
                   rows_by_setting: dict[str, Sequence[AgentRow]], tasks: Sequence[str], command: str,
                   baselines: Collection[str]) -> list[str]:
    """Write every setting's tables, summary.md and (``--readme``) the README; return one line on each."""
    written = []
    for setting, rows in rows_by_setting.items():
        paths = write_leaderboard(_out_folder(args, setting, len(settings) > 1), rows, tasks, args.split,
                                  args.contexts, args.seeds, command, setting, preset.name, baselines)
        written.append(f"wrote the {setting} setting's leaderboard: {paths[0]} "
                       f"(and {', '.join(path.name for path in paths[1:])} beside it)")
    summary_path = (Path(args.out) if args.out else _out_folder(args, settings[0], False)) / "summary.md"
    summary_path.write_text(summary_markdown(rows_by_setting, tasks, baselines))
    written.append(f"wrote {summary_path}")
    if args.readme:
        readme = Path(args.readme)
        readme.write_text(replace_readme_block(readme.read_text(), summary_path.read_text()))
        written.append(f"wrote {readme}")
    return written
