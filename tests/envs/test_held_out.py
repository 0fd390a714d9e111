"""Held-out tasks (docs/tasks.md section 11): registered, simulated and tested like the others, but no
agent, CLI default or agent-facing test runs on them until the frozen rerun asks for them."""
import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

import phyplan_envs
from phyplan_agents.eval.cli import HELD_OUT, parse_tasks
from phyplan_agents.leaderboard.cli import apply_preset
from phyplan_agents.leaderboard.presets import PRESET_OPTIONS, PRESETS
from phyplan_envs.task import Task

REPO = Path(__file__).resolve().parents[2]
HELD_OUT_TASKS = ("Cascade", "Causeway", "Spillway")
#: Test folders whose tests run agents, proxies or baselines: none may collect a held-out task.
AGENT_FACING_TESTS = ("tests/agents", "tests/baselines", "tests/eval", "tests/leaderboard")
#: What names the whole registry, held-out tasks included.
WHOLE_REGISTRY = re.compile(r"phyplan_envs\.(TASKS|ENV_IDS)\b|from phyplan_envs(\.tasks)? import .*\bTASKS\b")
#: An argparse default of every registered task.
EVERY_TASK_DEFAULT = re.compile(r"default=(list\()?phyplan_envs\.(TASKS|ENV_IDS)\b")
#: Agent-facing files that name the whole registry for a reason that runs no agent on a held-out task.
WHOLE_REGISTRY_ALLOWED = {
    # Builds the pattern of task names agent code must not contain: held-out names included.
    "tests/agents/test_no_task_names.py",
    # Looks a name up in the registry, after checking it against the open ids.
    "examples/train_sb3.py",
    # Makes an env of each id and plays one mid-range trial of its reference construction: no agent.
    "examples/quickstart.py",
    # Offers every task by name; a held-out one gets the oracle's trial, never PhyPlan's.
    "examples/readme_gifs.py",
    # Looks the --task choice (one of phyplan_envs.TASK_NAMES) up in the registry.
    "examples/record_video.py",
    # Frames the camera of each task's scene (no trial).
    "tests/examples/test_record_video.py",
}


def test_the_held_out_tasks_are_the_flagged_ones_and_all_tasks_leaves_them_out():
    assert Task.held_out is False
    assert phyplan_envs.HELD_OUT_TASKS == phyplan_envs.tasks.HELD_OUT_TASKS == HELD_OUT_TASKS
    for name, task_class in phyplan_envs.TASKS.items():
        assert task_class.held_out == (name in HELD_OUT_TASKS), name
    assert phyplan_envs.TASK_NAMES == tuple(name for name in phyplan_envs.TASKS if name not in HELD_OUT_TASKS)
    # Registered like the others: an env id each, made by name.
    assert {phyplan_envs.ENV_ID_OF[name] for name in HELD_OUT_TASKS} <= set(phyplan_envs.ENV_IDS)


def test_all_leaves_them_out_and_held_out_or_their_names_select_them():
    every = parse_tasks(["all"])
    assert every == ["Bounce", "Launch", "Slide", "Bridge", "Ricochet"]
    assert parse_tasks([HELD_OUT]) == list(HELD_OUT_TASKS)
    assert parse_tasks(["ALL", "Held-Out"]) == [*every, *HELD_OUT_TASKS]
    assert parse_tasks(["causeway", "phyplan/Cascade-v0"]) == ["Causeway", "Cascade"]


def preset_tasks(name: str) -> list[str]:
    """The tasks ``phyplan-leaderboard --preset name`` runs when ``--task`` is not given."""
    args = argparse.Namespace(preset=name, setting=None, **{option: None for option in PRESET_OPTIONS})
    preset, _ = apply_preset(args)
    assert "tasks" not in preset.overridden
    return parse_tasks(args.tasks)


def test_the_quick_preset_leaves_them_out_and_the_paper_preset_runs_them():
    assert set(PRESETS) == {"quick", "paper"}  # a new preset must be checked here
    assert not set(preset_tasks("quick")) & set(HELD_OUT_TASKS)
    assert preset_tasks("paper") == [*parse_tasks(["all"]), *HELD_OUT_TASKS]
    assert PRESETS["paper"].record()["tasks"] == ["all", HELD_OUT]


def test_the_cli_and_example_defaults_leave_them_out():
    # phyplan-eval has no default task list; the leaderboard's is its preset's (above).
    result = subprocess.run([sys.executable, "-m", "phyplan_agents.eval.evaluate", "--agents", "random"],
                            capture_output=True, text=True, cwd=REPO, env={**os.environ, "MUJOCO_GL": "egl"})
    assert result.returncode == 2 and "--task" in result.stderr
    for path in sorted((REPO / "examples").rglob("*.py")):
        for line in path.read_text().splitlines():
            if EVERY_TASK_DEFAULT.search(line):
                raise AssertionError(f"{path.relative_to(REPO)}: a default over every task, held-out ones "
                                     f"included: {line.strip()}")


def test_no_agent_facing_test_or_example_names_the_whole_registry_without_a_reason():
    files = [path for folder in (*AGENT_FACING_TESTS, "tests/examples", "examples")
             for path in sorted((REPO / folder).rglob("*.py"))]
    offending = [str(path.relative_to(REPO)) for path in files if WHOLE_REGISTRY.search(path.read_text())
                 and str(path.relative_to(REPO)) not in WHOLE_REGISTRY_ALLOWED]
    assert not offending, ("these iterate over every registered task, held-out ones included: use "
                           f"phyplan_envs.TASK_NAMES, or say why in WHOLE_REGISTRY_ALLOWED: {offending}")
    for allowed in WHOLE_REGISTRY_ALLOWED:
        assert WHOLE_REGISTRY.search((REPO / allowed).read_text()), f"{allowed} no longer needs its exception"


def test_no_agent_facing_test_is_collected_for_a_held_out_task():
    result = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                             *AGENT_FACING_TESTS], capture_output=True, text=True, cwd=REPO,
                            env={**os.environ, "MUJOCO_GL": "egl"})
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    ids = [line for line in result.stdout.splitlines() if "::" in line]
    assert len(ids) > 100  # the folders were collected
    words = [name.lower() for name in HELD_OUT_TASKS]
    assert not [node for node in ids if any(word in node.lower() for word in words)]
