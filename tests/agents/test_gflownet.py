"""GFlowNet over constructions: valid masks, exact log-probabilities, and sampling proportional to exp(beta R)."""
import numpy as np
import pytest
import torch

from phyplan_agents.phyplan.planning import ConstructionGFlowNet, GFlowNetConfig, train_gflownet
from phyplan_envs.description import ConstructionSpace

torch.set_num_threads(1)


def test_policy_samples_valid_constructions_and_its_probabilities_sum_to_one():
    space = ConstructionSpace((4, 4, 3), n_slots=2)
    model = ConstructionGFlowNet(space, hidden=16)
    constructions, probabilities = model.distribution()
    assert probabilities.sum() == pytest.approx(1.0, abs=1e-5)
    samples, log_q = model.sample(500, np.random.default_rng(0), exploration=0.3)
    assert all(space.is_valid(c) for c in samples)
    assert np.all(log_q < 0)
    top, top_probabilities = model.top_k(3)
    assert list(top_probabilities) == sorted(probabilities, reverse=True)[:3]


def _target_and_reward(seed: int):
    space = ConstructionSpace((5, 5, 2), n_slots=2)
    constructions = space.enumerate()
    table = dict(zip(map(tuple, constructions), np.random.default_rng(seed).random(len(constructions))))
    beta = GFlowNetConfig().beta
    target = np.exp(beta * np.array([table[tuple(c)] for c in constructions]))
    return space, target / target.sum(), lambda batch: np.array([table[tuple(c)] for c in batch])


@pytest.mark.parametrize("objective, tolerance", [("tb", 0.05), ("fm", 0.1)])
def test_learned_distribution_matches_the_transformed_reward(objective, tolerance):
    space, target, reward = _target_and_reward(seed=1)
    model = train_gflownet(space, reward, GFlowNetConfig(objective=objective, steps=200), seed=0)
    _, probabilities = model.distribution()
    total_variation = 0.5 * np.abs(probabilities - target).sum()
    assert total_variation < tolerance
    if objective == "tb":
        assert model.log_z.item() == pytest.approx(np.log(np.exp(4.0 * reward(space.enumerate())).sum()), abs=0.1)


def test_reward_is_asked_once_per_round_and_steps_are_reported():
    space, _, reward = _target_and_reward(seed=2)
    asked, steps = [], []
    train_gflownet(space, lambda batch: asked.append(len(batch)) or reward(batch),
                   GFlowNetConfig(steps=20, batch_size=8, rounds=4), on_step=lambda step, model: steps.append(step))
    assert asked == [5 * 8] * 4 and steps == list(range(20))


@pytest.mark.parametrize("objective", ["tb", "fm"])
def test_a_slice_of_encoded_trajectories_gives_the_loss_of_its_constructions(objective):
    space = ConstructionSpace((4, 4, 3), n_slots=2)
    model = ConstructionGFlowNet(space, hidden=16)
    samples, _ = model.sample(40, np.random.default_rng(0), exploration=0.5)
    log_rewards = torch.linspace(-1.0, 1.0, 10)
    sliced = model.loss(model.trajectories(samples)[10:20], log_rewards, objective)
    assert torch.equal(sliced, model.loss(samples[10:20], log_rewards, objective))
