"""Reading the model's replies: the last JSON object, exact control names, bounds, constructions."""
import functools
import math

import gymnasium as gym
import numpy as np
import pytest

import phyplan_envs
from baselines.llm.prompt import task_prompt
from baselines.llm.replies import ReplyError, last_json_object, parse_construction, parse_controls
from phyplan_agents import ConstructionControls, TaskDescription


@functools.cache
def first_context(task: str) -> tuple[TaskDescription, dict]:
    """A task's description and first observation (building an env takes most of a second: once per task)."""
    env = gym.make(phyplan_envs.ENV_ID_OF[task])
    obs, _ = env.reset(seed=3)
    env.close()
    return env.unwrapped.description, obs


def description(task: str) -> TaskDescription:
    return first_context(task)[0]


@pytest.fixture(scope="module")
def launch():
    return description("Launch")


@pytest.mark.parametrize("text, expected", [
    ('{"a": 1}', {"a": 1}),
    ('I aim left of the goal, so: {"a": 1.5, "b": -2}', {"a": 1.5, "b": -2}),
    ('First guess {"a": 1}; no, better {"a": 2}.', {"a": 2}),  # the last object wins
    ('```json\n{"tools": {"slot1": 12}, "controls": {"a": 0.1}}\n```',
     {"tools": {"slot1": 12}, "controls": {"a": 0.1}}),
    ('<think>maybe {"a": 9}</think>{"a": 3}', {"a": 3}),
    ('a {broken one, then {"a": 4}', {"a": 4}),
])
def test_last_json_object(text, expected):
    assert last_json_object(text) == expected


@pytest.mark.parametrize("text, message", [("", "empty"), ("   ", "empty"), ("about 0.5 rad", "no JSON object"),
                                           ("[1, 2]", "no JSON object"), ("<think>{\"a\": 1}</think>", "empty")])
def test_no_json_object(text, message):
    with pytest.raises(ReplyError, match=message):
        last_json_object(text)


def test_controls_in_name_order(launch):
    controls = ConstructionControls(launch)
    values = parse_controls({"slot1_pendulum_release": 1.0, "slot1_pendulum_plane": -0.5}, controls)
    np.testing.assert_array_equal(values, [-0.5, 1.0])


def test_rounded_bounds_are_clipped_not_rejected(launch):
    # A model writing pi/2 as 1.5708 is 3.7e-6 over the bound: that is rounding, not a miss of the range.
    values = parse_controls({"slot1_pendulum_plane": -1.5708, "slot1_pendulum_release": 1.5708},
                            ConstructionControls(launch))
    np.testing.assert_array_equal(values, [-math.pi / 2, math.pi / 2])


@pytest.mark.parametrize("reply, message", [
    ({"slot1_pendulum_plane": -0.5}, "missing slot1_pendulum_release"),
    ({"slot1_pendulum_plane": -0.5, "slot1_pendulum_release": 1.0, "speed": 2}, "unexpected speed"),
    ({"slot1_pendulum_plane": "-0.5", "slot1_pendulum_release": 1.0},
     'slot1_pendulum_plane must be a finite number, got "-0.5"'),
    ({"slot1_pendulum_plane": True, "slot1_pendulum_release": 1.0}, "must be a finite number"),
    ({"slot1_pendulum_plane": float("nan"), "slot1_pendulum_release": 1.0}, "must be a finite number"),
    ({"slot1_pendulum_plane": -0.5, "slot1_pendulum_release": 2.0},
     r"slot1_pendulum_release = 2 is outside its bounds \[0.2618, 1.5708\]"),
    ({"slot1_pendulum_plane": 0.01, "slot1_pendulum_release": 1.0}, "outside its bounds"),
    ([1.0, 2.0], "must be a JSON object"),
])
def test_bad_controls_say_what_is_wrong(launch, reply, message):
    with pytest.raises(ReplyError, match=message):
        parse_controls(reply, ConstructionControls(launch))


def test_construction_with_materials():
    slide = description("Slide")
    assert parse_construction({"tools": {"slot1": 7}, "materials": {"table_friction": 0.5}}, slide) == (7, 3)


@pytest.mark.parametrize("task, reply, message", [
    ("Ricochet", {"tools": {"slot1": 12, "slot2": 12}}, "tool 12 is used in two slots"),
    ("Ricochet", {"tools": {"slot1": 12}}, "exactly the slots slot1, slot2"),
    ("Ricochet", {"tools": {"slot1": 19, "slot2": 6}}, "integer option 0..18"),
    ("Ricochet", {"tools": {"slot1": 7.0, "slot2": 6}}, "integer option"),
    ("Ricochet", {"tools": {"slot1": 7, "slot2": 6}, "materials": {"table_friction": 0.2}}, "no material choices"),
    ("Slide", {"tools": {"slot1": 7}, "materials": {"table_friction": 0.45}}, "table_friction must be one of 0.2, 0.3"),
    ("Slide", {"tools": {"slot1": 7}}, "exactly table_friction"),
    ("Launch", {"controls": {}}, '"tools" must be an object'),
])
def test_bad_constructions_say_what_is_wrong(task, reply, message):
    with pytest.raises(ReplyError, match=message):
        parse_construction(reply, description(task))


def test_empty_slots_may_repeat():
    assert parse_construction({"tools": {"slot1": 0, "slot2": 0}}, description("Bridge")) == (0, 0)


@pytest.mark.parametrize("task", phyplan_envs.TASK_NAMES)
@pytest.mark.parametrize("choose_tools", [False, True])
def test_prompt_states_goal_start_controls_and_format(task, choose_tools):
    described, obs = first_context(task)
    prompt = task_prompt(described, obs, trials=5, choose_tools=choose_tools)
    goal, start = obs["goal"], obs["object_start"]
    assert f"centred at ({goal[0]:.3f}, {goal[1]:.3f})" in prompt
    assert f"({start[0]:.3f}, {start[1]:.3f}, {start[2]:.3f})" in prompt
    assert "You have 5 trials" in prompt and "WRONG HALF" in prompt and "FELL SHORT / OVERSHOT" in prompt
    used = [described.controls[i] for i in ConstructionControls(described).indices]
    shown = described.controls if choose_tools else used
    for control in shown:
        assert f"- {control.name} ({control.unit}, from {control.low:.4f} to {control.high:.4f}): " in prompt
    if choose_tools:
        assert '"tools": {' in prompt and "tools 7-12: a pendulum" in prompt
    else:
        assert '"tools"' not in prompt  # the reference construction is fixed: only controls are asked for
        hidden = set(described.control_names) - set(ConstructionControls(described).names)
        assert not any(f"- {name} (" in prompt for name in hidden)
