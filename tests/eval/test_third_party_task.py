"""A task in a package of its own (docs/tasks.md, "Adding a task from another package"), installed
with pip, is an env id, a --task of both CLIs and a leaderboard column; a control-only baseline plays
the reference construction the oracle search found for it."""
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "tests" / "support" / "third_party_task"
DOCS = REPO / "docs" / "tasks.md"
SECTION = "## 10. Adding a task from another package"
#: The test's search budget: seconds, not the on-demand search's minute (its choice is still a pendulum).
SMALL_SEARCH = "SearchSettings(screen_goals=1, pool=4, screen_budget=2, finalists=1, goals=2, final_budget=4, " \
               "striker_pendulums_only=True)"
PENDULUMS = range(7, 13)


def test_the_docs_show_the_package_verbatim():
    section = DOCS.read_text(encoding="utf-8").partition(SECTION)[2]
    shown = dict(re.findall(r"^`([\w.]+)`:\n\n```\w+\n(.*?)^```$", section, flags=re.M | re.S))
    assert shown == {path.name: path.read_text(encoding="utf-8") for path in sorted(PACKAGE.iterdir())}


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict[str, str]:
    """The example package installed by pip into a folder of its own; the environment of a process
    that sees it (and a cache folder of its own)."""
    root = tmp_path_factory.mktemp("third_party_task")
    shutil.copytree(PACKAGE, root / "source")  # pip builds in the source folder: not in the repository
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                           "--no-index", "--target", str(root / "site"), str(root / "source")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(root / "site")]),
                PHYPLAN_CACHE_DIR=str(root / "cache"), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))


def run(environment: dict[str, str], *command: str, timeout: int = 300) -> subprocess.CompletedProcess:
    done = subprocess.run([sys.executable, *command], env=environment, capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)
    assert done.returncode == 0, done.stdout + done.stderr
    return done


SEARCH = f"""
import json, gymnasium as gym, phyplan_envs
from phyplan_envs.analysis.reference import SearchSettings, cache_path, searched_reference
task = phyplan_envs.get_task("Ledge")()
searched = searched_reference(task, {SMALL_SEARCH})
made = gym.make("phyplan/Ledge-v0").unwrapped.description.reference_construction
print(json.dumps({{"searched": searched, "made": made, "cache": str(cache_path(task))}}))
"""


@pytest.fixture(scope="module")
def reference(installed) -> tuple[int, ...]:
    """The task declares no reference construction: the oracle search finds one (a small budget here)
    and caches it, and the env made by id reads it back without searching again."""
    done = run(installed, "-c", SEARCH)
    found = json.loads(done.stdout)
    assert found["made"] == found["searched"]
    assert done.stderr.count("searching one on the simulator") == 1  # once: the env read the cache
    assert "reference search: Ledge: reference" in done.stderr  # the progress lines
    cached = json.loads(Path(found["cache"]).read_text())
    assert cached["settings"]["pool"] == 4 and cached["reference"] == found["made"]
    construction = tuple(found["made"])
    assert len(construction) == 1 and construction[0] in PENDULUMS  # only a pendulum strikes from a striker slot
    return construction


def test_a_control_only_and_a_tool_choosing_baseline_run_on_it_and_are_tabulated(installed, reference, tmp_path):
    common = ["--task", "ledge", "--split", "dev", "--contexts", "2", "--results", str(tmp_path), "--no-progress",
              "--workers", "1"]
    done = run(installed, "-m", "phyplan_agents.eval.evaluate", "--agent", "random", "random-tools", *common)
    assert "searching" not in done.stderr  # the cached reference
    for agent in ("random", "random-tools"):
        result = json.loads((tmp_path / "realistic" / "dev" / agent / "Ledge" / "seed0.json").read_text())
        assert result["header"]["env_id"] == "phyplan/Ledge-v0" and result["header"]["task"] == "Ledge"
        assert [context["status"] for context in result["contexts"]] == ["ok", "ok"]
        tools = {tuple(trial["tools"]) for context in result["contexts"] for trial in context["trials"]}
        assert len(tools) >= 1 and (tools == {reference} if agent == "random" else True)
    collected = run(installed, "-m", "phyplan_agents.leaderboard", "--collect", "--tasks", "all", "--split", "dev",
                    "--contexts", "2", "--results", str(tmp_path), "--out", str(tmp_path / "board"))
    header = next(line for line in (tmp_path / "board" / "leaderboard.md").read_text().splitlines()
                  if line.startswith("| agent | tools |"))
    assert header.split(" | ")[2:8] == ["Bounce", "Launch", "Slide", "Bridge", "Ricochet", "Ledge"], collected.stdout


def test_a_learning_baseline_trains_on_the_searched_reference(installed, reference, tmp_path):
    run(installed, "-m", "phyplan_agents.eval.evaluate", "--agent", "dqn", "--task", "Ledge", "--split", "dev",
        "--contexts", "1", "--trials", "1", "--fit-budget", "8", "--results", str(tmp_path), "--no-progress",
        "--workers", "1", "--setting", "ideal")
    result = json.loads((tmp_path / "dev" / "dqn" / "Ledge" / "seed0.json").read_text())
    assert result["contexts"][0]["status"] == "ok" and result["fits"]
    assert tuple(result["contexts"][0]["trials"][0]["tools"]) == reference


def test_phyplan_plans_on_it(installed, reference, tmp_path):
    run(installed, "-m", "phyplan_agents.eval.evaluate", "--agent", "phyplan", "--task", "Ledge", "--split", "dev",
        "--contexts", "1", "--trials", "2", "--results", str(tmp_path), "--no-progress", "--workers", "1")
    result = json.loads((tmp_path / "realistic" / "dev" / "phyplan" / "Ledge" / "seed0.json").read_text())
    assert [(context["status"], context["error"]) for context in result["contexts"]] == [("ok", None)]
    assert len(result["contexts"][0]["trials"]) == 2
