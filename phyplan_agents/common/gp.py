"""The exact GPs of PhyPlan and the baselines: the MAP fit :func:`map_hyperparameters` and the posterior
:class:`MaternPosterior` of a constant-mean, scaled ARD Matern-5/2 GP with Gaussian noise, in plain torch,
and :class:`ResidualGP`, the GP of reward residuals behind the GP-UCB correction
(:mod:`~phyplan_agents.common.gp_ucb`), on them. MBPO's outcome GP (``baselines/_gp.py``) is on them too.

The GP is the model, parametrisation, objective and optimiser of gpytorch's ``ExactGP`` that it
replaced, computed without gpytorch's per-call overhead (modules, lazy tensors, settings contexts),
which was nearly all of a fit's time on a handful of points (``docs/phyplan.md``, "The GP
correction"); ``tests/common/test_gp.py`` checks that the two agree, against the gpytorch reference
kept in ``benchmarks/gp_speed.py``.

:class:`ResidualGP` scales the residuals by their root mean square (floored), not by their spread,
which is undefined with one trial: with one trial the uncertainty away from it is then about the
size of the surprise that trial gave.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F

# The first torch optimiser of a process imports torch._dynamo (5-8 s): import it with the GPs, so that
# an agent that steps a torch.optim optimiser while it reasons (a baseline's adaptation) pays it when it
# is built, not inside its first context's reasoning time. (The MAP fit below uses LeanAdam.)
import torch._dynamo  # noqa: F401

from phyplan_agents.common.adam import LeanAdam

#: Smallest residual scale: below it a residual is within the reward's numerical noise.
MIN_RESIDUAL_SCALE = 1e-2

#: A Gamma prior's ``(concentration, rate)``.
GammaPrior = tuple[float, float]

# Small noise (the envs are deterministic) that still keeps the solve stable.
_NOISE_PRIOR: GammaPrior = (1.1, 20.0)


@dataclass(frozen=True)
class MaternPriors:
    """Gamma priors on a Matern GP's lengthscales (each), signal variance and noise variance, and the
    noise variance's floor.

    With a few points the marginal likelihood cannot pin the hyperparameters down (it drives the
    signal variance, and so a UCB's exploration bonus, to zero), so the priors choose them.
    """

    lengthscale: GammaPrior
    outputscale: GammaPrior
    noise: GammaPrior = _NOISE_PRIOR
    min_noise: float = 1e-5


class MaternValues(NamedTuple):
    """A Matern GP's hyperparameters in their own units."""

    noise: float
    constant: float
    outputscale: float
    lengthscale: torch.Tensor  # (d,)


@dataclass(frozen=True)
class MaternHyperparameters:
    """The unconstrained (raw) hyperparameters of a Matern GP and its priors.

    ``raw`` (3 + d,) holds the noise variance's, the constant mean's, the signal variance's and the d
    lengthscales', in that order (gpytorch's order of its parameters); each variance and lengthscale
    is ``softplus(raw)``, the noise variance plus ``priors.min_noise``, and the constant mean is its
    raw value.
    """

    priors: MaternPriors
    raw: torch.Tensor

    @classmethod
    def initial(cls, priors: MaternPriors, dims: int) -> MaternHyperparameters:
        """The optimiser's starting point: every raw value zero (unit-order lengthscales and signal)."""
        return cls(priors, torch.zeros(3 + dims, dtype=torch.float64))

    def values(self) -> MaternValues:
        positive = F.softplus(self.raw)
        return MaternValues(noise=float(positive[0]) + self.priors.min_noise, constant=float(self.raw[1]),
                            outputscale=float(positive[2]), lengthscale=positive[3:])


def _matern52(squared_differences: torch.Tensor, lengthscale: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The Matern-5/2 correlations ``(1 + u + u^2 / 3) exp(-u)``, ``u = sqrt(5) r``, of point pairs from
    their coordinate-wise squared differences (..., d), ``r`` their distance in lengthscales, and the
    correlations' derivatives with respect to ``r^2``, ``-5/6 (1 + u) exp(-u)``."""
    squared_distance = squared_differences @ lengthscale.pow(-2)
    # Floored before the root: a point's distance to itself keeps a finite gradient (zero) under autograd.
    scaled_distance = math.sqrt(5.0) * squared_distance.clamp_min(1e-30).sqrt()
    decay = torch.exp(-scaled_distance)
    return ((1.0 + scaled_distance + scaled_distance.square() / 3.0) * decay,
            -5.0 / 6.0 * (1.0 + scaled_distance) * decay)


def _squared_differences(x1: torch.Tensor, x2: torch.Tensor) -> torch.Tensor:
    """Coordinate-wise squared differences (m, n, d) between the rows of ``x1`` (m, d) and ``x2`` (n, d)."""
    return (x1[:, None, :] - x2[None, :, :]).square()


def matern52_correlation(x1: torch.Tensor, x2: torch.Tensor, lengthscale: torch.Tensor | float) -> torch.Tensor:
    """The Matern-5/2 correlations (m, n) between the rows of ``x1`` (m, d) and ``x2`` (n, d), at
    ``lengthscale`` (one per coordinate, or one for all)."""
    lengthscale = torch.as_tensor(lengthscale, dtype=x1.dtype).expand(x1.shape[-1])
    return _matern52(_squared_differences(x1, x2), lengthscale)[0]


def _noisy_covariance(values: MaternValues, correlation: torch.Tensor) -> torch.Tensor:
    """``K + noise I`` of the training points, from their Matern correlations (n, n)."""
    covariance = values.outputscale * correlation
    covariance.diagonal().add_(values.noise)
    return covariance


def _gamma_log_density_slope(value: torch.Tensor | float, prior: GammaPrior) -> torch.Tensor | float:
    """The derivative of a Gamma(concentration, rate) log density at ``value`` (each of its entries)."""
    concentration, rate = prior
    return (concentration - 1.0) / value - rate


def _log_posterior_gradient(hyperparameters: MaternHyperparameters, squared_differences: torch.Tensor,
                            y: torch.Tensor) -> torch.Tensor:
    """The gradient, with respect to the raw hyperparameters, of the log posterior per point
    ``(log N(y; constant, K + noise I) + log prior) / n`` of the targets ``y`` (n,) at the training
    points (their squared differences (n, n, d)); per point, so that a learning rate means the same
    whatever n.

    In closed form rather than by autograd, whose graph and backward pass cost several times the
    arithmetic at these sizes: with ``A = K + noise I`` and ``alpha = A^-1 (y - constant)``, the
    log likelihood's derivative is ``sum(alpha)`` for the constant and ``tr(W dA)`` for the rest,
    ``W = (alpha alpha^T - A^-1) / 2``.
    """
    priors, values = hyperparameters.priors, hyperparameters.values()
    correlation, correlation_slope = _matern52(squared_differences, values.lengthscale)
    precision = torch.cholesky_inverse(torch.linalg.cholesky(_noisy_covariance(values, correlation)))
    alpha = precision @ (y - values.constant)
    sensitivity = torch.outer(alpha, alpha).sub_(precision).mul_(0.5)
    noise_gradient = float(sensitivity.diagonal().sum()) + _gamma_log_density_slope(values.noise, priors.noise)
    outputscale_gradient = (float((sensitivity * correlation).sum())
                            + _gamma_log_density_slope(values.outputscale, priors.outputscale))
    # d r^2 / d lengthscale_k = -2 (x_ik - x_jk)^2 / lengthscale_k^3.
    kernel_slope = (sensitivity * correlation_slope).reshape(-1)
    lengthscale_gradient = ((kernel_slope @ squared_differences.reshape(len(kernel_slope), -1))
                            * (-2.0 * values.outputscale) * values.lengthscale.pow(-3)
                            + _gamma_log_density_slope(values.lengthscale, priors.lengthscale))
    # Through the parametrisation: softplus' = sigmoid for the variances and lengthscales; the
    # constant mean is its raw value. Python floats for the scalars: a torch op costs microseconds.
    raw_noise, _, raw_outputscale = hyperparameters.raw[:3].tolist()
    gradient = [noise_gradient * _sigmoid(raw_noise), float(alpha.sum()),
                outputscale_gradient * _sigmoid(raw_outputscale),
                *(lengthscale_gradient * torch.sigmoid(hyperparameters.raw[3:])).tolist()]
    return torch.tensor(gradient, dtype=torch.float64) / len(y)


def _sigmoid(value: float) -> float:
    """softplus' at a raw scalar."""
    return 1.0 / (1.0 + math.exp(-value))


def map_hyperparameters(x: torch.Tensor, y: torch.Tensor, priors: MaternPriors, iterations: int,
                        learning_rate: float) -> MaternHyperparameters:
    """The hyperparameters of a Matern GP of ``y`` (n,) at ``x`` (n, d), the constant mean's included,
    after ``iterations`` Adam steps on the log posterior per point from :meth:`MaternHyperparameters.initial`."""
    hyperparameters = MaternHyperparameters.initial(priors, x.shape[-1])
    squared_differences = _squared_differences(x, x)  # the points do not move: once, not per step
    optimiser = LeanAdam([(hyperparameters.raw, learning_rate)])
    for _ in range(iterations):
        hyperparameters.raw.grad = -_log_posterior_gradient(hyperparameters, squared_differences, y)  # Adam descends
        optimiser.step()
    return hyperparameters


class MaternPosterior:
    """The posterior of ``f`` given targets ``y`` (n,) at ``x`` (n, d), for a Matern GP
    ``y = f(x) + noise`` with fixed ``hyperparameters``.

    Factors ``K + noise I = L L^T`` and ``weights = (K + noise I)^-1 (y - constant)`` once.
    """

    def __init__(self, x: torch.Tensor, y: torch.Tensor, hyperparameters: MaternHyperparameters):
        self.x, self.y, self.hyperparameters = x, y, hyperparameters
        self._values = hyperparameters.values()
        correlation = matern52_correlation(x, x, self._values.lengthscale)
        self._cholesky = torch.linalg.cholesky(_noisy_covariance(self._values, correlation))
        self._weights = torch.cholesky_solve((y - self._values.constant)[:, None], self._cholesky)[:, 0]

    def _kernel(self, x1: torch.Tensor, x2: torch.Tensor) -> torch.Tensor:
        """The prior covariances (m, n) of the rows of ``x1`` (m, d) with those of ``x2`` (n, d)."""
        return self._values.outputscale * matern52_correlation(x1, x2, self._values.lengthscale)

    def mean(self, x: torch.Tensor) -> torch.Tensor:
        """The posterior mean of ``f`` at ``x`` (m, d), differentiable with respect to ``x``."""
        return self._values.constant + self._kernel(x, self.x) @ self._weights

    def mean_and_variance(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The posterior mean and variance of ``f`` (not of a noisy observation) at ``x`` (m, d)."""
        with torch.no_grad():
            cross = self._kernel(self.x, x)  # (n, m)
            whitened = torch.linalg.solve_triangular(self._cholesky, cross, upper=False)
            # Round-off can take a variance at a training point just below zero; the noise floor keeps
            # the true ones far above it.
            variance = (self._values.outputscale - whitened.square().sum(dim=0)).clamp_min(0.0)
            return self._values.constant + cross.T @ self._weights, variance


# Residuals on the unit cube: a lengthscale of ~0.1-0.2 of a control's range (rewards are sensitive:
# a few grid steps change them a lot) and unit-order signal variance.
RESIDUAL_PRIORS = MaternPriors(lengthscale=(3.0, 15.0), outputscale=(2.0, 2.0))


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
        targets = (y_t - self.offset) / self.scale
        self._posterior = MaternPosterior(
            x_t, targets, map_hyperparameters(x_t, targets, RESIDUAL_PRIORS, iterations, learning_rate))

    def predict(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and standard deviation of the residual (not of a noisy observation) at ``x`` (m, d)."""
        mean, variance = self._posterior.mean_and_variance(torch.as_tensor(np.asarray(x, dtype=float),
                                                                           dtype=torch.float64))
        return (mean * self.scale + self.offset).numpy(), (variance.sqrt() * self.scale).numpy()
