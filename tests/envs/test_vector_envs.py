"""Gymnasium's vector envs stack our info dicts: every key keeps one type, no value is ever None.

``VectorEnv._add_info`` sizes each key's batch array from the first sub-env that reports it; a
later ``None`` (or a value of another type) then fails to fit. The step where exactly one sub-env
succeeds, and the autoreset step after it, are where the values of the sub-envs differ most.
"""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.performance import benchmark_vector_step

from phyplan_envs.env import PhyPlanEnv
from tests.support.actions import reference_action

NUM_ENVS = 3
EMPTY_SLOT = 0  # no tool in slot 1: the ball stays on the pillar, far from any goal on the floor


@pytest.fixture(scope="module")
def landing() -> np.ndarray:
    """Where Launch's reference action lands the ball: a goal that this action reaches."""
    probe = PhyPlanEnv("Launch")
    probe.reset(seed=0, options={"goal": (3.0, 3.0)})
    return probe.step(reference_action(probe))[4]["outcome"]


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_one_sub_env_succeeds_then_autoresets(mode, landing):
    vec = gym.make_vec("phyplan/Launch-v0", num_envs=NUM_ENVS, vectorization_mode=mode)
    try:
        vec.reset(seed=0, options={"goal": landing})
        controls = np.tile(reference_action(PhyPlanEnv("Launch"))["controls"], (NUM_ENVS, 1))
        # Sub-env 0 first, so that its int first_success_trial sizes the batch the others then join.
        tools = np.array([[12], [EMPTY_SLOT], [EMPTY_SLOT]])
        obs, rewards, terminated, truncated, info = vec.step({"tools": tools, "controls": controls})
        assert terminated.tolist() == [True, False, False] and not truncated.any()
        assert info["success"].tolist() == [True, False, False]
        assert info["first_success_trial"].tolist() == [1, 0, 0]
        assert info["invalid"].tolist() == ["", "", ""]
        assert info["_clipped"].all() and info["clipped"] == {}
        # Next-step autoreset: sub-env 0 resets (reset info, reward 0), the other two play trial 2.
        obs, rewards, terminated, truncated, info = vec.step({"tools": tools, "controls": controls})
        assert info["_trial"].tolist() == [False, True, True]
        assert info["trial"][1:].tolist() == [2, 2]
        assert rewards[0] == 0.0 and not terminated.any()
        assert obs["trials_left"][:, 0].tolist() == [5, 3, 3]
        np.testing.assert_array_equal(info["goal"][1:], [landing, landing])
        assert not np.array_equal(info["goal"][0], landing)  # the reset drew a new context
    finally:
        vec.close()


def test_every_step_info_key_keeps_one_type_and_is_never_none():
    env = PhyPlanEnv("Bridge", terminate_on_success=False)
    env.reset(seed=0)
    valid = reference_action(env)
    same_tool_twice = {"tools": np.array([12, 12]), "controls": valid["controls"]}
    clipped = {"tools": valid["tools"], "controls": valid["controls"].copy()}
    clipped["controls"][2] = 3.0  # release angle above pi/2
    infos = [env.step(action)[4] for action in (valid, same_tool_twice, clipped)]
    assert infos[1]["invalid"] and not infos[0]["invalid"] and infos[2]["clipped"]
    for key in infos[0]:
        types = {type(info[key]) for info in infos}
        assert len(types) == 1, f"info[{key!r}] has types {types}"
        assert all(info[key] is not None for info in infos), key


def test_gymnasium_vector_step_benchmark_runs():
    vec = gym.make_vec("phyplan/Launch-v0", num_envs=2, vectorization_mode="sync")
    try:
        assert benchmark_vector_step(vec, target_duration=1, seed=0) > 0
    finally:
        vec.close()
