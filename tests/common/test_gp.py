"""GP reward correction: the residual GP fits, and GP-UCB terms per (context, construction) and for
one construction's controls in [-1, 1]."""
import numpy as np
import pytest
import torch

from phyplan_agents.common.gp import MIN_RESIDUAL_SCALE, ResidualGP
from phyplan_agents.common.gp_ucb import GPUCB, RewardCorrection

torch.set_num_threads(1)


def test_residual_gp_interpolates_its_points_and_is_unsure_away_from_them():
    x = np.linspace(0.0, 1.0, 8)[:, None]
    y = 0.2 * np.sin(6 * x[:, 0])
    gp = ResidualGP(x, y, iterations=60)
    mean, std = gp.predict(x)
    np.testing.assert_allclose(mean, y, atol=0.03)
    assert np.all(std < 0.05)
    _, far_std = gp.predict(np.array([[3.0]]))  # far outside the data: back to the prior
    assert far_std[0] > 3 * std.max()


def test_one_trial_gives_an_uncertainty_of_the_size_of_its_surprise():
    # With one point the spread of the residuals is undefined; the scale is the residual itself.
    for residual in (-0.3, -0.03):
        gp = ResidualGP(np.array([[0.5, 0.5]]), np.array([residual]))
        mean, std = gp.predict(np.array([[0.5, 0.5], [0.0, 1.0]]))
        np.testing.assert_allclose(mean, residual, atol=1e-3 + 0.05 * abs(residual))
        assert std[0] < 0.3 * abs(residual) < std[1] < 1.5 * abs(residual)
    tiny = ResidualGP(np.array([[0.5]]), np.array([1e-6]))
    assert tiny.scale == MIN_RESIDUAL_SCALE


def test_correction_is_per_construction_and_zero_before_any_trial():
    correction = RewardCorrection(beta_sqrt=0.5)
    points = np.array([[0.2, 0.3], [0.9, 0.9]])
    np.testing.assert_array_equal(correction.ucb_terms((12,), points), 0.0)
    correction.add((12,), points[0], real_reward=0.5, proxy_reward=0.9)
    assert correction.trials((12,)) == 1 and correction.trials((11,)) == 0
    np.testing.assert_array_equal(correction.ucb_terms((11,), points), 0.0)  # another construction: no data
    at_trial, away = correction.ucb_terms((12,), points)
    assert at_trial == pytest.approx(-0.4, abs=0.05)  # the residual where it was measured
    assert away > at_trial  # mu is the same offset everywhere, sigma grows away from the trial
    correction.reset()
    np.testing.assert_array_equal(correction.ucb_terms((12,), points), 0.0)


def test_ucb_adds_beta_sqrt_sigma_to_the_mean():
    x, residuals = np.array([[0.1], [0.4], [0.8]]), np.array([-0.1, 0.05, -0.2])
    greedy, optimistic = RewardCorrection(beta_sqrt=0.0), RewardCorrection(beta_sqrt=2.0)
    for correction in (greedy, optimistic):
        for point, residual in zip(x, residuals):
            correction.add((7, 13), point, real_reward=residual, proxy_reward=0.0)
    query = np.array([[0.1], [0.6], [1.0]])
    mean, std = ResidualGP(x, residuals, iterations=40).predict(query)  # the same fit (deterministic)
    np.testing.assert_allclose(greedy.ucb_terms((7, 13), query), mean, atol=1e-9)
    np.testing.assert_allclose(optimistic.ucb_terms((7, 13), query), mean + 2.0 * std, atol=1e-9)


def test_a_construction_without_controls_is_corrected_by_its_mean_residual():
    correction = RewardCorrection()
    for real in (0.1, 0.3):
        correction.add((0,), np.zeros(0), real_reward=real, proxy_reward=0.0)
    np.testing.assert_allclose(correction.ucb_terms((0,), np.zeros((3, 0))), 0.2)


def test_negative_beta_is_rejected():
    with pytest.raises(ValueError, match="beta_sqrt"):
        RewardCorrection(beta_sqrt=-1.0)


def test_gp_ucb_is_the_model_before_any_trial_then_corrects_and_explores():
    construction = (12,)  # any construction: the correction only keys its GP by it
    ucb = GPUCB(beta_sqrt=0.5, iterations=20)
    ucb.reset(construction)
    candidates = np.array([[0.0, 0.0], [0.05, 0.0], [0.9, 0.9]])
    model = np.array([0.2, 0.1, 0.0])
    np.testing.assert_array_equal(ucb.scores(candidates, model), model)
    ucb.add(candidates[0], real_reward=-0.3, model_reward=0.2)  # the model was 0.5 too optimistic here
    scores = ucb.scores(candidates, model)
    assert scores[0] < model[0] - 0.2  # corrected where it was observed
    bonus = scores - model
    assert bonus[2] > bonus[1] + 0.05  # farther from the tried controls: more uncertainty, more bonus
    ucb.reset(construction)
    np.testing.assert_array_equal(ucb.scores(candidates, model), model)
    with pytest.raises(ValueError, match="beta_sqrt must be >= 0, got -1"):
        GPUCB(beta_sqrt=-1, iterations=20)
