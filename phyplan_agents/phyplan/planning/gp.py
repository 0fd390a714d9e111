"""GP reward correction (docs/algorithms.md section 3, paper section 5): ``R~ = R_proxy + mu + beta^(1/2) sigma``.

The discrepancy ``Delta r = R_real - R_proxy`` of one construction in one context is modelled by an
exact GP over that construction's used controls, normalised to the unit cube. :class:`RewardCorrection`
keeps one such GP per construction of the context being played and refits it after every real
trial; the MCTS adds its GP-UCB term to every proxy reward it sees.

Why not ``baselines/_gp.py``: it lives in ``baselines`` (PhyPlan may not import from there), and it
standardises the residuals by their spread, which is undefined with one trial; it then takes a scale
of 1 reward unit, so the first correction's bonus is 0.2-0.7 reward units, collapsing to ~0.02 at the
second trial. Here the scale is the residuals' root mean square (floored), so with one trial the
uncertainty away from it is about the size of the surprise that trial gave.
"""
from __future__ import annotations

import warnings

import gpytorch
import numpy as np
import torch

#: Smallest residual scale: below it a residual is within the reward's numerical noise.
MIN_RESIDUAL_SCALE = 1e-2
# Cholesky up to this many points: gpytorch's default (800) switches to approximate conjugate
# gradients, which are slower and noisier than an exact solve at the sizes used (<= a few 1000).
_MAX_CHOLESKY_SIZE = 10_000


class MaternGP(gpytorch.models.ExactGP):
    """Constant mean, scaled ARD Matern-5/2 kernel, Gamma priors on the lengthscale and the signal
    variance (``(concentration, rate)`` pairs), for standardised targets.

    With a few points the marginal likelihood cannot pin the hyperparameters down (it drives the
    signal variance, and so a UCB's exploration bonus, to zero), so the priors choose them.
    """

    def __init__(self, x: torch.Tensor, y: torch.Tensor, likelihood: gpytorch.likelihoods.GaussianLikelihood,
                 lengthscale_prior: tuple[float, float], outputscale_prior: tuple[float, float]):
        super().__init__(x, y, likelihood)
        self.mean_module = gpytorch.means.ConstantMean()
        matern = gpytorch.kernels.MaternKernel(nu=2.5, ard_num_dims=x.shape[-1],
                                               lengthscale_prior=gpytorch.priors.GammaPrior(*lengthscale_prior))
        self.covar_module = gpytorch.kernels.ScaleKernel(matern,
                                                         outputscale_prior=gpytorch.priors.GammaPrior(*outputscale_prior))

    def forward(self, x: torch.Tensor) -> gpytorch.distributions.MultivariateNormal:
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))


def fit_map(model: gpytorch.models.ExactGP, iterations: int, learning_rate: float) -> None:
    """Fit an exact GP's hyperparameters (its likelihood's included) to its training data by
    ``iterations`` Adam steps on the log posterior (marginal likelihood plus the priors), then put it
    in evaluation mode."""
    model.train()
    objective = gpytorch.mlls.ExactMarginalLogLikelihood(model.likelihood, model)
    optimiser = torch.optim.Adam(model.parameters(), lr=learning_rate)  # the likelihood is a submodule
    with gpytorch.settings.max_cholesky_size(_MAX_CHOLESKY_SIZE):
        for _ in range(iterations):
            optimiser.zero_grad()
            loss = -objective(model(*model.train_inputs), model.train_targets)
            loss.backward()
            optimiser.step()
    model.eval()


# Residuals on the unit cube: a lengthscale of ~0.1-0.2 of a control's range (rewards are sensitive:
# a few grid steps change them a lot) and unit-order signal variance; the small noise (the env is
# deterministic) keeps the solve stable.
RESIDUAL_LENGTHSCALE_PRIOR = (3.0, 15.0)
RESIDUAL_OUTPUTSCALE_PRIOR = (2.0, 2.0)


class ResidualGP:
    """An exact GP of residuals ``y`` (n,) at unit-cube controls ``x`` (n, d), fitted on construction.

    Targets are shifted by their mean and scaled by their root mean square (at least
    :data:`MIN_RESIDUAL_SCALE`); :meth:`predict` answers in reward units.

    :param x: normalised controls of the trials, (n, d) in [0, 1].
    :param y: their residuals ``R_real - R_proxy``.
    :param iterations: Adam steps on the log posterior of the hyperparameters.
    """

    def __init__(self, x: np.ndarray, y: np.ndarray, iterations: int = 40, learning_rate: float = 0.1):
        x_t = torch.as_tensor(np.asarray(x, dtype=float).reshape(len(y), -1), dtype=torch.float64)
        y_t = torch.as_tensor(np.asarray(y, dtype=float), dtype=torch.float64)
        self.offset = float(y_t.mean())
        self.scale = max(float(y_t.square().mean().sqrt()), MIN_RESIDUAL_SCALE)
        self._likelihood = gpytorch.likelihoods.GaussianLikelihood(
            noise_prior=gpytorch.priors.GammaPrior(1.1, 20.0), noise_constraint=gpytorch.constraints.GreaterThan(1e-5))
        self._model = MaternGP(x_t, (y_t - self.offset) / self.scale, self._likelihood,
                               RESIDUAL_LENGTHSCALE_PRIOR, RESIDUAL_OUTPUTSCALE_PRIOR).double()
        fit_map(self._model, iterations, learning_rate)

    def predict(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and standard deviation of the residual (not of a noisy observation) at ``x`` (m, d)."""
        x_t = torch.as_tensor(np.asarray(x, dtype=float), dtype=torch.float64)
        with torch.no_grad(), gpytorch.settings.fast_pred_var(), warnings.catch_warnings():
            # Predicting at a trial's own controls is intended (record_trial does): not a forgotten train().
            warnings.simplefilter("ignore", gpytorch.utils.warnings.GPInputWarning)
            posterior = self._model(x_t)
            mean, std = posterior.mean, posterior.variance.clamp_min(0.0).sqrt()
        return (mean * self.scale + self.offset).numpy(), (std * self.scale).numpy()


class RewardCorrection:
    """The GP-UCB corrections of one context: one :class:`ResidualGP` per construction tried.

    :param beta_sqrt: the exploration weight beta^(1/2) on the GP's standard deviation (paper: 0.5).
    :param iterations: Adam steps of each refit.
    """

    def __init__(self, beta_sqrt: float = 0.5, iterations: int = 40):
        if not beta_sqrt >= 0:
            raise ValueError(f"beta_sqrt must be >= 0, got {beta_sqrt!r}")
        self.beta_sqrt = beta_sqrt
        self.iterations = iterations
        self._trials: dict[tuple[int, ...], tuple[list[np.ndarray], list[float]]] = {}
        self._gps: dict[tuple[int, ...], ResidualGP] = {}

    def reset(self) -> None:
        """Forget the previous context's trials."""
        self._trials.clear()
        self._gps.clear()

    def trials(self, construction: tuple[int, ...]) -> int:
        """How many real trials of ``construction`` the correction has seen in this context."""
        return len(self._trials.get(construction, ([], []))[1])

    def add(self, construction: tuple[int, ...], unit_controls: np.ndarray, real_reward: float,
            proxy_reward: float) -> None:
        """Record a real trial of ``construction`` and refit its GP on all of its trials so far."""
        points, residuals = self._trials.setdefault(construction, ([], []))
        points.append(np.asarray(unit_controls, dtype=float))
        residuals.append(float(real_reward) - float(proxy_reward))
        if points[0].size:  # a construction without controls has one residual, no function of them
            self._gps[construction] = ResidualGP(np.stack(points), np.array(residuals), self.iterations)

    def ucb_terms(self, construction: tuple[int, ...], unit_controls: np.ndarray) -> np.ndarray:
        """``mu + beta^(1/2) sigma`` at ``unit_controls`` (m, d); zeros for a construction not tried yet."""
        if construction not in self._trials:
            return np.zeros(len(unit_controls))
        gp = self._gps.get(construction)
        if gp is None:
            return np.full(len(unit_controls), np.mean(self._trials[construction][1]))
        mean, std = gp.predict(unit_controls)
        return mean + self.beta_sqrt * std
