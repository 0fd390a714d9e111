"""The Random baselines: valid actions, the reference construction (or uniform valid ones), reproducible."""
import collections

import gymnasium as gym
import numpy as np
import pytest

import phyplan_envs
from baselines.random_agent import RandomAgent, RandomToolsAgent
from phyplan_agents import UnitSpec, get_agent, run_unit
from phyplan_agents.eval import results
from phyplan_agents.eval.protocol import check_action, check_agent


def play(agent, env, seed, steps=20):
    obs, _ = env.reset(seed=seed)
    agent.reset(env.unwrapped.description, obs, seed)
    return [agent.act(obs) for _ in range(steps)]


@pytest.mark.parametrize("task", phyplan_envs.TASK_NAMES)
def test_random_plays_uniform_controls_on_the_reference_construction(task):
    env = gym.make(phyplan_envs.ENV_ID_OF[task])
    description = env.unwrapped.description
    capabilities = check_agent(RandomAgent())
    actions = play(RandomAgent(), env, seed=0, steps=200)
    for action in actions:
        assert check_action(description, capabilities, action).clipped == {}
        assert env.action_space.contains({"tools": action["tools"], "controls": action["controls"].astype(np.float32)})
    used = list(description.layout.used_by(description.reference_construction))
    controls = np.array([a["controls"][used] for a in actions])
    low, high = env.action_space["controls"].low[used], env.action_space["controls"].high[used]
    # Uniform: each used control's mean near mid-range and its spread near (high - low) / sqrt(12).
    np.testing.assert_allclose(controls.mean(axis=0), (low + high) / 2, atol=0.1 * (high - low).max())
    np.testing.assert_allclose(controls.std(axis=0), (high - low) / np.sqrt(12), rtol=0.2)


def test_random_is_reproducible_from_its_seed():
    env = gym.make("phyplan/Bridge-v0")
    first, again, other = (play(RandomAgent(), env, seed) for seed in (5, 5, 6))
    assert all(np.array_equal(a["controls"], b["controls"]) for a, b in zip(first, again))
    assert not np.array_equal(first[0]["controls"], other[0]["controls"])


def test_random_tools_draws_valid_constructions_uniformly():
    env = gym.make("phyplan/Ricochet-v1")
    capabilities = check_agent(RandomToolsAgent())
    assert capabilities.chooses_tools
    actions = play(RandomToolsAgent(), env, seed=1, steps=3000)
    constructions = [tuple(a["tools"].tolist()) for a in actions]
    assert all(env.unwrapped.description.constructions.is_valid(c) for c in constructions)  # one tool, one slot
    for action in actions[:50]:
        check_action(env.unwrapped.description, capabilities, action)
    first_slot = collections.Counter(c[0] for c in constructions)
    assert set(first_slot) == set(range(19))
    expected = len(constructions) / 19  # every option of a slot equally likely (up to the duplicate rule)
    assert all(abs(count - expected) < 0.35 * expected for count in first_slot.values())


def test_random_tools_also_draws_the_material_choice():
    env = gym.make("phyplan/Slide-v0")
    tables = {int(a["tools"][1]) for a in play(RandomToolsAgent(), env, seed=2, steps=300)}
    assert tables == set(range(6))


def test_both_are_registered_and_run_in_the_harness(tmp_path):
    for name in ("random", "random-tools"):
        spec = get_agent(name)
        unit = UnitSpec(agent=name, entry_point=spec.entry_point, task="Launch", contexts=1, trials=2,
                        results_root=str(tmp_path))
        (context,) = results.read_json(run_unit(unit))["contexts"]
        assert context["status"] == "ok" and len(context["trials"]) == 2
