"""The MBPO baseline: its outcome GP computes what the gpytorch one it replaced did, its policy really
trains through the GP mean (the original silently did not), each context adapts the GP and the
controls, contexts do not leak into each other, the model is cached."""
import io

import numpy as np
import pytest
import torch

from baselines._gp import PRIORS, ExactGP
from baselines.mbpo_agent import MBPOAgent, MBPOConfig, Policy, policy_loss, predicted_reward
from phyplan_agents.common.gp import MaternHyperparameters
from phyplan_agents.eval.protocol import check_action, check_agent
from tests.support.learning_agents import (LAUNCH, CountingFactory, assert_registered_and_runs_in_the_harness,
                                          fit_then_load_from_cache)


def tiny_config(**overrides) -> MBPOConfig:
    options = dict(gp_iterations=20, hidden_size=16, policy_steps=60, policy_learning_rate=1e-2, adapt_steps=30,
                   cache_dir=None)
    return MBPOConfig(**{**options, **overrides})


def tiny_mbpo() -> MBPOAgent:
    return MBPOAgent(tiny_config(policy_steps=5, adapt_steps=5))


@pytest.fixture(scope="module")
def fitted() -> tuple[MBPOAgent, CountingFactory]:
    agent, factory = MBPOAgent(tiny_config()), CountingFactory()
    agent.fit(LAUNCH, budget=50, seed=0, make_env=factory)
    return agent, factory


def training_goals(agent: MBPOAgent) -> torch.Tensor:
    return agent.model.goal_mean + agent.model.goal_std * torch.randn(32, 2, dtype=torch.float64,
                                                                      generator=torch.Generator().manual_seed(0))


def outcome_problem(points: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Inputs as MBPO's (standardised goal and controls in [-1, 1]) and a smooth outcome in metres."""
    x = rng.uniform(-1, 1, (points, 4))
    return x, 1.5 + 0.4 * np.sin(3 * x[:, 0]) * x[:, 2] + 0.2 * x[:, 3] ** 2 + 1e-3 * rng.normal(size=points)


def test_the_outcome_gp_fits_and_predicts_as_the_gpytorch_one_it_replaced():
    pytest.importorskip("gpytorch", reason="the gpytorch reference needs gpytorch (the test extra)")
    from benchmarks.gp_speed import GpytorchResidualGP
    rng = np.random.default_rng(0)
    x, y = outcome_problem(120, rng)
    queries = np.concatenate([rng.uniform(-1, 1, (200, 4)), x[:20]])
    gp = ExactGP.fit(x, y, iterations=30)
    offset, scale = y.mean(), y.std(ddof=1)
    reference = GpytorchResidualGP(torch.as_tensor(x), torch.as_tensor((y - offset) / scale), PRIORS, iterations=30,
                                   learning_rate=0.1)
    hyperparameters = MaternHyperparameters(PRIORS, gp.state()["raw_hyperparameters"]).values()._asdict()
    for name, value in reference.hyperparameters().items():
        np.testing.assert_allclose(hyperparameters[name], value.numpy(), rtol=1e-10, err_msg=name)
    reference_mean, reference_variance = reference.mean_and_variance(torch.as_tensor(queries))
    mean, std = gp.predict(queries)
    np.testing.assert_allclose(mean, reference_mean.numpy() * scale + offset, rtol=1e-10)
    np.testing.assert_allclose(std, reference_variance.sqrt().numpy() * scale, rtol=1e-10)
    np.testing.assert_allclose(gp.mean(torch.as_tensor(queries)).numpy(), mean, rtol=1e-12)


def test_conditioning_keeps_the_hyperparameters_and_the_state_restores_the_gp():
    rng = np.random.default_rng(1)
    x, y = outcome_problem(40, rng)
    queries = rng.uniform(-1, 1, (50, 4))
    gp = ExactGP.fit(x[:30], y[:30], iterations=20)
    conditioned = gp.conditioned_on(x[30:], y[30:])
    assert (gp.num_points, conditioned.num_points) == (30, 40)
    for kept in ("raw_hyperparameters", "y_offset", "y_scale"):  # no refit, the same standardisation
        assert torch.equal(torch.as_tensor(conditioned.state()[kept]), torch.as_tensor(gp.state()[kept])), kept
    saved = io.BytesIO()
    torch.save(conditioned.state(), saved)
    saved.seek(0)
    loaded = ExactGP.from_state(torch.load(saved, weights_only=True))  # as the model cache loads it
    for ours, theirs in zip(loaded.predict(queries), conditioned.predict(queries)):
        np.testing.assert_array_equal(ours, theirs)


def test_fit_spends_the_budget_on_the_gp(fitted):
    agent, factory = fitted
    assert factory.steps == 50
    assert all(gp.num_points == 50 for gp in agent.model.gps)


def test_the_policy_loss_falls_during_training(fitted):
    losses = fitted[0].policy_losses
    assert len(losses) == 60 and np.isfinite(losses).all()
    assert np.mean(losses[-10:]) < np.mean(losses[:5]) - 0.01


def test_every_policy_parameter_receives_gradient_through_the_gp_mean(fitted):
    agent = fitted[0]
    policy = Policy(2, 16, agent.model.goal_mean, agent.model.goal_std)  # fresh, untrained
    start_xy = torch.zeros(2, dtype=torch.float64)
    loss = policy_loss(policy, agent.model, training_goals(agent), start_xy)
    loss.backward()
    for name, parameter in policy.named_parameters():
        assert parameter.grad is not None and torch.count_nonzero(parameter.grad) > 0, name
    # One step along the gradient lowers the loss: it is the loss's own gradient, not a detached copy.
    with torch.no_grad():
        for parameter in policy.parameters():
            parameter -= 1e-3 * parameter.grad
    assert policy_loss(policy, agent.model, training_goals(agent), start_xy) < loss


def test_the_trained_policy_beats_a_fresh_one_under_the_model(fitted):
    agent = fitted[0]
    fresh = Policy(2, 16, agent.model.goal_mean, agent.model.goal_std)
    goals, start_xy = training_goals(agent), torch.zeros(2, dtype=torch.float64)
    with torch.no_grad():
        trained_loss = policy_loss(agent.policy, agent.model, goals, start_xy)
        assert trained_loss < policy_loss(fresh, agent.model, goals, start_xy)


def test_each_trial_adapts_the_gp_and_reoptimises_the_controls(fitted, launch_env):
    agent, env = fitted[0], launch_env
    capabilities = check_agent(agent)
    assert capabilities.trains and not capabilities.chooses_tools
    obs, _ = env.reset(seed=5)
    agent.reset(env.unwrapped.description, obs, seed=5)
    with torch.no_grad():
        policy_action = agent.policy(agent.goal)[0].double()
    first = agent.act(obs)
    np.testing.assert_allclose(agent.controls.unit_of(first), policy_action.numpy(), atol=1e-6)
    check_action(env.unwrapped.description, capabilities, first)
    obs, reward, *_, info = env.step(first)
    agent.observe(first, reward, info["outcome"], obs)
    assert [gp.num_points for gp in agent.context_model.gps] == [51, 51]
    assert [gp.num_points for gp in agent.model.gps] == [50, 50], "the fitted model is not changed"
    with torch.no_grad():
        before = predicted_reward(agent.context_model, agent.goal, policy_action[None], agent.start_xy)
        after = predicted_reward(agent.context_model, agent.goal, agent.planned[None], agent.start_xy)
    assert after >= before  # gradient ascent from the policy's controls under the updated GP
    # The next context starts from the fitted model and the policy again.
    obs, _ = env.reset(seed=5)
    agent.reset(env.unwrapped.description, obs, seed=5)
    assert agent.context_model is agent.model
    np.testing.assert_allclose(agent.controls.unit_of(agent.act(obs)), policy_action.numpy(), atol=1e-6)


def test_the_gp_and_policy_are_cached(tmp_path, launch_env):
    config = tiny_config(policy_steps=5, cache_dir=tmp_path)
    trained, loaded = fit_then_load_from_cache(lambda: MBPOAgent(config), 20, 2, tmp_path,
                                               "mbpo/phyplan_Launch-v0/seed2-*.pt")
    obs, _ = launch_env.reset(seed=1)
    probe = torch.as_tensor(np.random.default_rng(0).uniform(-1, 1, (5, 2)))
    goals = torch.as_tensor(obs["goal"], dtype=torch.float64).expand(5, 2)
    np.testing.assert_allclose(loaded.model.mean(goals, probe), trained.model.mean(goals, probe))
    for agent in (trained, loaded):
        agent.reset(launch_env.unwrapped.description, obs, seed=1)
    np.testing.assert_allclose(loaded.act(obs)["controls"], trained.act(obs)["controls"])


@pytest.mark.parametrize("field, value", [("real_samples", 0), ("gp_fit_points", 0), ("policy_steps", 2.0),
                                          ("policy_learning_rate", -1e-3), ("adapt_steps", -1)])
def test_bad_config_values_are_named(field, value):
    with pytest.raises(ValueError, match=f"MBPOConfig.{field} must be"):
        MBPOConfig(**{field: value, "cache_dir": None})


def test_it_is_registered_and_runs_in_the_harness(tmp_path):
    assert_registered_and_runs_in_the_harness("mbpo", "MBPO", tiny_mbpo, 15, str(tmp_path))
