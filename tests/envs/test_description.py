"""The agents' API in phyplan_envs.description: layout, constructions, parse_action, reward, TrialStatus."""
import dataclasses
import json

import gymnasium as gym
import numpy as np
import pytest
import torch

import phyplan_envs
from phyplan_envs.catalog import ToolKind, options_of_kind
from phyplan_envs.control_layout import TOOL_CONTROLS, ToolControls, compose_controls
from phyplan_envs.description import (ConstructionSpace, ControlLayout, ParsedAction, TaskDescription, TrialStatus,
                                      parse_action, reward)
from tests.support.actions import reference_action

WEDGE, PENDULUM, BRIDGE = (options_of_kind(kind)[0] for kind in (ToolKind.WEDGE, ToolKind.PENDULUM, ToolKind.BRIDGE))


@pytest.fixture(scope="module")
def descriptions() -> dict[str, TaskDescription]:
    return {name: gym.make(phyplan_envs.ENV_ID_OF[name]).unwrapped.description for name in phyplan_envs.TASK_NAMES}


# --- ControlLayout ------------------------------------------------------------------------------
def test_layout_is_a_block_per_slot_then_the_extras(descriptions):
    ricochet = descriptions["Ricochet"].layout
    assert isinstance(ricochet, ControlLayout)
    assert ricochet.slot_block(1) == slice(4, 8) and ricochet.extras_block == slice(8, 10)
    assert ricochet.names[ricochet.slot_block(0)] == ("slot1_wedge_yaw", "slot1_pendulum_plane",
                                                     "slot1_pendulum_release", "slot1_bridge_yaw")
    assert ricochet.extra_indices == (8, 9) and ricochet.index("slot2_angle") == 9
    controls = np.arange(10.0)
    assert ricochet.tool_controls(controls, 1).pendulum_release == 6.0
    assert ricochet.extras(controls) == {"slot2_radius": 8.0, "slot2_angle": 9.0}
    assert ricochet.reader(6) == (1, ToolKind.PENDULUM) and ricochet.reader(8) is None
    assert descriptions["Launch"].layout.extras(np.zeros(4)) == {}
    with pytest.raises(ValueError, match="unknown control 'slot3_wedge_yaw'"):
        ricochet.index("slot3_wedge_yaw")
    with pytest.raises(ValueError, match=r"slot index 2 is not in 0..1"):
        ricochet.slot_block(2)


@pytest.mark.parametrize("option, used", [(0, ()), (WEDGE, (0,)), (PENDULUM, (1, 2)), (BRIDGE, (3,))])
def test_controls_used_by_each_tool_kind(descriptions, option, used):
    bridge = descriptions["Bridge"].layout  # two slots, one extra (slot2_angle, index 8)
    assert bridge.used_by((option, 0)) == used + (8,)
    assert bridge.used_by((0, option)) == tuple(4 + i for i in used) + (8,)
    slide = descriptions["Slide"].layout  # material choice indices after the tool options are ignored
    assert slide.used_by((option, 3)) == slide.used_by((option,)) == used


def test_used_by_rejects_unknown_options_and_short_constructions(descriptions):
    layout = descriptions["Bridge"].layout
    with pytest.raises(ValueError, match="unknown tool option 19"):
        layout.used_by((19, 0))
    with pytest.raises(ValueError, match=r"starts with 2 tool options, got \(12,\)"):
        layout.used_by((12,))


@pytest.mark.parametrize("name", phyplan_envs.TASK_NAMES)
def test_unit_cube_and_signed_maps_round_trip(descriptions, name):
    layout = descriptions[name].layout
    rng = np.random.default_rng(0)
    values = rng.uniform(layout.low, layout.high, (7, len(layout.controls)))
    np.testing.assert_allclose(layout.from_unit(layout.to_unit(values)), values)
    np.testing.assert_allclose(layout.from_signed(layout.to_signed(values)), values)
    np.testing.assert_allclose(layout.to_unit(layout.low), 0.0)
    np.testing.assert_allclose(layout.to_signed(layout.high), 1.0)
    np.testing.assert_allclose(layout.from_signed(np.zeros(len(layout.controls))), layout.midpoint)
    used = layout.used_by(descriptions[name].reference_construction)
    unit = rng.random((3, len(used)))
    physical = layout.from_unit(unit, used)
    np.testing.assert_allclose(layout.to_unit(physical, used), unit)
    np.testing.assert_allclose(layout.to_signed(physical, used), 2 * unit - 1)
    full = layout.fill(physical, used)
    unused = [i for i in range(len(layout.controls)) if i not in used]
    assert full.shape == (3, len(layout.controls))
    np.testing.assert_array_equal(full[:, list(used)], physical)
    np.testing.assert_array_equal(full[:, unused], np.broadcast_to(layout.midpoint[unused], (3, len(unused))))


def test_every_slot_block_is_the_layout_modules_tool_controls(descriptions):
    for description in descriptions.values():
        layout = description.layout
        for slot_index, slot in enumerate(description.slots):
            block = layout.controls[layout.slot_block(slot_index)]
            assert [c.name for c in block] == [f"{slot.name}_{tool.name}" for tool in TOOL_CONTROLS]
            assert [dataclasses.replace(c, name=tool.name) for c, tool in zip(block, TOOL_CONTROLS)] == \
                [tool.control for tool in TOOL_CONTROLS]
    bridge = descriptions["Bridge"].layout
    assert bridge.tool_control(6) == (1, TOOL_CONTROLS[2]) and bridge.tool_control(8) is None


def test_tool_controls_are_built_by_name():
    # The layout builds ToolControls by keyword, so its fields need only the names, in any order.
    assert {field.name for field in dataclasses.fields(ToolControls)} == {tool.name for tool in TOOL_CONTROLS}
    layout = ControlLayout(compose_controls(["slot1"], ()), 1, (ToolKind.EMPTY,))
    assert layout.tool_controls(np.array([10.0, 20.0, 30.0, 40.0]), 0) == ToolControls(
        bridge_yaw=40.0, pendulum_release=30.0, pendulum_plane=20.0, wedge_yaw=10.0)


def test_layout_bounds_are_read_only(descriptions):
    layout = descriptions["Launch"].layout
    with pytest.raises(ValueError, match="read-only"):
        layout.midpoint[0] = 1.0


# --- ConstructionSpace ----------------------------------------------------------------------------
@pytest.mark.parametrize("name, counts, size", [
    ("Launch", (19,), 19), ("Slide", (19, 6), 19 * 6), ("Bounce", (19,), 19),
    ("Bridge", (19, 19), 19 * 19 - 18), ("Ricochet", (19, 19), 19 * 19 - 18),
])
def test_construction_counts_of_each_task(descriptions, name, counts, size):
    space = descriptions[name].constructions
    assert isinstance(space, ConstructionSpace)
    assert space.option_counts == counts and space.n_slots == len(descriptions[name].slots)
    every = space.enumerate()
    assert every.shape == (size, len(counts)) and len({tuple(c) for c in every}) == size
    assert all(space.is_valid(c) for c in every)
    assert tuple(gym.make(phyplan_envs.ENV_ID_OF[name]).action_space["tools"].nvec) == counts


def test_same_tool_twice_is_the_only_invalid_in_range_construction(descriptions):
    space = descriptions["Bridge"].constructions
    assert space.duplicate((12, 12)) == 12 and space.duplicate((0, 0)) is None and space.duplicate((12, 13)) is None
    assert not space.is_valid((12, 12)) and space.is_valid((0, 0)) and not space.is_valid((12, 19))
    batch = np.array([[[12, 12], [0, 0]], [[3, 4], [5, 5]]])
    np.testing.assert_array_equal(space.has_duplicate(batch), [[True, False], [False, True]])
    valid = space.valid_options(np.array([[12, -1], [0, -1]]), 1)  # slot 2 after slot 1 is decided
    assert not valid[0, 12] and valid[0].sum() == 18 and valid[1].all()
    slide = descriptions["Slide"].constructions  # a material choice may repeat a slot's index
    assert slide.is_valid((3, 3)) and slide.valid_options(np.array([[5, -1]]), 1)[0].sum() == 6


def test_sampled_constructions_are_valid_and_cover_the_space(descriptions):
    space = descriptions["Ricochet"].constructions
    rng = np.random.default_rng(0)
    samples = np.array([space.sample(rng) for _ in range(2000)])
    assert not space.has_duplicate(samples).any()
    assert set(samples[:, 0]) == set(range(19)) and set(samples[:, 1]) == set(range(19))


@pytest.mark.parametrize("construction, match", [
    ((12,), r"construction must have shape \(2,\).*slot1, slot2.*got shape \(1,\)"),
    ((12, 19), r"construction\[1\] \(slot2\) = 19 is not an option \(0..18\)"),
    ((12.5, 3), r"construction\[0\] \(slot1\) must be an integer, got 12.5"),
    (np.array([True, False]), r"construction\[0\] \(slot1\) must be an integer, got True"),
])
def test_check_names_the_bad_entry(descriptions, construction, match):
    with pytest.raises(ValueError, match=match):
        descriptions["Bridge"].constructions.check(construction)


def test_a_generic_space_validates_its_arguments():
    assert ConstructionSpace((4, 4, 3), n_slots=2).names == ("position0", "position1", "position2")
    with pytest.raises(ValueError, match="at least one option"):
        ConstructionSpace((4, 0), n_slots=1)
    with pytest.raises(ValueError, match="n_slots must be in 0..2"):
        ConstructionSpace((4, 4), n_slots=3)


# --- parse_action ------------------------------------------------------------------------------------
def test_parse_action_works_from_the_description_alone(descriptions):
    description = descriptions["Slide"]
    controls = description.layout.midpoint.copy()
    controls[2] = 3.0  # the release angle's upper bound is pi/2
    parsed = parse_action(description, {"tools": [12, 4], "controls": controls})
    assert isinstance(parsed, ParsedAction)
    assert parsed.tool_options == (12,) and parsed.material_indices == (4,) and parsed.construction == (12, 4)
    assert parsed.controls.dtype == np.float64 and parsed.controls[2] == pytest.approx(np.pi / 2)
    assert parsed.clipped == {"slot1_pendulum_release": (3.0, pytest.approx(np.pi / 2))}
    at_bound = description.layout.high.astype(np.float32)  # float32 rounding of a bound is not clipping
    assert parse_action(description, {"tools": [12, 4], "controls": at_bound}).clipped == {}
    with pytest.raises(ValueError, match=r"Slide: action\['tools'\]\[1\] \(table_friction\) = 6 is not an option"):
        parse_action(description, {"tools": [12, 6], "controls": controls})
    with pytest.raises(ValueError, match=r"Slide: action\['controls'\]\[1\] \(slot1_pendulum_plane\) is nan"):
        parse_action(description, {"tools": [12, 4], "controls": np.where(np.arange(4) == 1, np.nan, controls)})


# --- reward --------------------------------------------------------------------------------------------
def test_reward_broadcasts_over_numpy_arrays():
    start, goal = np.zeros(2), np.array([0.0, -1.0])
    assert reward(goal, goal, start) == 1.0 and reward(start, goal, start) == 0.0
    assert reward(np.array([0.0, 1.0]), goal, start) == -1.0
    outcomes = np.array([[0.0, -1.0], [0.0, 0.0], [0.0, -0.5]])
    np.testing.assert_allclose(reward(outcomes, goal, start), [1.0, 0.0, 0.5])
    goals = np.array([[[0.0, -1.0]], [[0.0, -2.0]]])  # (2, 1, 2) against (3, 2): (2, 3)
    np.testing.assert_allclose(reward(outcomes, goals, start), [[1.0, 0.0, 0.5], [0.5, 0.0, 0.25]])


def test_reward_works_on_torch_tensors_and_its_gradient_flows():
    outcome = torch.tensor([[0.3, -0.4], [0.0, -1.0]], dtype=torch.float64, requires_grad=True)
    goal, start = torch.tensor([0.0, -1.0], dtype=torch.float64), torch.zeros(2, dtype=torch.float64)
    value = reward(outcome, goal, start, epsilon=1e-12)
    np.testing.assert_allclose(value.detach().numpy(), reward(outcome.detach().numpy(), goal.numpy(), start.numpy()),
                               atol=1e-6)
    value.sum().backward()
    # dR/dp = -(p - g) / ||p - g|| / ||s0 - g||: a unit vector towards the goal; finite at p = g.
    np.testing.assert_allclose(outcome.grad[0].numpy(), [-0.3, -0.6] / np.hypot(0.3, 0.6))
    assert torch.isfinite(outcome.grad[1]).all()


def test_the_env_reward_is_the_description_reward():
    env = gym.make("phyplan/Launch-v0").unwrapped
    obs, _ = env.reset(seed=3)
    _, value, _, _, info = env.step(reference_action(env))
    assert value == pytest.approx(float(reward(info["outcome"], info["goal"], np.zeros(2))), abs=1e-12)
    assert phyplan_envs.reward is reward


# --- TrialStatus and the step info ----------------------------------------------------------------------
def test_trial_status_is_a_string_enum():
    assert TrialStatus.GOAL == "goal" and TrialStatus("time_cap") is TrialStatus.TIME_CAP
    assert json.dumps({"event": TrialStatus.FLOOR}) == '{"event": "floor"}' and str(TrialStatus.REST) == "rest"
    assert {status.value for status in TrialStatus} == {"goal", "floor", "rest", "time_cap", "unstable", "invalid"}
    assert [s for s in TrialStatus if not s.has_outcome()] == [TrialStatus.UNSTABLE, TrialStatus.INVALID]
    assert [s for s in TrialStatus if s.is_invalid()] == [TrialStatus.INVALID]


def test_step_info_reports_the_executed_construction_and_controls():
    env = gym.make("phyplan/Bridge-v0").unwrapped
    env.reset(seed=0)
    action = reference_action(env)
    action["controls"][2] = 3.0  # clipped to pi/2
    _, _, _, _, info = env.step(action)
    assert isinstance(info["event"], TrialStatus) and info["event"].has_outcome()
    assert info["construction"] == (12, 13) and all(type(o) is int for o in info["construction"])
    commanded, executed = info["commanded_controls"], info["executed_controls"]
    assert commanded.dtype == executed.dtype == np.float64 and commanded[2] == pytest.approx(np.pi / 2)
    np.testing.assert_array_equal(executed, commanded)  # ideal actuation
    assert "unstable" not in info
    _, value, _, _, info = env.step(dict(action, tools=np.array([12, 12])))
    assert info["event"] is TrialStatus.INVALID and value == 0.0 and info["construction"] == (12, 12)
