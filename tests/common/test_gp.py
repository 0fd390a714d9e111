"""GP reward correction: the plain-torch GP against gpytorch's, the residual GP fits, and GP-UCB terms
per (context, construction) and for one construction's controls in [-1, 1]."""
import numpy as np
import pytest
import torch

from baselines._gp import PRIORS as MBPO_PRIORS
from phyplan_agents.common.gp import (MIN_RESIDUAL_SCALE, RESIDUAL_PRIORS, MaternPosterior, MaternPriors,
                                      ResidualGP, map_hyperparameters)
from phyplan_agents.common.gp_ucb import GPUCB, RewardCorrection

torch.set_num_threads(1)


def _fit_both(x: torch.Tensor, y: torch.Tensor, priors: MaternPriors, queries: torch.Tensor
              ) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor], tuple, tuple]:
    """The fitted hyperparameters, then the posterior mean and variance at ``queries``, of the torch
    GP and of the gpytorch reference (40 Adam steps, lr 0.1, as the residual GP)."""
    pytest.importorskip("gpytorch", reason="the gpytorch reference needs gpytorch (the test extra)")
    from benchmarks.gp_speed import GpytorchResidualGP
    reference = GpytorchResidualGP(x, y, priors, iterations=40, learning_rate=0.1)
    fitted = map_hyperparameters(x, y, priors, iterations=40, learning_rate=0.1)
    ours = {name: torch.as_tensor(value, dtype=torch.float64) for name, value in fitted.values()._asdict().items()}
    return (ours, reference.hyperparameters(), MaternPosterior(x, y, fitted).mean_and_variance(queries),
            reference.mean_and_variance(queries))


@pytest.mark.parametrize("priors", [RESIDUAL_PRIORS, MBPO_PRIORS], ids=["residual", "mbpo"])
def test_the_torch_gp_fits_and_predicts_as_gpytorchs_up_to_round_off(priors):
    # Uncentred targets: centred pairs are the next test's.
    rng = np.random.default_rng(0)
    for points in range(1, 7):
        dims = int(rng.integers(2, 11))
        x, y = torch.as_tensor(rng.uniform(size=(points, dims))), torch.as_tensor(rng.normal(size=points))
        queries = torch.cat([torch.as_tensor(rng.uniform(size=(200, dims))), x])  # the trials' own controls too
        ours, reference, (mean, variance), (reference_mean, reference_variance) = _fit_both(x, y, priors, queries)
        for name, value in reference.items():
            torch.testing.assert_close(ours[name], value, rtol=1e-8, atol=0.0, msg=f"{name}, {points} points")
        torch.testing.assert_close(mean, reference_mean, rtol=0.0, atol=1e-8)
        torch.testing.assert_close(variance, reference_variance, rtol=1e-8, atol=1e-12)


def test_two_centred_trials_agree_up_to_the_constant_means_round_off():
    # Two centred targets (a, -a), as ResidualGP standardises two trials, zero the constant mean's
    # gradient at the start but for round-off; Adam's normalised steps grow it to the learning rate's
    # size, and the constant settles within 0.01 of zero, of either sign. gpytorch with float32 instead of
    # float64 constants differs from itself as much (docs/phyplan.md, "The GP correction").
    rng = np.random.default_rng(1)
    for _ in range(6):
        dims = int(rng.integers(2, 11))
        x, y = torch.as_tensor(rng.uniform(size=(2, dims))), torch.tensor([1.0, -1.0], dtype=torch.float64)
        queries = torch.cat([torch.as_tensor(rng.uniform(size=(200, dims))), x])
        ours, reference, (mean, variance), (reference_mean, reference_variance) = _fit_both(x, y, RESIDUAL_PRIORS,
                                                                                             queries)
        assert abs(float(ours["constant"])) < 0.02 and abs(float(reference["constant"])) < 0.02
        for name in ("lengthscale", "outputscale", "noise"):
            torch.testing.assert_close(ours[name], reference[name], rtol=1e-3, atol=0.0)
        torch.testing.assert_close(mean, reference_mean, rtol=0.0, atol=0.03)
        torch.testing.assert_close(variance, reference_variance, rtol=1e-3, atol=0.0)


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
