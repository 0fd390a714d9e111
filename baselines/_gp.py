"""The exact GP behind MBPO's outcome model: ``y = f(x) + noise``, ``f ~ GP(constant, ARD Matern-5/2)``.

The hyperparameters are the maximum a posteriori marginal likelihood ones
(:func:`~phyplan_agents.common.gp.map_hyperparameters`) and the posterior is
:class:`~phyplan_agents.common.gp.MaternPosterior`: the plain-torch GP of the residual GP behind the
GP-UCB correction (DQN, PPO, PhyPlan; ``phyplan_agents.common.gp.ResidualGP``). This one differs in
what MBPO needs of it: standardised targets, a mean that is differentiable in the inputs and cheap
to evaluate hundreds of times per trial, conditioning on a context's trials without refitting, and
saving to the model cache.
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import torch

from phyplan_agents.common.gp import MaternHyperparameters, MaternPosterior, MaternPriors, map_hyperparameters

# Weak priors for standardised targets and inputs of order one (controls in [-1, 1]); they matter
# for the first trials of a context, when the marginal likelihood alone is degenerate.
LENGTHSCALE_PRIOR = (3.0, 3.0)
OUTPUTSCALE_PRIOR = (2.0, 1.0)
#: MBPO's priors; the noise prior is the default one (Gamma(1.1, 20)), and the noise floor lower than
#: the residual GP's.
PRIORS = MaternPriors(LENGTHSCALE_PRIOR, OUTPUTSCALE_PRIOR, min_noise=1e-6)


class ExactGP:
    """A fitted one-output exact GP over inputs ``x`` (n, d) with targets ``y`` (n,).

    Targets are standardised internally; :meth:`mean` and :meth:`predict` answer in the original
    units. Build one with :meth:`fit` (optimises the hyperparameters) or :meth:`from_state`
    (restores a fitted one without optimising).

    :param posterior: the posterior of ``f`` given the standardised targets.
    :param y_offset: the targets' offset: ``y = standardised * y_scale + y_offset``.
    :param y_scale: the targets' scale.
    """

    def __init__(self, posterior: MaternPosterior, y_offset: float, y_scale: float):
        self._posterior, self._y_offset, self._y_scale = posterior, y_offset, y_scale

    @classmethod
    def fit(cls, x: np.ndarray | torch.Tensor, y: np.ndarray | torch.Tensor, iterations: int = 100,
            learning_rate: float = 0.1) -> ExactGP:
        """Fit the hyperparameters to ``(x, y)`` by ``iterations`` Adam steps on the log posterior."""
        x, y = _as_inputs(x), _as_targets(y)
        if len(x) != len(y) or len(x) == 0:
            raise ValueError(f"need as many targets as inputs (at least one), got {len(x)} inputs, {len(y)} targets")
        if iterations < 0:
            raise ValueError(f"iterations must be >= 0, got {iterations!r}")
        spread = float(y.std()) if len(y) > 1 else 0.0
        y_offset, y_scale = float(y.mean()), spread if spread > 1e-9 else 1.0
        standardised = (y - y_offset) / y_scale
        hyperparameters = map_hyperparameters(x, standardised, PRIORS, iterations, learning_rate)
        return cls(MaternPosterior(x, standardised, hyperparameters), y_offset, y_scale)

    @property
    def num_points(self) -> int:
        return len(self._posterior.y)

    def mean(self, x: torch.Tensor) -> torch.Tensor:
        """The posterior mean of ``f`` at ``x`` (m, d), differentiable with respect to ``x``."""
        return self._posterior.mean(x.double()) * self._y_scale + self._y_offset

    def predict(self, x: np.ndarray | torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
        """The posterior mean and standard deviation of ``f`` (not of a noisy observation) at ``x``."""
        mean, variance = self._posterior.mean_and_variance(_as_inputs(x))
        return (mean * self._y_scale + self._y_offset).numpy(), (variance.sqrt() * self._y_scale).numpy()

    def conditioned_on(self, x: np.ndarray | torch.Tensor, y: np.ndarray | torch.Tensor) -> ExactGP:
        """A GP that has also seen ``(x, y)``, with these hyperparameters and target scaling (no
        optimisation); this one is unchanged."""
        posterior = self._posterior
        standardised = (_as_targets(y) - self._y_offset) / self._y_scale
        return ExactGP(MaternPosterior(torch.cat([posterior.x, _as_inputs(x)]), torch.cat([posterior.y, standardised]),
                                       posterior.hyperparameters), self._y_offset, self._y_scale)

    def state(self) -> dict[str, Any]:
        """Everything :meth:`from_state` needs (tensors, floats and tuples; ``torch.save`` it)."""
        posterior = self._posterior
        return {"x": posterior.x, "standardised_y": posterior.y, "y_offset": self._y_offset, "y_scale": self._y_scale,
                "raw_hyperparameters": posterior.hyperparameters.raw,
                "priors": dataclasses.asdict(posterior.hyperparameters.priors)}

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> ExactGP:
        hyperparameters = MaternHyperparameters(MaternPriors(**state["priors"]), state["raw_hyperparameters"])
        return cls(MaternPosterior(state["x"], state["standardised_y"], hyperparameters), state["y_offset"],
                   state["y_scale"])


def _as_inputs(x: np.ndarray | torch.Tensor) -> torch.Tensor:
    x = torch.as_tensor(x, dtype=torch.float64)
    if x.ndim != 2:
        raise ValueError(f"GP inputs must be a 2-d (points, features) array, got shape {tuple(x.shape)}")
    return x


def _as_targets(y: np.ndarray | torch.Tensor) -> torch.Tensor:
    return torch.as_tensor(y, dtype=torch.float64).reshape(-1)
