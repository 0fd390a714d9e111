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
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np

import phyplan_envs
from phyplan_envs.analysis.oracle import ControlSearch
from phyplan_envs.files import atomic_write


GOOD_ENOUGH = 0.98  # a goal's search stops once it reaches this reward: it cannot rank constructions further
TIE = 0.005  # mean best R differences below this do not replace the current reference


def choose_reference(final: dict[tuple[int, ...], float], current: tuple[int, ...]) -> tuple[int, ...]:
    """The finalist with the best mean, unless the current reference is within ``TIE`` of it."""
    best = max(final, key=final.get)
    return current if current in final and final[current] >= final[best] - TIE else best


def score(name: str, construction: tuple[int, ...], goals: int, pool: int, budget: int, seed: int) -> float:
    """Mean over sampled goals of the best reward found for ``construction`` (0 if impossible)."""
    task = phyplan_envs.TASKS[name]()
    env = phyplan_envs.PhyPlanEnv(task)
    if env.description.constructions.duplicate(construction) is not None:
        return 0.0
    rng = np.random.default_rng(seed)
    search = ControlSearch(env, construction, pool_size=pool, seed=seed)
    return float(np.mean([search.best_for_goal(task.sample_goal(rng), budget=budget, target=GOOD_ENOUGH)[0] for _ in range(goals)]))


def search_task(name: str, args) -> dict:
    started = time.time()
    task = phyplan_envs.TASKS[name]()
    nvec = phyplan_envs.PhyPlanEnv(task).description.constructions.option_counts
    best = list(task.reference_construction)
    scores: dict[tuple[int, ...], float] = {}
    # Coordinate-wise screening: slot 1, each further entry, slot 1 again.
    for entry in list(range(len(nvec))) + ([0] if len(nvec) > 1 else []):
        for option in range(nvec[entry]):
            candidate = list(best)
            candidate[entry] = option
            key = tuple(candidate)
            if key not in scores:
                scores[key] = score(name, key, args.screen_goals, args.pool, args.screen_budget, args.seed)
        best = list(max((k for k in scores if all(k[i] == best[i] for i in range(len(nvec)) if i != entry)),
                        key=scores.get))
        print(f"  {name}: entry {entry} -> {tuple(best)} (screen {scores[tuple(best)]:.3f})", flush=True)
    finalists = sorted(scores, key=scores.get, reverse=True)[:args.finalists]
    finalists += [task.reference_construction] if task.reference_construction not in finalists else []
    final = {c: score(name, c, args.goals, args.pool, args.final_budget, args.seed + 1) for c in finalists}
    return {"task": name, "reference": choose_reference(final, task.reference_construction), "final": final,
            "screen": scores, "seconds": time.time() - started, "settings": settings_of(args)}


def settings_of(args) -> dict:
    """The search settings a task's result was found with (kept with it: a rerun may change them)."""
    settings = {name: getattr(args, name) for name in ("screen_goals", "pool", "screen_budget", "finalists", "goals",
                                                       "final_budget", "seed")}
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=os.path.dirname(os.path.abspath(__file__)))
    return {**settings, "commit": commit.stdout.strip() or "unknown"}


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
             "ran it are in its section.", "",
             "| task | reference construction | tools | mean best R (final goals) | search time |",
             "|---|---|---|---|---|"]
    for result in results:
        task = phyplan_envs.TASKS[result["task"]]()
        ref = result["reference"]
        minutes = "not recorded" if result["seconds"] is None else f"{result['seconds'] / 60:.0f} min"
        lines.append(f"| {task.name} | `{ref}` | {describe_construction(task, ref)} | {result['final'][ref]:.3f} | "
                     f"{minutes} |")
    for result in results:
        task = phyplan_envs.TASKS[result["task"]]()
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
    encoded = {"task": result["task"], "reference": list(result["reference"]),
               "final": [[list(k), v] for k, v in result["final"].items()],
               "screen": [[list(k), v] for k, v in result["screen"].items()], "seconds": result["seconds"],
               "settings": result["settings"]}
    atomic_write(os.path.join(directory, f"{result['task']}.json"), json.dumps(encoded))


def load_results(directory: str) -> list[dict]:
    results = []
    for name in phyplan_envs.TASK_NAMES:
        path = os.path.join(directory, f"{name}.json")
        if os.path.exists(path):
            with open(path) as handle:
                raw = json.load(handle)
            final = {tuple(k): v for k, v in raw["final"]}
            current = tuple(phyplan_envs.TASKS[name].reference_construction)
            results.append({"task": raw["task"], "reference": choose_reference(final, current), "final": final,
                            "screen": {tuple(k): v for k, v in raw["screen"]}, "seconds": raw.get("seconds"),
                            "settings": raw.get("settings")})
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="*", default=list(phyplan_envs.TASK_NAMES))
    parser.add_argument("--screen-goals", type=int, default=6)
    parser.add_argument("--pool", type=int, default=128)
    parser.add_argument("--screen-budget", type=int, default=16)
    parser.add_argument("--finalists", type=int, default=3)
    parser.add_argument("--goals", type=int, default=50)
    parser.add_argument("--final-budget", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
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
