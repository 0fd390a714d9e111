"""Find each task's reference construction by search on the real simulator (docs/tasks.md section 4).

    python benchmarks/reference_search.py [--tasks Launch Slide ...] [--workers 2] [--out docs/reference_constructions.md]

Constructions are screened coordinate-wise (all 19 options of slot 1, then of each further tool
entry with the others fixed at the best so far, then slot 1 again), each by the mean, over
``--screen-goals`` sampled goals, of the best reward a :class:`~phyplan_envs.analysis.oracle.ControlSearch`
finds. The ``--finalists`` best are then scored on ``--goals`` (50) goals with a larger budget; the
best mean is the reference construction, except that the task's current reference keeps its place
unless it is beaten by more than ``TIE`` (several constructions saturate near ``GOOD_ENOUGH``, and
a difference that small is the search's noise, not a better construction). Each finished task is kept as JSON in ``--cache`` (a rerun
skips it) and the Markdown report is rewritten (atomically) after every task.

The search itself is :func:`phyplan_envs.analysis.reference.search_reference`, the one a task that
declares no reference construction is searched with on first use; this script runs it with the
benchmark's settings (its options' defaults, ``BENCHMARK_SETTINGS``) and writes the report.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
from concurrent.futures import ProcessPoolExecutor, as_completed

import phyplan_envs
from phyplan_envs.analysis.reference import (BENCHMARK_SETTINGS, GOOD_ENOUGH, TIE, SearchSettings, choose_reference,
                                             decode_result, encode_result, search_reference)
from phyplan_envs.files import atomic_write


def search_task(name: str, args) -> dict:
    """One task's search, with the settings of the command line, the commit recorded with them."""
    result = search_reference(phyplan_envs.get_task(name)(), settings_from(args),
                              progress=lambda line: print(f"  {line}", flush=True))
    return {**result, "settings": {**result["settings"], "commit": current_commit()}}


def settings_from(args) -> SearchSettings:
    return SearchSettings(**{field.name: getattr(args, field.name) for field in dataclasses.fields(SearchSettings)})


def current_commit() -> str:
    """The commit of the code that ran a search (kept with its settings: a rerun may change the code)."""
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=os.path.dirname(os.path.abspath(__file__)))
    return commit.stdout.strip() or "unknown"


def describe_construction(task, construction) -> str:
    names = [phyplan_envs.tool_variant(o).name for o in construction[:len(task.slots)]]
    names += [f"{c.name}={c.frictions[i]}" for c, i in zip(task.material_choices, construction[len(task.slots):])]
    return " + ".join(names)


def write_report(results: list[dict], path: str) -> None:
    lines = ["# Reference constructions", "",
             "Found by `python benchmarks/reference_search.py`: constructions screened coordinate-wise on a few goals, "
             "the best scored on 50 goals, each by the mean over goals of the best R that "
             f"`phyplan_envs.analysis.oracle.ControlSearch` finds (a goal's search stops at R >= {GOOD_ENOUGH}); the current "
             f"reference stays unless beaten by more than {TIE}. Each task's settings and the commit of the code that "
             "ran it are in its section. The search is `phyplan_envs.analysis.reference.search_reference`, which also "
             "gives a task that declares no reference construction one on first use, with a smaller budget "
             "(`docs/tasks.md` section 10).", "",
             "| task | reference construction | tools | mean best R (final goals) | search time |",
             "|---|---|---|---|---|"]
    for result in results:
        task = phyplan_envs.get_task(result["task"])()
        ref = result["reference"]
        minutes = "not recorded" if result["seconds"] is None else f"{result['seconds'] / 60:.0f} min"
        lines.append(f"| {task.name} | `{ref}` | {describe_construction(task, ref)} | {result['final'][ref]:.3f} | "
                     f"{minutes} |")
    for result in results:
        task = phyplan_envs.get_task(result["task"])()
        settings = result["settings"] or {}
        lines += ["", f"## {task.name}", "",
                  "Settings: " + ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in settings.items() if k != "commit")
                  + f"; code at commit `{settings.get('commit', 'unknown')}`.", "",
                  "| construction | tools | screen | final |", "|---|---|---|---|"]
        for construction, value in sorted(result["screen"].items(), key=lambda kv: -kv[1]):
            final = result["final"].get(construction)
            lines.append(f"| `{construction}` | {describe_construction(task, construction)} | {value:.3f} | "
                         f"{'' if final is None else f'{final:.3f}'} |")
    atomic_write(path, "\n".join(lines) + "\n")


def save_result(result: dict, directory: str) -> None:
    """One task's search result as JSON, written atomically, so an interrupted search keeps it."""
    atomic_write(os.path.join(directory, f"{result['task']}.json"), json.dumps(encode_result(result)))


def load_results(directory: str) -> list[dict]:
    results = []
    for name in phyplan_envs.TASK_NAMES:
        path = os.path.join(directory, f"{name}.json")
        if os.path.exists(path):
            with open(path) as handle:
                raw = decode_result(json.load(handle))
            current = phyplan_envs.get_task(name).reference_construction
            results.append({**raw, "reference": choose_reference(raw["final"], current),
                            "seconds": raw.get("seconds"), "settings": raw.get("settings")})
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="*", default=list(phyplan_envs.TASK_NAMES))
    for field in dataclasses.fields(SearchSettings):  # the benchmark's settings, each an option
        flag, default = f"--{field.name.replace('_', '-')}", getattr(BENCHMARK_SETTINGS, field.name)
        if isinstance(default, bool):
            parser.add_argument(flag, action="store_true", help="see phyplan_envs.analysis.reference.SearchSettings")
        else:
            parser.add_argument(flag, type=int, default=default)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cache", default="results/reference_search",
                        help="finished tasks are kept here (one JSON each) and skipped on a rerun")
    parser.add_argument("--out", default="docs/reference_constructions.md")
    args = parser.parse_args()
    done = {r["task"] for r in load_results(args.cache)}
    todo = [name for name in args.tasks if name not in done]
    with ProcessPoolExecutor(max(1, min(args.workers, len(todo)))) as pool:
        futures = {pool.submit(search_task, name, args): name for name in todo}
        for future in as_completed(futures):
            result = future.result()
            save_result(result, args.cache)
            write_report(load_results(args.cache), args.out)
            print(f"{result['task']}: reference {result['reference']} "
                  f"mean best R {result['final'][result['reference']]:.3f}", flush=True)
    write_report(load_results(args.cache), args.out)


if __name__ == "__main__":
    main()
