"""The DQN baseline: trains on exactly its real samples, plays the reference construction, adapts by
GP-UCB, caches its model; plus the helpers the learning baselines share (samples, controls, MBPO's
exact GP). The common layer's GP-UCB and model cache are tested in ``tests/common``."""
import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch

from baselines._control_selector import UnitControls, collect_random_samples
from baselines._gp import ExactGP
from baselines.dqn_agent import DQNAgent, DQNConfig
from phyplan_agents.eval.protocol import check_action, check_agent
from tests.support.learning_agents import (LAUNCH, CountingFactory, assert_registered_and_runs_in_the_harness,
                                          fit_then_load_from_cache, refuse_env)

def tiny_config(**overrides) -> DQNConfig:
    options = dict(hidden_size=32, train_steps=200, candidates=200, gp_iterations=10, cache_dir=None)
    return DQNConfig(**{**options, **overrides})


def tiny_dqn() -> DQNAgent:
    return DQNAgent(tiny_config())


@pytest.fixture(scope="module")
def fitted() -> tuple[DQNAgent, CountingFactory]:
    agent, factory = DQNAgent(tiny_config()), CountingFactory()
    agent.fit(LAUNCH, budget=60, seed=0, make_env=factory)
    return agent, factory


@pytest.fixture
def env_and_context(launch_env):
    """The task description and first observation of a Launch context."""
    obs, _ = launch_env.reset(seed=0)
    return launch_env.unwrapped.description, obs


def start_context(agent, env, seed=0):
    obs, _ = env.reset(seed=seed)
    agent.reset(env.unwrapped.description, obs, seed)
    return obs


def test_fit_spends_the_budget_when_it_is_below_the_papers_1000_samples(fitted):
    agent, factory = fitted
    assert DQNConfig().real_samples == 1000  # the paper's figure is the default
    assert factory.steps == 60
    early, late = np.mean(agent.train_losses[:20]), np.mean(agent.train_losses[-20:])
    assert late < 0.5 * early


def test_fit_spends_only_the_configured_samples_under_a_larger_budget():
    factory = CountingFactory()
    DQNAgent(tiny_config(real_samples=25, train_steps=5)).fit(LAUNCH, budget=1000, seed=0, make_env=factory)
    assert factory.steps == 25


def test_it_plays_the_reference_construction_and_is_a_declared_trainer(fitted, launch_env):
    agent, env = fitted[0], launch_env
    capabilities = check_agent(agent)
    assert capabilities.trains and not capabilities.chooses_tools
    obs = start_context(agent, env)
    for _ in range(3):
        action = agent.act(obs)
        parsed = check_action(env.unwrapped.description, capabilities, action)  # raises on another construction
        assert parsed.clipped == {}
        obs, reward, terminated, _, info = env.step(action)
        agent.observe(action, reward, info["outcome"], obs)
        if terminated:  # a success ends the env's episode; the agent plays on in the same context
            obs, _ = env.reset(options={"goal": obs["goal"]})


def test_first_trial_is_the_argmax_of_q_and_later_trials_follow_gp_ucb(fitted, launch_env):
    agent, env = fitted[0], launch_env
    obs = start_context(agent, env, seed=3)
    state = agent.rng.bit_generator.state
    candidates = agent.controls.sample(agent.rng, agent.config.candidates)
    agent.rng.bit_generator.state = state  # act draws the same candidates
    first = agent.act(obs)
    expected = agent.controls.action(candidates[np.argmax(agent.q_values(candidates))])
    np.testing.assert_allclose(first["controls"], expected["controls"])
    obs, reward, *_, info = env.step(first)
    agent.observe(first, reward, info["outcome"], obs)
    scores = agent.gp_ucb.scores(candidates, agent.q_values(candidates))
    assert not np.allclose(scores, agent.q_values(candidates))  # the residual GP now corrects Q


def test_a_context_is_reproducible_from_its_seed(fitted, launch_env):
    agent, plays = fitted[0], []
    for _ in range(2):
        obs = start_context(agent, launch_env, seed=7)
        plays.append(agent.act(obs)["controls"])
    np.testing.assert_array_equal(*plays)


def test_the_model_is_cached_and_loads_without_real_trials(tmp_path, env_and_context):
    config = tiny_config(real_samples=20, train_steps=20, cache_dir=tmp_path)
    trained, loaded = fit_then_load_from_cache(lambda: DQNAgent(config), 20, 1, tmp_path,
                                               "dqn/phyplan_Launch-v0/seed1-*.pt")
    assert not list(tmp_path.glob("dqn/*/*.pt.*")), "no temporary files are left behind"
    for agent in (trained, loaded):
        agent.reset(*env_and_context, seed=2)
    probe = np.random.default_rng(0).uniform(-1, 1, (10, 2))
    np.testing.assert_allclose(loaded.q_values(probe), trained.q_values(probe))



def test_the_configs_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("PHYPLAN_MODEL_CACHE", str(tmp_path / "elsewhere"))
    assert DQNConfig().cache_dir == tmp_path / "elsewhere"
    monkeypatch.setenv("PHYPLAN_MODEL_CACHE", "off")
    assert DQNConfig().cache_dir is None


def test_an_unwritable_cache_is_a_warning_not_a_failed_fit(tmp_path):
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("")
    agent = DQNAgent(tiny_config(real_samples=5, train_steps=2, cache_dir=not_a_folder))
    with pytest.warns(UserWarning, match="not caching the trained model"):
        agent.fit(LAUNCH, budget=5, seed=0, make_env=CountingFactory())
    assert agent.q is not None



@pytest.mark.parametrize("field, value", [("real_samples", 0), ("hidden_size", 2.5), ("candidates", -1),
                                          ("learning_rate", 0.0), ("batch_size", True), ("reward_floor", 1.0),
                                          ("reward_floor", float("nan")), ("ucb_beta_sqrt", -0.5),
                                          ("gp_iterations", -1)])
def test_bad_config_values_are_named(field, value):
    with pytest.raises(ValueError, match=f"Config.{field} must be"):
        DQNAgent(DQNConfig(**{field: value, "cache_dir": None}))


def test_bad_budgets_and_misuse_are_clear_errors(fitted, env_and_context):
    with pytest.raises(ValueError, match="fit budget must be a positive integer, got 0"):
        DQNAgent(tiny_config()).fit(LAUNCH, budget=0, seed=0, make_env=refuse_env)
    with pytest.raises(RuntimeError, match="fit"):
        DQNAgent(tiny_config()).reset(*env_and_context, seed=0)
    task, obs = env_and_context
    with pytest.raises(ValueError, match="fitted on phyplan/Launch-v0, not on phyplan/Bounce-v0"):
        fitted[0].reset(dataclasses.replace(task, env_id="phyplan/Bounce-v0"), obs, 0)


def test_it_is_registered_and_runs_in_the_harness(tmp_path):
    assert_registered_and_runs_in_the_harness("dqn", "DQN", tiny_dqn, 15, str(tmp_path))


# --- the shared helpers ----------------------------------------------------------------------------
def test_random_samples_are_one_context_each_and_match_the_env_reward():
    data = collect_random_samples(CountingFactory(), 8, seed=0)
    assert len(np.unique(data.goals, axis=0)) == 8 and np.all(np.abs(data.actions) <= 1)
    miss = np.linalg.norm(data.outcomes - data.goals, axis=1) / np.linalg.norm(data.start_xy - data.goals, axis=1)
    np.testing.assert_allclose(data.rewards, 1 - miss, atol=1e-5)
    with pytest.raises(ValueError, match="positive integer, got 0"):
        collect_random_samples(CountingFactory(), 0, seed=0)


def test_unit_controls_map_the_cube_onto_the_reference_constructions_bounds():
    env = gym.make("phyplan/Ricochet-v1")
    task = env.unwrapped.description
    controls = UnitControls(task)
    low, high, used = controls.physical.low, controls.physical.high, list(controls.physical.indices)
    np.testing.assert_allclose(controls.action(-np.ones(controls.dim))["controls"][used], low)
    np.testing.assert_allclose(controls.action(np.ones(controls.dim))["controls"][used], high)
    unit = np.random.default_rng(0).uniform(-1, 1, controls.dim)
    np.testing.assert_allclose(controls.unit_of(controls.action(unit)), unit)
    assert tuple(controls.action(unit)["tools"]) == task.reference_construction


def test_exact_gp_interpolates_and_its_mean_is_differentiable():
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (40, 2))
    y = np.sin(2 * x[:, 0]) + 0.5 * x[:, 1]
    gp = ExactGP.fit(x, y, iterations=60)
    mean, std = gp.predict(x[:5])
    np.testing.assert_allclose(mean, y[:5], atol=0.05)
    _, far_std = gp.predict(np.array([[8.0, 8.0]]))
    assert far_std[0] > 5 * std.max()  # uncertain away from the data
    probe = torch.tensor(x[:3], requires_grad=True)
    gp.mean(probe).sum().backward()
    step = torch.tensor([0.0, 1e-5], dtype=torch.float64)
    finite_difference = (gp.mean(probe.detach() + step) - gp.mean(probe.detach() - step)) / 2e-5
    np.testing.assert_allclose(probe.grad[:, 1].numpy(), finite_difference.numpy(), rtol=1e-4)
    more = gp.conditioned_on(np.array([[0.0, 0.0]]), np.array([3.0]))
    assert more.predict(np.zeros((1, 2)))[0][0] > gp.predict(np.zeros((1, 2)))[0][0] + 0.5
    assert gp.predict(np.zeros((1, 2)))[0][0] < 1, "conditioning returns a new GP"
    with pytest.raises(ValueError, match="2-d"):
        gp.predict(np.zeros(2))
