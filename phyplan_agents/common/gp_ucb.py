"""The GP-UCB correction (docs/algorithms.md section 3, paper section 5): ``R~ = R_model + mu + beta^(1/2) sigma``.

The discrepancy ``Delta r = R_real - R_model`` of one construction in one context is modelled by a
:class:`~phyplan_agents.common.gp.ResidualGP` over that construction's used controls; the GP is
refitted after every real trial. :class:`RewardCorrection` keeps one per construction of the context
being played (PhyPlan, whose model is its proxy); :class:`GPUCB` is the same correction for one
construction with controls in [-1, 1] (DQN, whose model is its Q network, and PPO, which has none).
"""
from __future__ import annotations

import numpy as np

from phyplan_agents.common.gp import ResidualGP


class RewardCorrection:
    """The GP-UCB corrections of one context: one :class:`~phyplan_agents.common.gp.ResidualGP` per
    construction tried, over its used controls on the unit cube (PhyPlan's MCTS adds its terms to
    every proxy reward it sees).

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
