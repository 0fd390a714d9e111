"""PhyPlan-ModelAdapt: the outcome correction, the corrected proxy, and an agent that aims off a bias."""
import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch

import phyplan_envs  # noqa: F401  (registers the envs)
from phyplan_agents import get_agent
from phyplan_agents.eval.configuration import agent_config
from phyplan_agents.eval.protocol import check_action, check_agent
from phyplan_agents.phyplan.agent import PhyPlanConfig
from phyplan_agents.phyplan.model_adaptation import ModelAdaptConfig, OffsetPrior, OutcomeCorrectedProxy, \
    OutcomeCorrection, PhyPlanModelAdaptAgent
from phyplan_agents.phyplan.proxy import make_proxy
from phyplan_envs.description import reward

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def launch():
    env = gym.make("phyplan/Launch-v0", max_trials=5, terminate_on_success=False)
    yield env
    env.close()


def _construction_and_controls(description, rng, n):
    """The reference construction and ``n`` random physical controls vectors for it."""
    construction = tuple(description.reference_construction)
    used = list(description.layout.used_by(construction))
    unit = rng.random((n, len(used)))
    return construction, used, unit, description.layout.fill(description.layout.from_unit(unit, used), used)


def test_one_trial_shifts_the_whole_range_and_later_trials_shape_it(launch):
    prior = OffsetPrior()
    correction = OutcomeCorrection(launch.unwrapped.description.layout, prior)
    construction = (7,)
    assert np.array_equal(correction.offsets(construction, np.full((3, 2), 0.5)), np.zeros((3, 2)))
    offset = np.array([0.03, -0.02])
    correction.add(construction, np.array([0.2, 0.8]), offset)
    total = prior.shift ** 2 + prior.local ** 2 + prior.noise ** 2
    far, at = correction.offsets(construction, np.array([[0.9, 0.1], [0.2, 0.8]]))
    np.testing.assert_allclose(far, prior.shift ** 2 / total * offset, atol=1e-5)  # the shift holds everywhere
    np.testing.assert_allclose(at, (prior.shift ** 2 + prior.local ** 2) / total * offset)  # less its scatter
    correction.add(construction, np.array([0.8, 0.2]), -offset)
    near = correction.offsets(construction, np.array([[0.2, 0.8], [0.8, 0.2]]))
    assert near[0, 0] > 0.005 and near[1, 0] < -0.005  # each trial's own direction, near it
    assert correction.trials(construction) == 2 and correction.constructions == (construction,)
    assert correction.trials((3,)) == 0  # an untried construction is predicted the context's shift: none here
    np.testing.assert_allclose(correction.offsets((3,), np.full((1, 2), 0.5)), [[0.0, 0.0]], atol=1e-12)
    correction.reset()
    assert correction.constructions == ()


def test_scatter_between_nearby_trials_is_averaged_not_followed(launch):
    """Two trials 1 % of a range apart, 4 cm apart in offset: no slope of 4 m per range is extrapolated."""
    correction = OutcomeCorrection(launch.unwrapped.description.layout)
    correction.add((7,), np.array([0.50, 0.5]), np.array([0.03, 0.0]))
    correction.add((7,), np.array([0.51, 0.5]), np.array([-0.01, 0.0]))
    beyond = correction.offsets((7,), np.array([[0.56, 0.5], [0.45, 0.5]]))[:, 0]
    assert np.all((beyond > -0.01) & (beyond < 0.03))


def test_a_construction_without_controls_takes_its_shrunk_mean_offset_and_bad_input_is_refused(launch):
    prior = OffsetPrior()
    correction = OutcomeCorrection(launch.unwrapped.description.layout, prior)
    correction.add((0,), np.zeros(0), np.array([0.01, 0.0]))
    correction.add((0,), np.zeros(0), np.array([0.03, 0.02]))
    signal = prior.shift ** 2 + prior.local ** 2
    expected = 2 * signal / (2 * signal + prior.noise ** 2) * np.array([0.02, 0.01])
    np.testing.assert_allclose(correction.offsets((0,), np.zeros((2, 0))), [expected] * 2)
    with pytest.raises(ValueError, match="finite"):
        correction.add((7,), np.array([0.5, 0.5]), np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="dx, dy"):
        correction.add((7,), np.array([0.5, 0.5]), np.array([0.1, 0.2, 0.3]))
    with pytest.raises(ValueError, match="noise"):
        OffsetPrior(noise=0.0)


def test_an_offset_beyond_the_mode_switch_distance_is_another_outcome_and_is_not_learnt_from(launch):
    correction = OutcomeCorrection(launch.unwrapped.description.layout, OffsetPrior(mode_switch=0.25))
    assert correction.add((7,), np.array([0.5, 0.5]), np.array([0.02, 0.0]))
    learnt = correction.offsets((7,), np.array([[0.5, 0.5]]))
    # The ball fell off where the proxy had it land: 98 cm away (a Bridge dev context).
    assert not correction.add((7,), np.array([0.52, 0.5]), np.array([0.9, -0.4]))
    assert correction.trials((7,)) == 1 and correction.mode_switches == 1
    np.testing.assert_allclose(correction.offsets((7,), np.array([[0.5, 0.5]])), learnt)
    assert not correction.add((3,), np.array([0.5, 0.5]), np.array([0.0, 0.3]))
    assert correction.constructions == ((7,),)  # a construction with only a mode switch is still untried
    with pytest.raises(ValueError, match="mode_switch"):
        OffsetPrior(mode_switch=-1.0)


def test_the_corrected_proxy_adds_each_constructions_offsets_and_the_context_mean_to_the_others(launch):
    description = launch.unwrapped.description
    raw = make_proxy(description)
    correction = OutcomeCorrection(description.layout)
    corrected = OutcomeCorrectedProxy(raw, correction)
    rng = np.random.default_rng(0)
    construction, used, unit, controls = _construction_and_controls(description, rng, 6)
    other = next(tuple(int(o) for o in c) for c in description.constructions.enumerate()
                 if tuple(c) != construction and len(description.layout.used_by(tuple(c))))
    tools = np.array([construction] * 3 + [other] * 3)
    goal = np.array([-0.3, -0.35])
    np.testing.assert_allclose(corrected.outcomes(tools, controls, goal), raw.outcomes(tools, controls, goal))
    correction.add(construction, unit[0], np.array([0.05, -0.04]))
    before = raw.calls
    shifted = corrected.outcomes(tools, controls, goal)
    assert raw.calls == before + 1  # a call of the corrected proxy is one call of the raw one, counted there
    expected = raw.outcomes(tools, controls, goal)
    expected[:3] += correction.offsets(construction, unit[:3])
    expected[3:] += correction.context_offset  # the untried construction: the mean of the context's trials
    assert correction.context_offset @ np.array([0.05, -0.04]) > 0  # the one trial's, shrunk
    np.testing.assert_allclose(shifted, expected)
    np.testing.assert_allclose(corrected.rewards(tools, controls, goal),
                               reward(expected, goal, description.object.start[:2]))


def test_the_agent_aims_off_a_systematic_bias_after_one_trial(launch):
    """Every real landing is fed back 6 cm off in x: the second shot aims 6 cm the other way."""
    bias = np.array([0.06, 0.0])
    agent = PhyPlanModelAdaptAgent()
    goal = np.array([-0.3, -0.35])
    obs, _ = launch.reset(options={"goal": goal})
    description = launch.unwrapped.description
    agent.reset(description, obs, seed=0)
    raw = agent.raw_proxy
    landings = []
    for _ in range(2):
        action = agent.act(obs)
        check_action(description, check_agent(agent), action)
        landings.append(raw.outcomes(action["tools"][None], action["controls"][None], goal)[0])
        obs, _, _, _, info = launch.step(action)
        agent.observe(action, float(reward(info["outcome"] + bias, goal, description.object.start[:2])),
                      info["outcome"] + bias, obs)
    assert np.linalg.norm(landings[0] - goal) < 0.02  # the first shot is the raw proxy's best
    assert np.linalg.norm(landings[1] - (goal - bias)) < 0.02  # the second aims off by the learnt offset
    assert sum(agent.outcome_correction.trials(c) for c in agent.outcome_correction.constructions) == 2


def test_the_reward_gp_stays_off_and_the_agent_is_registered():
    with pytest.raises(ValueError, match="adapt=False"):
        PhyPlanModelAdaptAgent(ModelAdaptConfig(adapt=True))
    with pytest.raises(TypeError, match="ModelAdaptConfig"):
        PhyPlanModelAdaptAgent(PhyPlanConfig(adapt=False))
    # The offset prior is part of the configuration a result file records and hashes.
    assert agent_config(PhyPlanModelAdaptAgent())["offsets"] == dataclasses.asdict(OffsetPrior())
    spec = get_agent("phyplan-modeladapt")
    assert spec.entry_point == "phyplan_agents.phyplan.model_adaptation:PhyPlanModelAdaptAgent"
