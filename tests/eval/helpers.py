"""Helpers of the CLI tests, shared with the reports' tests (``tests/leaderboard``)."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from phyplan_agents import UnitSpec

REPO = Path(__file__).resolve().parents[2]
RANDOM = "baselines.random_agent:RandomAgent"
#: ``phyplan-eval`` options of a one-context, one-trial unit of the random agent.
TINY = ["--agent", "random", "--task", "Launch", "--contexts", "1", "--trials", "1", "--setting", "ideal"]


def random_unit(root, **options) -> UnitSpec:
    """A one-context, one-trial unit of the random agent under ``root`` (``options`` override)."""
    return UnitSpec(**{"agent": "random", "entry_point": RANDOM, "task": "Launch", "contexts": 1, "trials": 1,
                       "results_root": str(root), **options})


def truncate(path: Path) -> None:
    """Cut the file at ``path`` short, as a full disk or an interrupted copy would."""
    path.write_text(path.read_text()[:40])


def run_cli(module: str, *args: str, blocked: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    """``python -m <module> args`` with the packages ``blocked`` made unimportable."""
    code = textwrap.dedent(f"""
        import runpy, sys

        class Blocker:  # as if these packages were not installed
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in {blocked!r}:
                    raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)

        sys.meta_path.insert(0, Blocker())
        sys.argv = ["{module}", *{list(args)!r}]
        runpy.run_module("{module}", run_name="__main__")
    """)
    return subprocess.run([sys.executable, "-c", code], env=dict(os.environ, PYTHONPATH=str(REPO)),
                          capture_output=True, text=True, timeout=300)
