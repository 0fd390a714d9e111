"""Time the README's main job, ``phyplan-leaderboard`` (the quick preset), from empty caches.

Runs ``python -m phyplan_agents.leaderboard`` in a subprocess with a fresh temporary results folder
and an empty cache folder (``PHYPLAN_CACHE_DIR``, which holds the trained models of DQN, PPO and
MBPO, so every fit trains; the PINN weights are the ones shipped in the package), then prints the
total wall time, each agent's seconds from the result files (the sum of its units' recorded run
times, and their CPU time where the files record it), and the machine's usable cores and load
average at the start and the end::

    python benchmarks/main_job.py                          # the main job as the README runs it
    python benchmarks/main_job.py --workers 1              # one unit at a time
    python benchmarks/main_job.py -- --agents random --contexts 1   # a tiny variant (options after --)

Options after ``--`` go to ``phyplan-leaderboard`` as they are. The leaderboard's own output goes
to this script's stdout as it runs (in a log: one line per finished unit).
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

from phyplan_agents.eval import results
from phyplan_agents.eval.executors import usable_cores
from phyplan_envs.files import CACHE_DIR_VARIABLE

#: Variables that would point the run at a filled cache, or switch the model cache off.
CACHE_VARIABLES = (CACHE_DIR_VARIABLE, "PHYPLAN_MODEL_CACHE")


def load_average() -> str:
    return " ".join(f"{value:.2f}" for value in os.getloadavg()) if hasattr(os, "getloadavg") else "unknown"


def per_agent_seconds(root: Path) -> dict[str, tuple[float, float | None]]:
    """Each agent's (wall seconds, CPU seconds) summed over its result files under ``root`` (CPU None
    when a file records none)."""
    totals: dict[str, list] = defaultdict(lambda: [0.0, 0.0])
    for path in sorted(root.glob("**/seed*.json")):
        data = results.read_json(path)
        total = totals[data["header"]["agent"]]
        total[0] += results.unit_wall_s(data) or 0.0
        cpu_s = results.unit_cpu_s(data)
        total[1] = None if cpu_s is None or total[1] is None else total[1] + cpu_s
    return {agent: (wall_s, cpu_s) for agent, (wall_s, cpu_s) in totals.items()}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument("--workers", type=int, default=None,
                        help="phyplan-leaderboard's --workers (default: its own, the usable cores)")
    parser.add_argument("--keep", action="store_true", help="keep the temporary results folder (its path is printed)")
    parser.add_argument("leaderboard_options", nargs="*", metavar="-- OPTION",
                        help="more options for phyplan-leaderboard")
    args = parser.parse_args(argv)
    folder = Path(tempfile.mkdtemp(prefix="phyplan-main-job-"))
    results_root, cache = folder / "results", folder / "cache"
    environment = {key: value for key, value in os.environ.items() if key not in CACHE_VARIABLES}
    environment[CACHE_DIR_VARIABLE] = str(cache)
    command = [sys.executable, "-m", "phyplan_agents.leaderboard", "--results", str(results_root),
               *([] if args.workers is None else ["--workers", str(args.workers)]), *args.leaderboard_options]
    print(f"main job: {' '.join(command)}", flush=True)
    print(f"usable cores {usable_cores()}; load average at the start {load_average()}", flush=True)
    start = time.perf_counter()
    status = subprocess.run(command, env=environment).returncode
    wall_s = time.perf_counter() - start
    print(f"load average at the end {load_average()}")
    print(f"main job: {wall_s:.0f} s ({wall_s / 60:.1f} min) wall, exit status {status}")
    for agent, (agent_wall_s, agent_cpu_s) in sorted(per_agent_seconds(results_root).items()):
        cpu = "no CPU time recorded" if agent_cpu_s is None else f"{agent_cpu_s:.0f} s CPU"
        print(f"  {agent}: {agent_wall_s:.0f} s of its units' wall time (summed: parallel units overlap), {cpu}")
    if args.keep:
        print(f"results kept in {results_root}")
    else:
        shutil.rmtree(folder, ignore_errors=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
