"""The realistic reset's speed in this checkout against another checkout of phyplan, side by side.

    MUJOCO_GL=egl python benchmarks/reset_speed.py --against /path/to/other/phyplan
    MUJOCO_GL=egl python benchmarks/reset_speed.py --against ../phyplan-main --tasks Launch Bridge --rounds 4

Each round runs one subprocess per checkout in turn (``PYTHONPATH`` set to the checkout, so its
``phyplan_envs`` is the one imported), each making a realistic env of every task, resetting it once
(the renderer is made then) and timing ``--resets`` more resets on seeds 1, 2, ...; the checkouts
alternate so that the machine's load falls on both alike. Printed per checkout: the median over the
rounds of each task's first reset and of its median reset, and the ratio (the other's / this one's).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import phyplan_envs

#: Run in the subprocess: prints {"task": [first reset s, median reset s]} as JSON.
CHILD = """
import json, sys, time
import gymnasium as gym
import numpy as np
import phyplan_envs
tasks, resets = sys.argv[1].split(","), int(sys.argv[2])
out = {}
for task in tasks:
    env = gym.make(phyplan_envs.ENV_ID_OF[task], setting="realistic")
    start = time.perf_counter()
    env.reset(seed=0)
    first = time.perf_counter() - start
    times = []
    for seed in range(1, resets + 1):
        start = time.perf_counter()
        env.reset(seed=seed)
        times.append(time.perf_counter() - start)
    env.close()
    out[task] = [first, float(np.median(times))]
print(json.dumps(out))
"""


def time_checkout(checkout: Path, tasks: list[str], resets: int) -> dict[str, list[float]]:
    environment = {**os.environ, "PYTHONPATH": str(checkout), "OMP_NUM_THREADS": "1"}
    reply = subprocess.run([sys.executable, "-c", CHILD, ",".join(tasks), str(resets)], env=environment,
                           cwd=checkout, capture_output=True, text=True, check=True)
    return json.loads(reply.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--against", type=Path, required=True, help="the other checkout's root folder")
    parser.add_argument("--tasks", nargs="+", default=["Launch"], choices=phyplan_envs.TASK_NAMES)
    parser.add_argument("--resets", type=int, default=10)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    here = Path(__file__).resolve().parents[1]
    if not (args.against / "phyplan_envs" / "__init__.py").is_file():
        parser.error(f"--against {args.against} is not a phyplan checkout (no phyplan_envs/__init__.py in it)")
    if args.resets < 1 or args.rounds < 1:
        parser.error(f"--resets and --rounds must be >= 1, got {args.resets} and {args.rounds}")
    runs: dict[str, list[dict[str, list[float]]]] = {"this": [], "other": []}
    for _ in range(args.rounds):
        runs["this"].append(time_checkout(here, args.tasks, args.resets))
        runs["other"].append(time_checkout(args.against.resolve(), args.tasks, args.resets))
    print(f"this checkout {here}; the other {args.against.resolve()}; load average {os.getloadavg()[0]:.1f}")
    print("| task | first reset: other / this (s) | reset: other / this (ms) | x faster |\n|---|---|---|---|")
    for task in args.tasks:
        first = {name: float(np.median([run[task][0] for run in rounds])) for name, rounds in runs.items()}
        reset = {name: float(np.median([run[task][1] for run in rounds])) for name, rounds in runs.items()}
        print(f"| {task} | {first['other']:.2f} / {first['this']:.2f} | {1e3 * reset['other']:.0f} / "
              f"{1e3 * reset['this']:.0f} | {reset['other'] / reset['this']:.2f} |")


if __name__ == "__main__":
    main()
