"""The PPO baseline: SB3 PPO within the fit budget on the reference construction, the policy's mean
first, then GP-UCB among policy samples (or, for ppo-noadapt, fresh policy samples); cached as SB3
zips that both variants share."""
import numpy as np
import pytest

from baselines.ppo_agent import PPOAgent, PPOConfig, PPONoAdaptAgent, make_training_env
from phyplan_agents.eval.protocol import check_action, check_agent
from tests.support.learning_agents import (LAUNCH, CountingFactory, assert_registered_and_runs_in_the_harness,
                                          fit_then_load_from_cache, refuse_env)


def tiny_config(**overrides) -> PPOConfig:
    options = dict(rollout_steps=16, minibatch_size=8, epochs=2, hidden_size=16, candidates=100, gp_iterations=10,
                   cache_dir=None)
    return PPOConfig(**{**options, **overrides})


def tiny_ppo() -> PPOAgent:
    return PPOAgent(tiny_config())


def tiny_ppo_noadapt() -> PPONoAdaptAgent:
    return PPONoAdaptAgent(tiny_config(adaptation="none"))


@pytest.fixture(scope="module")
def fitted() -> tuple[PPOAgent, CountingFactory]:
    agent, factory = PPOAgent(tiny_config()), CountingFactory()
    agent.fit(LAUNCH, budget=40, seed=0, make_env=factory)
    return agent, factory


def test_training_runs_whole_rollouts_within_the_budget(fitted):
    agent, factory = fitted
    assert PPOConfig().total_timesteps == PPOConfig().real_samples == 1000  # "trained similarly to DQN"
    assert factory.steps == agent.model.num_timesteps == 32  # two rollouts of 16; a third would overrun 40


def test_the_policy_starts_narrow_enough_that_few_samples_clip():
    config = PPOConfig()
    assert config.log_std_init == -1.0
    agent = PPOAgent(tiny_config(total_timesteps=2, rollout_steps=2, minibatch_size=2, epochs=1))
    agent.fit(LAUNCH, budget=2, seed=0, make_env=CountingFactory())
    np.testing.assert_allclose(agent.model.policy.log_std.detach().numpy(), -1.0, atol=0.01)  # one tiny update


@pytest.mark.filterwarnings("error")  # e.g. Gymnasium's "precision lowered by casting to float32" for float64 bounds
def test_the_training_env_is_the_reference_construction_in_the_unit_cube():
    env = make_training_env(CountingFactory(), reward_floor=-1.0)
    assert env.action_space.shape == (2,) and np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2,)  # the goal
    _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
    assert reward >= -1.0 and (terminated or truncated)  # one trial per episode


def test_first_trial_is_the_policy_mean_then_gp_ucb_picks_among_policy_samples(fitted, launch_env):
    agent, env = fitted[0], launch_env
    capabilities = check_agent(agent)
    assert capabilities.trains and not capabilities.chooses_tools
    obs, _ = env.reset(seed=1)
    agent.reset(env.unwrapped.description, obs, seed=1)
    first = agent.act(obs)
    mean_action, _ = agent.model.predict(obs["goal"], deterministic=True)
    np.testing.assert_allclose(agent.controls.unit_of(first), np.clip(mean_action, -1, 1), atol=1e-6)
    played = [first]
    for _ in range(3):
        action = played[-1]
        check_action(env.unwrapped.description, capabilities, action)  # raises on another construction
        obs, reward, terminated, _, info = env.step(action)
        agent.observe(action, reward, info["outcome"], obs)
        if terminated:  # a success ends the env's episode; the agent plays on in the same context
            obs, _ = env.reset(options={"goal": obs["goal"]})
        played.append(agent.act(obs))
    units = np.array([agent.controls.unit_of(action) for action in played])
    assert len(np.unique(units.round(6), axis=0)) == 4  # after a trial, the GP sends it elsewhere
    assert np.all(np.abs(units) <= 1)


def test_the_policy_is_cached_as_an_sb3_zip(tmp_path, launch_env):
    config = tiny_config(total_timesteps=16, cache_dir=tmp_path)
    trained, loaded = fit_then_load_from_cache(lambda: PPOAgent(config), 16, 3, tmp_path,
                                               "ppo/phyplan_Launch-v0/seed3-*.zip")
    obs, _ = launch_env.reset(seed=4)
    actions = []
    for agent in (trained, loaded):
        agent.reset(launch_env.unwrapped.description, obs, seed=4)
        actions.append(agent.act(obs)["controls"])
    np.testing.assert_allclose(*actions)


def test_without_adaptation_later_trials_are_fresh_policy_samples_and_the_gp_sees_nothing(fitted, launch_env):
    agent = PPONoAdaptAgent(tiny_config(adaptation="none"))
    agent.model, agent.task_id = fitted[0].model, fitted[0].task_id  # the same trained policy
    description = launch_env.unwrapped.description
    obs, _ = launch_env.reset(seed=1)
    runs = []
    for _ in range(2):  # the same seed replays the same samples
        agent.reset(description, obs, seed=1)
        played = [agent.act(obs)]
        for _ in range(2):
            agent.observe(played[-1], -0.5, np.zeros(2), obs)
            played.append(agent.act(obs))
        runs.append(np.array([agent.controls.unit_of(action) for action in played]))
    np.testing.assert_allclose(runs[0], runs[1])
    mean_action, _ = agent.model.predict(obs["goal"], deterministic=True)
    np.testing.assert_allclose(runs[0][0], np.clip(mean_action, -1, 1), atol=1e-6)
    assert len(np.unique(runs[0].round(6), axis=0)) == 3  # the policy's own spread, not the mean again
    assert agent.gp_ucb._correction.trials(agent.controls.physical.construction) == 0  # no GP is fitted


def test_both_variants_share_one_cached_policy(tmp_path):
    config = tiny_config(total_timesteps=16, cache_dir=tmp_path)
    PPOAgent(config).fit(LAUNCH, budget=16, seed=3, make_env=CountingFactory())
    variant = PPONoAdaptAgent(tiny_config(total_timesteps=16, cache_dir=tmp_path, adaptation="none", candidates=7))
    variant.fit(LAUNCH, budget=16, seed=3, make_env=refuse_env)  # loads the policy ppo trained
    assert len(list(tmp_path.glob("ppo/phyplan_Launch-v0/seed3-*.zip"))) == 1


def test_the_no_adaptation_variant_refuses_a_gp_config():
    with pytest.raises(ValueError, match="adaptation='gp-ucb'"):
        PPONoAdaptAgent(tiny_config())


@pytest.mark.parametrize("field, value", [("adaptation", "bandit"), ("log_std_init", float("inf")), ("total_timesteps", 0), ("rollout_steps", 1.5), ("epochs", -2),
                                          ("learning_rate", float("nan")), ("ucb_beta_sqrt", -1.0),
                                          ("reward_floor", 2.0)])
def test_bad_config_values_are_named(field, value):
    with pytest.raises(ValueError, match=f"PPOConfig.{field} must be"):
        PPOConfig(**{field: value, "cache_dir": None})


def test_a_budget_below_one_minibatch_is_refused():
    with pytest.raises(ValueError, match="at least 2 real samples"):
        PPOAgent(tiny_config()).fit(LAUNCH, budget=1, seed=0, make_env=refuse_env)


def test_it_is_registered_and_runs_in_the_harness(tmp_path):
    assert_registered_and_runs_in_the_harness("ppo", "PPO", tiny_ppo, 16, str(tmp_path))


def test_the_no_adaptation_variant_is_registered_and_runs_in_the_harness(tmp_path):
    assert_registered_and_runs_in_the_harness("ppo-noadapt", None, tiny_ppo_noadapt, 16, str(tmp_path))
