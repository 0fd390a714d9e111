"""Bad input gets a clear error naming the offending value; impossible constructions cost a trial."""
import gymnasium as gym
import numpy as np
import pytest

import phyplan_envs
from phyplan_envs.description import TrialStatus
from phyplan_envs.physics import TrialSimulator
from tests.support.actions import reference_action


@pytest.fixture
def bridge():
    env = gym.make("phyplan/Bridge-v0").unwrapped
    env.reset(seed=0)
    return env


@pytest.mark.parametrize("value, match", [
    (np.nan, r"controls'\]\[2\] \(slot1_pendulum_release\) is nan"),
    (np.inf, r"controls'\]\[2\] \(slot1_pendulum_release\) is inf"),
])
def test_non_finite_control_names_the_entry(bridge, value, match):
    action = reference_action(bridge)
    action["controls"][2] = value
    with pytest.raises(ValueError, match=match):
        bridge.step(action)


@pytest.mark.parametrize("tools, match", [
    ([12, 19], r"\[1\] \(slot2\) = 19 is not an option"),
    ([-1, 15], r"\[0\] \(slot1\) = -1 is not an option"),
    ([12.5, 15], r"\[0\] \(slot1\) must be an integer, got 12.5"),
    ([12], r"must have shape \(2,\)"),
])
def test_bad_tools(bridge, tools, match):
    action = reference_action(bridge)
    action["tools"] = np.array(tools)
    with pytest.raises(ValueError, match=match):
        bridge.step(action)


def test_wrong_control_shape_and_keys(bridge):
    action = reference_action(bridge)
    with pytest.raises(ValueError, match=r"controls'\] must have shape \(9,\), got \(8,\)"):
        bridge.step({"tools": action["tools"], "controls": action["controls"][:8]})
    with pytest.raises(ValueError, match="keys 'tools' and 'controls'"):
        bridge.step({"tools": action["tools"]})
    with pytest.raises(ValueError, match="keys 'tools' and 'controls'"):
        bridge.step(np.zeros(11))
    # A rejected action costs no trial.
    assert bridge._observation()["trials_left"][0] == bridge.max_trials


def test_out_of_range_controls_are_clipped_and_reported(bridge):
    action = reference_action(bridge)
    action["controls"][2] = 3.0  # release angle above pi/2
    _, _, _, _, info = bridge.step(action)
    assert info["clipped"] == {"slot1_pendulum_release": (3.0, pytest.approx(np.pi / 2))}
    within = reference_action(bridge)
    _, _, _, _, info = bridge.step(within)
    assert info["clipped"] == {}


def test_same_tool_twice_is_an_invalid_trial(bridge):
    action = reference_action(bridge)
    action["tools"] = np.array([12, 12])
    obs, value, terminated, truncated, info = bridge.step(action)
    assert value == 0.0 and not terminated
    assert "used in two slots" in info["invalid"]
    assert obs["trials_left"][0] == bridge.max_trials - 1
    assert info["event"] is TrialStatus.INVALID and info["event"] == "invalid"


def test_empty_slots_are_valid_and_do_nothing(bridge):
    _, value, _, _, info = bridge.step({"tools": np.array([0, 0]), "controls": reference_action(bridge)["controls"]})
    assert info["invalid"] == ""  # a valid construction: the empty string, never None (vector envs stack it)
    np.testing.assert_allclose(info["outcome"], (0.0, 0.0), atol=1e-4)  # resting contact creeps microns
    assert value == pytest.approx(0.0, abs=1e-3)


def test_bad_constructor_and_reset_arguments():
    with pytest.raises(ValueError, match="unknown task 'Throw'"):
        phyplan_envs.PhyPlanEnv("Throw")
    with pytest.raises(ValueError, match="max_trials must be a positive integer, got 0"):
        phyplan_envs.PhyPlanEnv("Launch", max_trials=0)
    with pytest.raises(ValueError, match="render_mode"):
        phyplan_envs.PhyPlanEnv("Launch", render_mode="ansi")
    env = phyplan_envs.PhyPlanEnv("Launch")
    with pytest.raises(ValueError, match="goal"):
        env.reset(options={"goal": (np.nan, 0.0)})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"goals": (0.1, 0.2)})


def test_unstable_simulation_is_flagged_and_env_stays_usable(monkeypatch):
    env = phyplan_envs.PhyPlanEnv("Launch")
    env.reset(seed=0, options={"goal": (4.0, 4.0)})
    action = reference_action(env)
    healthy = env.step(action)[4]["outcome"]
    original = TrialSimulator.set_up

    def blow_up(self, *args):
        original(self, *args)
        self.data.qvel[self.scene.object_dof] = np.nan  # what a diverging integration leaves behind

    monkeypatch.setattr(TrialSimulator, "set_up", blow_up)
    _, value, _, _, info = env.step(action)
    assert info["event"] is TrialStatus.UNSTABLE and value == 0.0
    assert "mjWARN_BADQVEL" in info["warnings"]
    monkeypatch.setattr(TrialSimulator, "set_up", original)
    _, _, _, _, info = env.step(action)
    assert info["event"].has_outcome()
    np.testing.assert_array_equal(info["outcome"], healthy)


def test_wrappers_reject_bad_input():
    from phyplan_envs.wrappers import DiscreteActions, HybridBox, ReferenceTools
    env = gym.make("phyplan/Launch-v0")
    with pytest.raises(ValueError, match=r"construction\[0\] \(slot1\) = 25 is not an option"):
        ReferenceTools(env, construction=(25,))
    with pytest.raises(ValueError, match="'reference', 'any'"):
        DiscreteActions(env, n=4, construction="best")
    box = HybridBox(env)
    box.reset(seed=0)
    with pytest.raises(ValueError, match=r"action\[2\] is nan"):
        box.step(np.array([0.0, 0.0, np.nan, 0.0, 0.0]))
