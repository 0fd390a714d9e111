"""The agent protocol: declared capabilities, action checks, and the control space of a construction."""
import gymnasium as gym
import numpy as np
import pytest

import phyplan_envs
from phyplan_agents import Agent, AgentCapabilities, AgentProtocolError, ConstructionControls, get_agent, register
from phyplan_agents.eval.protocol import check_action, check_agent
from phyplan_agents.eval.registry import AgentSpec


class ControlOnly(Agent):
    capabilities = AgentCapabilities(chooses_tools=False)

    def reset(self, task, obs, seed):
        pass

    def act(self, obs):
        return {}


class TrainsWithoutFit(ControlOnly):
    capabilities = AgentCapabilities(chooses_tools=False, trains=True)


class FitsWithoutSaying(ControlOnly):
    def fit(self, task_id, budget, seed, make_env):
        pass


class NoCapabilities(Agent):
    def reset(self, task, obs, seed):
        pass

    def act(self, obs):
        return {}


@pytest.fixture(scope="module")
def bridge():
    env = gym.make("phyplan/Bridge-v0")
    yield env.unwrapped
    env.close()


def test_check_agent_returns_declared_capabilities():
    assert check_agent(ControlOnly()) == AgentCapabilities(chooses_tools=False, trains=False)


@pytest.mark.parametrize("agent, message", [
    (object(), "not a phyplan_agents.Agent"),
    (NoCapabilities(), "capabilities must be an AgentCapabilities"),
    (TrainsWithoutFit(), "declares trains=True but does not implement fit"),
    (FitsWithoutSaying(), "declares trains=False but implements fit"),
])
def test_check_agent_rejects_broken_declarations(agent, message):
    with pytest.raises(AgentProtocolError, match=message):
        check_agent(agent)


def test_control_only_agent_must_play_the_reference_construction(bridge):
    controls = ConstructionControls(bridge.description)
    action = controls.sample(np.random.default_rng(0))
    assert check_action(bridge.description, ControlOnly.capabilities, action).construction == \
        tuple(bridge.task.reference_construction)
    other = dict(action, tools=np.array([7, 0]))
    with pytest.raises(AgentProtocolError, match=r"chooses_tools=False.*reference construction.*returned tools \(7, 0\)"):
        check_action(bridge.description, ControlOnly.capabilities, other)
    assert check_action(bridge.description, AgentCapabilities(chooses_tools=True), other).construction == (7, 0)


@pytest.mark.parametrize("action, message", [
    ("launch!", "dict with keys"),
    ({"tools": [12, 15]}, "dict with keys"),
    ({"tools": [12, 15], "controls": np.zeros(3)}, r"controls.*shape"),
    ({"tools": [12, 99], "controls": np.zeros(9)}, "not an option"),
    ({"tools": [12, 15], "controls": np.full(9, np.nan)}, "nan"),
])
def test_malformed_actions_are_protocol_errors(bridge, action, message):
    with pytest.raises(AgentProtocolError, match=f"malformed action: .*{message}"):
        check_action(bridge.description, AgentCapabilities(chooses_tools=True), action)


def test_construction_controls_cover_exactly_the_used_controls(bridge):
    description = bridge.description
    controls = ConstructionControls(description)
    assert controls.indices == description.layout.used_by(description.reference_construction)
    assert controls.names == tuple(description.controls[i].name for i in controls.indices)
    action = controls.action(controls.high)
    assert tuple(action["tools"]) == tuple(description.reference_construction)
    unused = [i for i in range(len(description.controls)) if i not in controls.indices]
    middle = [0.5 * (c.low + c.high) for c in description.controls]
    np.testing.assert_allclose(action["controls"][unused], np.array(middle)[unused])
    samples = np.array([controls.sample(np.random.default_rng(s))["controls"][list(controls.indices)]
                        for s in range(50)])
    assert np.all(samples >= controls.low) and np.all(samples <= controls.high)


def test_construction_controls_reject_bad_input(bridge):
    description = bridge.description
    with pytest.raises(ValueError, match=r"Bridge: construction must have shape \(2,\).*slot1, slot2.*\(12,\)"):
        ConstructionControls(description, (12,))
    with pytest.raises(ValueError, match=r"construction\[0\] \(slot1\) = 42 is not an option \(0..18\)"):
        ConstructionControls(description, (42, 0))
    with pytest.raises(ValueError, match=r"expected 4 control values"):
        ConstructionControls(description).action(np.zeros(3))
    slide = gym.make("phyplan/Slide-v0").unwrapped.description
    with pytest.raises(ValueError, match=r"\(table_friction\) = 6 is not an option \(0..5\)"):
        ConstructionControls(slide, (12, 6))


def test_registry_knows_random_and_rejects_unknown_or_duplicate_names():
    assert get_agent("random").paper_name == "Random"
    with pytest.raises(ValueError, match="unknown agent 'nope'.*random"):
        get_agent("nope")
    with pytest.raises(ValueError, match="already registered"):
        register("random", "baselines.random_agent:RandomAgent", summary="again")


def test_unavailable_agents_say_why():
    missing_package = AgentSpec("x", "x:X", "", requires=("surely_not_a_package_xyz",))
    assert missing_package.check_available() == (False, "needs the Python package(s) surely_not_a_package_xyz")
    with_extra = AgentSpec("x", "x:X", "", requires=("surely_not_a_package_xyz",), extra="agents")
    assert with_extra.check_available()[1].endswith("install it with: pip install 'phyplan[agents]'")
    no_endpoint = AgentSpec("x", "x:X", "", availability=lambda: (False, "no LLM endpoint configured"))
    assert no_endpoint.check_available() == (False, "no LLM endpoint configured")
    assert get_agent("random").check_available() == (True, "")


def test_every_task_description_is_reexported():
    import phyplan_agents
    assert phyplan_agents.TaskDescription is phyplan_envs.TaskDescription
