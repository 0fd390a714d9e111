"""The exact GPs of PhyPlan and the baselines: :class:`MaternGP`, its MAP fit :func:`fit_map`, and
:class:`ResidualGP`, the GP of reward residuals behind the GP-UCB correction (:mod:`~phyplan_agents.common.gp_ucb`).

:class:`ResidualGP` scales the residuals by their root mean square (floored), not by their spread,
which is undefined with one trial: with one trial the uncertainty away from it is then about the
size of the surprise that trial gave (``docs/phyplan.md``, "The GP correction"). MBPO's outcome GP
(``baselines/_gp.py``) builds on the same :class:`MaternGP` and :func:`fit_map`.
"""
from __future__ import annotations

import warnings

import gpytorch
import numpy as np
import torch
# The first torch optimiser of a process imports torch._dynamo (5-8 s): import it with the GPs, so that
# an agent pays it when it is built, not inside its first context's reasoning time (fit_map's Adam).
import torch._dynamo  # noqa: F401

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
