"""Each task's documentation page matches the env: observation keys and shapes, arguments, info keys.

The tables come from ``phyplan_envs.docs_tables``; these tests tie them to the real spaces, the
constructor's signature and the info dicts, so a change to the env that is not documented fails.
"""
from __future__ import annotations

import ast
import inspect
import re

import gymnasium as gym
import numpy as np
import pytest

import phyplan_envs
from phyplan_envs import docs_tables
from phyplan_envs.env import PhyPlanEnv

TASK_NAMES = list(phyplan_envs.TASKS)


def section(doc: str, title: str) -> str:
    """The text of ``## title`` up to the next ``##`` heading."""
    match = re.search(rf"^\s*## {re.escape(title)}\n(.*?)(?=^\s*## |\Z)", doc, re.MULTILINE | re.DOTALL)
    assert match, f"no '## {title}' section"
    return match.group(1)


def table_rows(text: str) -> list[list[str]]:
    """The cells of every data row (first cell a ``name``) of the Markdown tables in ``text``."""
    rows = [line.strip() for line in text.splitlines() if line.strip().startswith("| ``")]
    return [[cell.strip() for cell in row.strip("|").split("|")] for row in rows]


def bound(text: str, max_trials: int) -> float:
    return float(max_trials) if text == "max_trials" else float(text)


@pytest.fixture(scope="module", params=TASK_NAMES)
def made(request):
    env = gym.make(phyplan_envs.ENV_ID_OF[request.param])
    yield request.param, env
    env.close()


def test_observation_table_lists_exactly_the_observation_space(made):
    name, env = made
    rows = table_rows(section(phyplan_envs.TASKS[name].__doc__, "Observation Space"))
    documented = {row[0].strip("`"): row for row in rows}
    space = env.observation_space.spaces
    assert sorted(documented) == sorted(space)
    for key, (_, shape, _unit, low, high, _description) in documented.items():
        box = space[key]
        assert shape == str(box.shape), key
        assert box.dtype == np.float32, key
        assert np.all(box.low == bound(low, env.unwrapped.max_trials)), key
        assert np.all(box.high == bound(high, env.unwrapped.max_trials)), key


def test_arguments_table_matches_the_constructor(made):
    name, env = made
    rows = table_rows(section(phyplan_envs.TASKS[name].__doc__, "Arguments"))
    documented = {row[0].strip("`"): row[2] for row in rows}
    parameters = dict(inspect.signature(PhyPlanEnv.__init__).parameters)
    parameters.pop("self")
    assert sorted(documented) == sorted(parameters)
    assert ast.literal_eval(documented.pop("task")) == env.spec.kwargs["task"]
    for parameter, default in documented.items():
        assert ast.literal_eval(default) == parameters[parameter].default, parameter


def test_info_table_lists_every_reset_and_step_key(made):
    name, env = made
    rows = table_rows(section(phyplan_envs.TASKS[name].__doc__, "Info"))
    documented = {"reset": set(), "step": set()}
    for key, returned_by, *_ in rows:
        documented[returned_by].add(key.strip("`"))
    _, reset_info = env.reset(seed=0)
    task = env.unwrapped.task
    action = {"tools": np.array(task.reference_construction),
              "controls": np.array([0.5 * (c.low + c.high) for c in task.controls])}
    *_, step_info = env.step(action)
    assert documented["reset"] == set(reset_info)
    only_when_recording = {"frames"}
    assert documented["step"] == set(step_info) | only_when_recording


def test_documented_make_form_and_episode_limit():
    env = gym.make("phyplan_envs:phyplan/Launch-v0")
    assert env.spec.max_episode_steps is None
    assert 'gym.make("phyplan_envs:phyplan/Launch-v0"' in phyplan_envs.TASKS["Launch"].__doc__
    env.close()


def test_a_cell_with_a_bar_is_refused():
    with pytest.raises(ValueError, match="splits the row"):
        docs_tables._table(("a",), [("x | y",)])
