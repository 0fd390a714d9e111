"""The exact GP behind MBPO's outcome model: ``y = f(x) + noise``, ``f ~ GP(constant, ARD Matern-5/2)``.

Hyperparameters come from maximum a posteriori marginal likelihood (gpytorch); the posterior is then
computed here. The residual GP of the GP-UCB correction (DQN, PPO, PhyPlan) is
``phyplan_agents.common.gp.ResidualGP``, on the same :class:`MaternGP` and :func:`fit_map`; this one
differs in what MBPO needs of it: a mean that is differentiable in the inputs and cheap to evaluate
hundreds of times per trial, conditioning on a context's trials without refitting, and saving to
the model cache.
"""
from __future__ import annotations

from typing import Any

import gpytorch
import numpy as np
import torch

from phyplan_agents.common.gp import MaternGP, fit_map


# Weak priors for standardised targets and inputs of order one (controls in [-1, 1]); they matter
# for the first trials of a context, when the marginal likelihood alone is degenerate.
LENGTHSCALE_PRIOR = (3.0, 3.0)
OUTPUTSCALE_PRIOR = (2.0, 1.0)


class ExactGP:
    """A fitted one-output exact GP over inputs ``x`` (n, d) with targets ``y`` (n,).

    Targets are standardised internally; :meth:`mean` and :meth:`predict` answer in the original
    units. Build one with :meth:`fit` (optimises the hyperparameters) or :meth:`from_state`
    (restores a fitted one without optimising).
    """

    def __init__(self, x: torch.Tensor, y: torch.Tensor, y_offset: float, y_scale: float):
        self._y_offset, self._y_scale = y_offset, y_scale
        self._likelihood = gpytorch.likelihoods.GaussianLikelihood(
            noise_prior=gpytorch.priors.GammaPrior(1.1, 20.0),
            noise_constraint=gpytorch.constraints.GreaterThan(1e-6))
        self._model = MaternGP(x, (y - y_offset) / y_scale, self._likelihood, LENGTHSCALE_PRIOR,
                               OUTPUTSCALE_PRIOR).double()  # the likelihood too

    @classmethod
    def fit(cls, x: np.ndarray | torch.Tensor, y: np.ndarray | torch.Tensor, iterations: int = 100,
            learning_rate: float = 0.1) -> ExactGP:
        """Fit the hyperparameters to ``(x, y)`` by ``iterations`` Adam steps on the log posterior."""
        x, y = _as_inputs(x), torch.as_tensor(y, dtype=torch.float64).reshape(-1)
        if len(x) != len(y) or len(x) == 0:
            raise ValueError(f"need as many targets as inputs (at least one), got {len(x)} inputs, {len(y)} targets")
        if iterations < 0:
            raise ValueError(f"iterations must be >= 0, got {iterations!r}")
        spread = float(y.std()) if len(y) > 1 else 0.0
        gp = cls(x, y, y_offset=float(y.mean()), y_scale=spread if spread > 1e-9 else 1.0)
        fit_map(gp._model, iterations, learning_rate)
        gp._freeze()
        return gp

    def _freeze(self) -> None:
        """Fix the hyperparameters and precompute the posterior: ``K + noise I = L L^T`` and
        ``alpha = (K + noise I)^-1 (y - c)``."""
        model = self._model
        model.eval()  # and its likelihood, a submodule
        for parameter in model.parameters():
            # Callers differentiate through the mean with respect to the inputs only (MBPO's policy).
            parameter.requires_grad_(False)
        x, y = model.train_inputs[0], model.train_targets
        covariance = model.covar_module(x).to_dense() + model.likelihood.noise * torch.eye(len(x), dtype=x.dtype)
        self._cholesky = torch.linalg.cholesky(covariance)
        self._alpha = torch.cholesky_solve((y - model.mean_module.constant)[:, None], self._cholesky)[:, 0]

    @property
    def num_points(self) -> int:
        return len(self._model.train_targets)

    # The posterior is computed here rather than by gpytorch's prediction strategy, which rebuilds the
    # joint train/test kernel on every call: MBPO evaluates the mean hundreds of times per trial.
    def mean(self, x: torch.Tensor) -> torch.Tensor:
        """The posterior mean of ``f`` at ``x`` (m, d), differentiable with respect to ``x``."""
        model = self._model
        cross = model.covar_module(x.double(), model.train_inputs[0]).to_dense()
        return (model.mean_module.constant + cross @ self._alpha) * self._y_scale + self._y_offset

    def predict(self, x: np.ndarray | torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
        """The posterior mean and standard deviation of ``f`` (not of a noisy observation) at ``x``."""
        x = _as_inputs(x)
        model = self._model
        with torch.no_grad():
            cross = model.covar_module(model.train_inputs[0], x).to_dense()
            whitened = torch.linalg.solve_triangular(self._cholesky, cross, upper=False)
            variance = model.covar_module(x, diag=True) - (whitened ** 2).sum(dim=0)
            mean = model.mean_module.constant + cross.T @ self._alpha
        return ((mean * self._y_scale + self._y_offset).numpy(),
                (variance.clamp_min(0.0).sqrt() * self._y_scale).numpy())

    def conditioned_on(self, x: np.ndarray | torch.Tensor, y: np.ndarray | torch.Tensor) -> ExactGP:
        """A GP that has also seen ``(x, y)``, with these hyperparameters (no optimisation); this one is unchanged."""
        x, y = _as_inputs(x), torch.as_tensor(y, dtype=torch.float64).reshape(-1)
        state = self.state()
        return ExactGP.from_state({**state, "x": torch.cat([state["x"], x]), "y": torch.cat([state["y"], y])})

    def state(self) -> dict[str, Any]:
        """Everything :meth:`from_state` needs (tensors and floats; ``torch.save`` it)."""
        model = self._model
        return {"x": model.train_inputs[0], "y": model.train_targets * self._y_scale + self._y_offset,
                "y_offset": self._y_offset, "y_scale": self._y_scale, "parameters": model.state_dict()}

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> ExactGP:
        gp = cls(state["x"], state["y"], state["y_offset"], state["y_scale"])
        gp._model.load_state_dict(state["parameters"])
        gp._freeze()
        return gp


def _as_inputs(x: np.ndarray | torch.Tensor) -> torch.Tensor:
    x = torch.as_tensor(x, dtype=torch.float64)
    if x.ndim != 2:
        raise ValueError(f"GP inputs must be a 2-d (points, features) array, got shape {tuple(x.shape)}")
    return x
