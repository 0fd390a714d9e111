"""The GP-UCB correction (docs/algorithms.md section 3, paper section 5): ``R~ = R_model + mu + beta^(1/2) sigma``.

The discrepancy ``Delta r = R_real - R_model`` of one construction in one context is modelled by a
:class:`~phyplan_agents.common.gp.ResidualGP` over that construction's used controls; the GP is
refitted after every real trial. :class:`RewardCorrection` keeps one per construction of the context
being played (PhyPlan, whose model is its proxy); :class:`GPUCB` is the same correction for one
construction with controls in [-1, 1] (DQN, whose model is its Q network, and PPO, which has none).

:class:`ScatterAwareCorrection` is the same GP-UCB rule on a residual model that knows how much a
trial's reward scatters: where the execution error alone may turn a predicted success into a miss
(a knife-edge plan), one miss is mostly noise and moves the correction little; where the model
predicts the reward firmly, a miss is evidence against it (``docs/phyplan.md``, "Adaptation and
robustness").
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import ClassVar

import numpy as np
import torch

from phyplan_agents.common.checks import check_numbers
from phyplan_agents.common.gp import ResidualGP, matern52_correlation

#: ``predict(unit_controls (m, d)) -> (mean (m,), standard deviation (m,))`` of a construction's residual.
ResidualPredictor = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


class RewardCorrection:
    """The GP-UCB corrections of one context: one :class:`~phyplan_agents.common.gp.ResidualGP` per
    construction tried, over its used controls on the unit cube (PhyPlan's MCTS adds its terms to
    every proxy reward it sees).

    :param beta_sqrt: the exploration weight beta^(1/2) on the GP's standard deviation (paper: 0.5).
    :param iterations: Adam steps of each refit.
    """

    #: Whether :meth:`add` reads a trial's predicted reward scatter (the paper's GP fits its own noise).
    needs_scatter: ClassVar[bool] = False

    def __init__(self, beta_sqrt: float = 0.5, iterations: int = 40):
        if not beta_sqrt >= 0:
            raise ValueError(f"beta_sqrt must be >= 0, got {beta_sqrt!r}")
        self.beta_sqrt = beta_sqrt
        self.iterations = iterations
        self._trials: dict[tuple[int, ...], tuple[list[np.ndarray], list[float], list[float]]] = {}
        self._models: dict[tuple[int, ...], ResidualPredictor] = {}

    def reset(self) -> None:
        """Forget the previous context's trials."""
        self._trials.clear()
        self._models.clear()

    def trials(self, construction: tuple[int, ...]) -> int:
        """How many real trials of ``construction`` the correction has seen in this context."""
        return len(self._trials.get(construction, ([], [], []))[1])

    def add(self, construction: tuple[int, ...], unit_controls: np.ndarray, real_reward: float,
            proxy_reward: float, scatter: float = 0.0) -> None:
        """Record a real trial of ``construction`` and refit its residual model on all of its trials so far.

        :param scatter: the standard deviation of the trial's reward that the model predicts under
            the execution error (read where :attr:`needs_scatter`; the paper's GP fits its own noise).
        """
        if not (np.isfinite(scatter) and scatter >= 0):
            raise ValueError(f"a reward scatter is a finite number >= 0, got {scatter!r}")
        points, residuals, scatters = self._trials.setdefault(construction, ([], [], []))
        points.append(np.asarray(unit_controls, dtype=float))
        residuals.append(float(real_reward) - float(proxy_reward))
        scatters.append(float(scatter))
        self._models[construction] = self._fit(np.stack(points), np.array(residuals), np.array(scatters))

    def _fit(self, points: np.ndarray, residuals: np.ndarray, scatters: np.ndarray) -> ResidualPredictor:
        """The paper's GP of the residuals (``scatters`` unused); a construction without controls has
        residuals, no function of them: their mean, without a spread."""
        if not points[0].size:
            return lambda unit_controls: (np.full(len(unit_controls), np.mean(residuals)), np.zeros(len(unit_controls)))
        return ResidualGP(points, residuals, self.iterations).predict

    def ucb_terms(self, construction: tuple[int, ...], unit_controls: np.ndarray) -> np.ndarray:
        """``mu + beta^(1/2) sigma`` at ``unit_controls`` (m, d); zeros for a construction not tried yet."""
        if construction not in self._models:
            return np.zeros(len(unit_controls))
        mean, std = self._models[construction](unit_controls)
        return mean + self.beta_sqrt * std


@dataclasses.dataclass(frozen=True)
class ResidualPrior:
    """The prior of a construction's reward residuals ``b + f(u) + e`` in :class:`ScatterAwareCorrection`.

    ``b`` is a shift shared by the construction's actions (a model error that holds over its
    range), ``f`` a smooth Matern-5/2 function of the unit controls ``u`` (what the model gets wrong
    near one action), ``e`` the trial's own scatter: its standard deviation is the scatter the model
    predicts for that action under the execution error, with ``noise`` added in quadrature (what the
    model does not predict of it: the physics' variation, the perception). Fixed, not fitted: a
    marginal likelihood of one to five trials explains a noisy miss as signal.

    :param shift: standard deviation of ``b`` (reward units).
    :param local: standard deviation of ``f``.
    :param lengthscale: ``f``'s lengthscale, as a fraction of each control's range.
    :param noise: the floor of every trial's scatter.
    """

    shift: float = 0.15
    local: float = 0.2
    lengthscale: float = 0.15
    noise: float = 0.05

    def __post_init__(self):
        fields = ("shift", "local", "lengthscale", "noise")
        check_numbers(self, positive=fields, finite=fields)

    def covariance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Prior covariance (n, m) of ``b + f`` between unit controls ``a`` (n, d) and ``b`` (m, d)."""
        correlation = matern52_correlation(torch.as_tensor(a, dtype=torch.float64),
                                           torch.as_tensor(b, dtype=torch.float64), self.lengthscale)
        return self.shift ** 2 + self.local ** 2 * correlation.numpy()


class ScatterAwareCorrection(RewardCorrection):
    """GP-UCB on residuals whose per-trial noise is the reward scatter the model predicts (:class:`ResidualPrior`).

    The posterior of ``b + f`` at a trial's controls moves toward that trial's residual by
    ``prior / (prior + scatter^2 + noise^2)``: a knife-edge action, whose predicted reward may be
    anything between a miss and a hit under the declared execution error, teaches little from one
    miss; an action the model predicts firmly teaches almost its whole residual. Without a declared
    execution error every scatter is 0 and the noise floor alone weighs the trials. A construction
    not tried yet is predicted the shift all the context's trials suggest (:meth:`context_shift`).

    :param beta_sqrt: the exploration weight beta^(1/2) on the posterior's standard deviation.
    :param prior: the residuals' prior.
    """

    needs_scatter = True

    def __init__(self, beta_sqrt: float = 0.5, prior: ResidualPrior = ResidualPrior()):
        super().__init__(beta_sqrt)
        self.prior = prior

    def ucb_terms(self, construction: tuple[int, ...], unit_controls: np.ndarray) -> np.ndarray:
        """``mu + beta^(1/2) sigma`` at ``unit_controls`` (m, d); for a construction not tried yet,
        the context's shift (:meth:`context_shift`), without a bonus (the paper gives none before a trial)."""
        if construction not in self._models:
            return np.full(len(unit_controls), self.context_shift())
        return super().ucb_terms(construction, unit_controls)

    def context_shift(self) -> float:
        """The posterior mean of a shift ``b`` shared by every trial of the context (each trial's
        ``f`` and scatter counted as its noise); 0 before the first trial. A construction not tried
        yet is predicted it, so that a miss the model did not foresee does not by itself hand the
        next trial to an untried candidate whose proxy reward is as optimistic."""
        prior = self.prior
        residuals = np.array([r for _, trial_residuals, _ in self._trials.values() for r in trial_residuals])
        scatters = np.array([s for _, _, trial_scatters in self._trials.values() for s in trial_scatters])
        if not len(residuals):
            return 0.0
        weights = 1.0 / (prior.local ** 2 + scatters ** 2 + prior.noise ** 2)
        return float(np.sum(weights * residuals) / (1.0 / prior.shift ** 2 + np.sum(weights)))

    def _fit(self, points: np.ndarray, residuals: np.ndarray, scatters: np.ndarray) -> ResidualPredictor:
        prior = self.prior
        points = points.reshape(len(residuals), -1)
        covariance = prior.covariance(points, points) + np.diag(scatters ** 2 + prior.noise ** 2)
        factor = np.linalg.cholesky(covariance)
        weights = np.linalg.solve(factor.T, np.linalg.solve(factor, residuals))
        variance_at_zero = prior.shift ** 2 + prior.local ** 2

        def predict(unit_controls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            cross = prior.covariance(np.asarray(unit_controls, dtype=float).reshape(len(unit_controls), -1), points)
            whitened = np.linalg.solve(factor, cross.T)
            variance = np.maximum(variance_at_zero - np.square(whitened).sum(axis=0), 0.0)
            return cross @ weights, np.sqrt(variance)

        return predict


class GPUCB:
    """GP-UCB around a reward model, on one construction, one context at a time.

    A GP of the residual ``R_real - R_model`` over this context's trials, refitted after each,
    turns the model's reward into the optimistic score ``R_model + mu + beta^(1/2) sigma``; before
    the first trial the score is the model's reward. It is :class:`RewardCorrection` (the same GP
    and rule), fed controls mapped from [-1, 1] to the unit cube it expects.

    :param beta_sqrt: the exploration weight beta^(1/2) on the GP's standard deviation.
    :param iterations: Adam steps of the GP's hyperparameter fit after each trial.
    """

    def __init__(self, beta_sqrt: float, iterations: int):
        self._correction = RewardCorrection(beta_sqrt, iterations)
        self._construction: tuple[int, ...] = ()

    def reset(self, construction: tuple[int, ...]) -> None:
        """Start a context played with ``construction``: forget the previous one's trials."""
        self._correction.reset()
        self._construction = construction

    def add(self, unit_controls: np.ndarray, real_reward: float, model_reward: float) -> None:
        """Record a trial (normalised controls, real and modelled reward) and refit the GP."""
        self._correction.add(self._construction, (np.asarray(unit_controls) + 1.0) / 2.0, real_reward, model_reward)

    def scores(self, unit_controls: np.ndarray, model_rewards: np.ndarray) -> np.ndarray:
        """``R_model + mu + beta^(1/2) sigma`` of candidates (n, d) with model rewards (n,)."""
        bonus = self._correction.ucb_terms(self._construction, (np.asarray(unit_controls) + 1.0) / 2.0)
        return np.asarray(model_rewards, dtype=float) + bonus
