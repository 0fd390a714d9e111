"""Each task's documentation page matches the env: tools, observation keys and shapes, arguments,
info keys, the success rule and the episode end.

The tables come from ``phyplan_envs.docs_tables``; these tests tie them to the catalog, the real
spaces, the constructor's signature and the info dicts, so a change to the env that is not
documented fails.
"""
from __future__ import annotations

import ast
import inspect
import pydoc
import re

import gymnasium as gym
import numpy as np
import pytest

import phyplan_envs
from phyplan_envs import docs_tables
from phyplan_envs.catalog import TOOL_CATALOG, ToolKind
from phyplan_envs.env import PhyPlanEnv
from phyplan_envs.task import Task
from tests.support.actions import reference_action

TASK_NAMES = list(phyplan_envs.TASKS)


def section(doc: str, title: str, level: int = 2) -> str:
    """The text of the ``## title`` heading (``###`` at level 3) up to the next heading of that level or above."""
    hashes = "#" * level
    match = re.search(rf"^\s*{hashes} {re.escape(title)}\n(.*?)(?=^\s*#{{2,{level}}} |\Z)", doc,
                      re.MULTILINE | re.DOTALL)
    assert match, f"no '{hashes} {title}' section"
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
    assert env.spec.max_episode_steps == env.unwrapped.max_trials == 5
    doc = phyplan_envs.TASKS["Launch"].__doc__
    assert 'gym.make("phyplan_envs:phyplan/Launch-v0"' in doc and "--gym-packages phyplan_envs" in doc
    assert "``env.spec.max_episode_steps`` is ``max_trials``" in section(doc, "Truncation", level=3)
    env.close()


def test_tool_table_lists_every_catalog_option_with_its_parameters(made):
    name, _ = made
    rows = table_rows(section(phyplan_envs.TASKS[name].__doc__, "Tools"))
    assert [int(row[0].strip("`")) for row in rows] == [variant.option for variant in TOOL_CATALOG]
    for (_, kind, tool, restitution, bob_mass, friction), variant in zip(rows, TOOL_CATALOG):
        assert (kind, tool) == (variant.kind.value, variant.name)
        if variant.kind is ToolKind.EMPTY:
            assert (restitution, bob_mass, friction) == ("-", "-", "-")
            continue
        assert (float(restitution), float(friction)) == (variant.material.restitution, variant.material.friction)
        assert bob_mass == "-" if variant.bob_mass is None else float(bob_mass) == variant.bob_mass


def test_action_section_states_clipping_and_the_errors(made):
    name, _ = made
    text = section(phyplan_envs.TASKS[name].__doc__, "Action Space")
    for phrase in ('clipped to them', 'info["clipped"]', "ValueError", '``"tools"`` and ``"controls"``',
                   "wrong shape", "not an\n    integer", "NaN or inf", 'info["invalid"]'):
        assert phrase in text, phrase


def test_goal_section_states_the_success_rule(made):
    name, _ = made
    task = phyplan_envs.TASKS[name]
    half = task.goal.half_size
    assert f"|p_x - g_x| <= {half:g} m and |p_y - g_y| <= {half:g} m" in section(task.__doc__, "Goal")


@pytest.mark.parametrize("offset, success", [(0.99, True), (1.01, False)])
def test_the_success_rule_is_the_envs(offset, success):
    # Slide's goal is a flat marker, so moving it leaves the outcome unchanged: only the rule decides.
    env = PhyPlanEnv("Slide")
    env.reset(options={"goal": (3.0, 3.0)})
    outcome = env.step(reference_action(env))[4]["outcome"]
    half = env.task.goal.half_size
    for direction in ((1, 0), (0, -1), (1, 1)):
        env.reset(options={"goal": outcome + offset * half * np.array(direction)})
        assert env.step(reference_action(env))[4]["success"] is success, direction


def test_episode_end_has_termination_and_truncation_sections(made):
    name, _ = made
    episode_end = section(phyplan_envs.TASKS[name].__doc__, "Episode End")
    termination = section(episode_end, "Termination", level=3)
    truncation = section(episode_end, "Truncation", level=3)
    assert "``terminated``" in termination and "terminate_on_success=False" in termination
    assert "``truncated``" in truncation and "``max_trials``" in truncation


def test_help_ends_with_the_page_not_truncated_attributes(made):
    name, _ = made
    cls = phyplan_envs.TASKS[name]
    page, listing = pydoc.render_doc(cls, renderer=pydoc.plaintext).split("Method resolution order:")
    assert page.rstrip(" |\n").endswith(cls.__doc__.rstrip().splitlines()[-1].strip())
    assert "..." not in listing  # pydoc's mark of a repr cut short
    for attribute in Task.__annotations__:
        assert f"{attribute} = " not in listing, attribute
        # Hidden from help only: the data is still there, on the class and on an instance.
        assert getattr(cls, attribute) == getattr(cls(), attribute) and attribute in dir(cls())


def test_a_cell_with_a_bar_is_refused():
    with pytest.raises(ValueError, match="splits the row"):
        docs_tables._table(("a",), [("x | y",)])
